"""Batch feasibility sweeps: sweep files -> jobs with identities -> local processes or Dask -> SQLite -> report.

* :mod:`.plan`: expand a sweep (:mod:`biped_ocp.spec.sweep`) into validated jobs and their identity hashes;
* :mod:`.jobs`: what one job runs (screen, pipeline, OCP) and the record it returns;
* :mod:`.store`: the SQLite file, one row per identity, committed as each job finishes;
* :mod:`.engines`: local worker processes (with a hard time limit) and a Dask distributed scheduler;
* :mod:`.export`: the results table as CSV and Parquet;
* :mod:`.run`: :func:`run_sweep`, which drives the rest and writes the report (:mod:`biped_ocp.report.batch_report`).
"""

from biped_ocp.batch.export import TIMING_COLUMNS, flat_rows, write_csv, write_parquet
from biped_ocp.batch.plan import JobSpec, job_identity, plan_jobs
from biped_ocp.batch.run import DB_NAME, BatchOptions, BatchSummary, run_sweep
from biped_ocp.batch.store import Store

__all__ = ["DB_NAME", "TIMING_COLUMNS", "BatchOptions", "BatchSummary", "JobSpec", "Store", "flat_rows", "job_identity",
           "plan_jobs", "run_sweep", "write_csv", "write_parquet"]
