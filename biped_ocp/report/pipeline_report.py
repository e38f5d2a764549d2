"""The pipeline report folder: the verdicts, figures, summary.json, time series as CSV and an index.html.

:func:`write_pipeline_report` reads a :class:`~biped_ocp.results.PipelineResult` (with its
:class:`~biped_ocp.results.Verification` and :class:`~biped_ocp.results.Verdicts`, and optionally an
HTML fragment from the caller) and writes these files into ``out_dir``::

    index.html                 self-contained page (inline CSS, images by relative path); it opens
                               with the design verdict per joint, then the simulation status
    summary.json               verdicts (every check with value and threshold), metrics, status,
                               integrator stats, metadata, overrides (+ verification)
    timeseries_stiff.csv       step 1, one column per signal component, unit-suffixed headers
    timeseries_computed.csv    step 2
    timeseries_elastic.csv     step 3
    timeseries_reference.csv   q_d, dq_d, ddq_d (and the human GRF for running)
    timeseries_*.npz           the same trajectories, lossless (``Trajectory.load_npz``)
    fig5.png                   combined Fig.-5-style figure
    grf.png, angles_<group>.png, torque_voltage_<group>.png, filmstrip.png
    animation.gif, animation_0.25x.gif   (when ``animation`` is true)

Only these files are the report's own: anything else in ``out_dir`` (``sizing/`` written by
``biped-ocp size``, a user's notes) is left alone. Everything is first written into a staging folder
next to ``out_dir`` (:class:`~biped_ocp.report.staging.StagedReport`); only when complete are the
files moved into ``out_dir``, and own files of an earlier report that this one does not have (an
animation from an earlier run) are removed. On an exception, a signal or a full disk the staging
folder is removed and the previous report is left as it was; a folder holding another command's
report is refused.

Figures and time series are drawn by :class:`ReportWriter` in worker processes (forked, at most
one per CPU) while the caller goes on (verification, the tolerance re-run); :meth:`ReportWriter.finish`
collects them and writes the page.

A failed or implausible result still gets a complete report, marked as not a result, with the
reason; its figures and metrics cover what was integrated, and a figure that cannot be drawn from a
truncated record is listed with the reason instead.
"""

from __future__ import annotations

import multiprocessing
import re
from dataclasses import asdict
from pathlib import Path
from typing import Any, Callable

import numpy as np

from biped_ocp import progress, workers
from biped_ocp.metrics import PipelineMetrics, pipeline_metrics
from biped_ocp.report.pipeline_html import (  # noqa: F401  (limits_sentence, verdict_lines: re-exported)
    _groups,
    _index_html,
    limits_sentence,
    verdict_lines,
)
from biped_ocp.report.staging import StagedReport
from biped_ocp.results import (
    PipelineResult,
    Trajectory,
    Verdicts,
    Verification,
    write_json,
)
from biped_ocp.workers import fork as fork_workers
from biped_ocp.workers import leave_interrupts_to_parent, only_thread

#: Format tag written into summary.json.
SUMMARY_FORMAT = "biped_ocp.pipeline_report/2"

#: Files a pipeline report owns (plus ``angles_<group>.png`` and ``torque_voltage_<group>.png``).
OWN_FILES = frozenset({"index.html", "summary.json", "fig5.png", "grf.png", "filmstrip.png", "animation.gif",
                       "animation_0.25x.gif"}
                      | {f"timeseries_{s}.{ext}" for s in ("stiff", "computed", "elastic", "reference")
                         for ext in ("csv", "npz")})
_OWN_PATTERN = re.compile(r"^(angles|torque_voltage)_[A-Za-z0-9_]+\.png$")


def is_own_file(name: str) -> bool:
    """True for a file name a pipeline report writes (and may replace or remove)."""
    return name in OWN_FILES or bool(_OWN_PATTERN.match(name))


# unit suffix of each signal (column headers of the CSVs); base translations use the first entry
_UNITS: dict[str, str | tuple[str, str]] = {
    "q": ("m", "rad"), "v": ("m_per_s", "rad_per_s"), "a": ("m_per_s2", "rad_per_s2"),
    "tau_st": "nm", "tau_el": "nm", "tau_m": "nm", "tau_mc": "nm", "tau_mc_used": "nm",
    "theta": "rad", "theta_c": "rad", "theta_c_used": "rad",
    "dtheta": "rad_per_s", "dtheta_c": "rad_per_s", "dtheta_c_used": "rad_per_s",
    "ddtheta": "rad_per_s2", "ddtheta_c": "rad_per_s2",
    "voltage": "v", "voltage_cmd": "v", "current": "a", "motor_speed": "rad_per_s", "saturated": "flag",
    "grf_x": "n", "grf_z": "n", "skeleton_x": "m", "skeleton_z": "m",
    "q_d": "rad", "dq_d": "rad_per_s", "ddq_d": "rad_per_s2", "human_grf_z_bw": "",
}
# ------------------------------------------------------------------------------------------ CSV


def _flat_for_csv(traj: Trajectory) -> tuple[Trajectory, dict[str, str]]:
    """One 1-D signal per component, named ``<signal>_<label>``, with its unit suffix."""
    signals: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    for name, arr in traj.signals.items():
        unit = _UNITS.get(name, "")
        arr = np.asarray(arr)
        if arr.ndim == 1:
            signals[name] = arr
            units[name] = unit if isinstance(unit, str) else unit[1]
            continue
        labels = traj.columns.get(name) or tuple(str(k) for k in range(arr.shape[1]))
        for k, label in enumerate(labels):
            key = f"{name}_{label}"
            signals[key] = arr[:, k]
            if isinstance(unit, tuple):
                units[key] = unit[0] if label.startswith("base_") and label[5:] in ("x", "y", "z") else unit[1]
            else:
                units[key] = unit
    return Trajectory(traj.time, signals, {}), units


def write_timeseries_csv(traj: Trajectory, path: Path) -> Path:
    """Write a trajectory as CSV with unit-suffixed column headers (``time_s``, ``q_knee_r_rad``, ...).

    Parameters
    ----------
    traj : Trajectory
    path : Path

    Returns
    -------
    Path
    """
    flat, units = _flat_for_csv(traj)
    return flat.to_csv(path, units)

# ------------------------------------------------------------------------------------------ writer


def _tasks(result: PipelineResult, animation: bool) -> list[tuple[str, tuple[str, ...]]]:
    """(task, files it writes), the costliest first (they are handed to the workers in this order)."""
    tasks: list[tuple[str, tuple[str, ...]]] = []
    if animation:
        tasks.append(("animation", ("animation_0.25x.gif", "animation.gif")))
    tasks.append(("fig5", ("fig5.png",)))
    for g in _groups(result):
        tasks.append((f"torque_voltage:{g}", (f"torque_voltage_{g}.png",)))
    tasks.append(("timeseries", tuple(f"timeseries_{s}.{e}" for s in ("stiff", "computed", "elastic", "reference")
                                      for e in ("csv", "npz"))))
    tasks.append(("grf", ("grf.png",)))
    for g in _groups(result):
        tasks.append((f"angles:{g}", (f"angles_{g}.png",)))
    tasks.append(("filmstrip", ("filmstrip.png",)))
    return tasks


def _run_task(result: PipelineResult, folder: Path, task: str) -> None:
    from biped_ocp.report import figures, stick  # matplotlib: in the worker that draws

    kind, _, group = task.partition(":")
    if kind == "animation":
        stick.stick_animations(result, {folder / "animation.gif": 1.0, folder / "animation_0.25x.gif": 0.25})
    elif kind == "fig5":
        figures.fig5_figure(result, folder / "fig5.png")
    elif kind == "grf":
        figures.grf_figure(result, folder / "grf.png")
    elif kind == "angles":
        figures.angle_figure(result, group, folder / f"angles_{group}.png")
    elif kind == "torque_voltage":
        figures.torque_voltage_figure(result, group, folder / f"torque_voltage_{group}.png")
    elif kind == "filmstrip":
        stick.filmstrip_figure(result, folder / "filmstrip.png")
    elif kind == "timeseries":
        for step, traj in (("stiff", result.stiff), ("computed", result.computed), ("elastic", result.elastic),
                           ("reference", result.reference)):
            write_timeseries_csv(traj, folder / f"timeseries_{step}.csv")
            traj.save_npz(folder / f"timeseries_{step}.npz")  # lossless, for reloading with Trajectory.load_npz
    else:  # pragma: no cover - the task list is built above
        raise ValueError(task)


#: The result and folder of the report being written, inherited by the forked workers.
_JOB: dict[str, Any] = {}


def _background(name: str) -> tuple[bool, Any]:
    """Run one of the caller's background jobs in a worker: (True, value) or (False, error text)."""
    try:
        return True, _JOB["background"][name]()
    except Exception as exc:  # noqa: BLE001 - returned to the parent, which raises it
        return False, f"{type(exc).__name__}: {exc}"


def _worker(task: str) -> str | None:
    """Run one task in a worker; returns None or the error (``Type: message``)."""
    try:
        _run_task(_JOB["result"], _JOB["folder"], task)
        return None
    except OSError as exc:  # a full disk, the file-size limit: raised by the parent as it is
        return exc
    except Exception as exc:  # noqa: BLE001 - returned to the parent, which decides
        return f"{type(exc).__name__}: {exc}"


#: The environment variable of the report's worker count.
_WORKERS_ENV = "BIPED_OCP_REPORT_WORKERS"


def _n_workers(requested: int | None) -> int:
    if requested is not None:
        return max(0, requested)
    asked = workers.requested_workers(_WORKERS_ENV)
    if asked is not None:
        return max(0, asked)
    cpus = workers.cpu_count()
    return cpus if cpus > 1 and "fork" in multiprocessing.get_all_start_methods() else 0


class ReportWriter:
    """Writes a pipeline report: figures and time series start at once (worker processes), the page
    when :meth:`finish` is given the verdicts.

    Use as a context manager, or call :meth:`abort` on every path that does not reach :meth:`finish`::

        with ReportWriter(result, out_dir, animation=True) as writer:
            verification = ...                      # runs while the figures are drawn
            writer.finish(verification, verdicts)

    Parameters
    ----------
    result : PipelineResult
    out_dir : Path
        Report folder; only the report's own files in it are replaced (see :func:`is_own_file`).
    animation : bool
        Also write the stick-figure GIFs.
    workers : int, optional
        Worker processes (default: one per CPU available to this process, 0 on a single CPU or
        where ``fork`` is not available; the environment variable ``BIPED_OCP_REPORT_WORKERS``
        overrides). 0 draws everything in this process inside :meth:`finish`, and so does any
        count while another thread runs in this process (forking it could deadlock a worker).
    background : dict of str -> callable, optional
        The caller's own jobs (e.g. the tolerance re-run) to run in the same workers before the
        figures; fetch each value with :meth:`background_result`. The callables are not pickled
        (the workers are forked), their return values are.
    command : str
        The command writing the report (recorded in the folder, see :mod:`biped_ocp.report.staging`).

    Raises
    ------
    OutputRefused
        ``out_dir`` holds another command's report or files no report wrote.
    """

    def __init__(self, result: PipelineResult, out_dir: str | Path, animation: bool = True,
                 workers: int | None = None, background: dict[str, Callable[[], Any]] | None = None,
                 command: str = "run"):
        self.result = result
        self.out_dir = Path(out_dir)
        self.animation = animation
        self._staged = StagedReport(self.out_dir, "pipeline", command)
        self.tmp = self._staged.folder
        self._tasks = _tasks(result, animation)
        self._pool = None
        self._pending: dict[str, Any] = {}
        self._background = dict(background or {})
        self._bg_pending: dict[str, Any] = {}
        self._done = False
        n = min(_n_workers(workers), len(self._tasks) + len(self._background))
        if n > 0 and only_thread():  # while other threads run, everything is drawn here (a fork could deadlock)
            from biped_ocp.report import figures, stick  # noqa: F401 - imported once here, not in every worker

            _JOB.update(result=result, folder=self.tmp, background=self._background)
            try:
                self._pool = fork_workers(n, _WORKERS_ENV, leave_interrupts_to_parent)  # (the argument `workers` hides the module here)
                self._bg_pending = {name: self._pool.apply_async(_background, (name,)) for name in self._background}
                self._pending = {task: self._pool.apply_async(_worker, (task,)) for task, _ in self._tasks}
            except BaseException:
                self.abort()
                raise

    def __enter__(self) -> ReportWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if not self._done:
            self.abort()

    def abort(self) -> None:
        """Stop the workers and remove the temporary folder (the previous report stays as it was)."""
        self._done = True
        workers.close(self._pool, failed=True)  # bounded, also when a worker died
        self._pool = None
        _JOB.clear()
        self._staged.abort()

    def background_result(self, name: str) -> Any:
        """The value of the background job ``name`` (waits for it; runs it here without workers).

        Raises
        ------
        RuntimeError
            If the job raised (its type and message are in the text).
        """
        if name in self._bg_pending:
            ok, value = workers.result(self._pool, self._bg_pending.pop(name))
            if not ok:
                raise RuntimeError(f"background job {name} failed: {value}")
            return value
        return self._background[name]()

    def _collect(self) -> dict[str, str | None]:
        """Wait for every task; returns file -> None (drawn) or the reason it is missing."""
        outcome: dict[str, str | None] = {}
        for task, names in progress.track(self._tasks, "figures and time series"):
            if task in self._pending:
                err = workers.result(self._pool, self._pending[task])
            else:
                err = None
                try:
                    _run_task(self.result, self.tmp, task)
                except OSError:
                    raise
                except Exception as exc:  # noqa: BLE001 - decided below
                    err = f"{type(exc).__name__}: {exc}"
            if isinstance(err, OSError):  # a full disk in a worker: no report at all
                raise err
            if err is not None and self.result.success:
                raise RuntimeError(f"drawing {task} failed: {err}")
            for name in names:
                outcome[name] = err
                if err is not None:
                    (self.tmp / name).unlink(missing_ok=True)
        workers.close(self._pool, failed=False)
        self._pool = None
        _JOB.clear()
        return outcome

    def finish(self, verification: Verification | None = None, verdicts: Verdicts | None = None,
               metrics: PipelineMetrics | None = None, extra_html: str = "") -> Path:
        """Wait for the figures, write summary.json and index.html, and install the report.

        Parameters
        ----------
        verification : Verification, optional
        verdicts : Verdicts, optional
            The two verdicts (:func:`biped_ocp.verify.plausibility.assess`).
        metrics : PipelineMetrics, optional
            Default: computed from the result.
        extra_html : str
            HTML fragment for the "Reproduction of the paper" section (trusted, not escaped).

        Returns
        -------
        Path
            ``out_dir``.
        """
        try:
            result = self.result
            metrics = metrics or pipeline_metrics(result, verification)
            if (self.out_dir / "sensitivity" / "index.html").is_file():  # written by `biped-ocp sensitivity`
                extra_html += ('<p>How these verdicts depend on the derivative filter and the hopping turnaround: '
                               '<a href="sensitivity/index.html">sensitivity study</a>.</p>')
            drawn = self._collect()
            with progress.stage("writing summary.json and index.html"):
                files = sorted(n for n, err in drawn.items() if err is None and n.startswith("timeseries_"))
                files += [n for n, err in drawn.items() if err is None and not n.startswith("timeseries_")]
                summary = {
                    "format": SUMMARY_FORMAT,
                    "problem": result.problem_name,
                    "status": verdicts.status if verdicts is not None else result.status,
                    "design": verdicts.design if verdicts is not None else "not assessed",
                    "design_margin": verdicts.limits.margin if verdicts is not None and verdicts.limits else None,
                    "design_binding": verdicts.limits.binding if verdicts is not None and verdicts.limits else None,
                    "solver_status": result.status,
                    "verdicts": verdicts,
                    "messages": list(result.metadata.messages),
                    "overrides": list(result.metadata.overrides),
                    "metrics": metrics,
                    "stats": {k: asdict(v) for k, v in result.stats.items()},
                    "metadata": result.metadata,
                    "figures_not_drawn": {k: v for k, v in drawn.items() if v is not None},
                }
                files.insert(0, "summary.json")
                write_json(self.tmp / "summary.json", summary)
                (self.tmp / "index.html").write_text(
                    _index_html(result, metrics, verdicts, verification, drawn, extra_html, files), encoding="utf-8")
                self._staged.commit()
            self._done = True
        except OSError as exc:  # a full disk, the file-size limit: said so
            self.abort()
            raise self._staged.error(exc) from None
        except BaseException:
            self.abort()
            raise
        return self.out_dir


def write_pipeline_report(result: PipelineResult, out_dir: Path, verification: Verification | None = None,
                          animation: bool = True, extra_html: str = "", verdicts: Verdicts | None = None,
                          workers: int | None = None, command: str = "run") -> Path:
    """Write the report folder of a pipeline result (see the module docstring).

    Parameters
    ----------
    result : PipelineResult
        Output of :func:`biped_ocp.pipeline.run.run_pipeline` (ok or failed).
    out_dir : Path
        Report folder, e.g. ``reports/<problem file stem>``; only the report's own files are replaced.
    verification : Verification or dict, optional
        Residuals and the tolerance re-run (a dict of :func:`biped_ocp.verify.verify_pipeline` is converted).
    animation : bool
        Also write the stick-figure GIFs (real time and 0.25x).
    extra_html : str
        HTML fragment inserted in the page's "Reproduction of the paper" section (trusted, not escaped).
    verdicts : Verdicts, optional
        The two verdicts; without them the page says so and summary.json's design is "not assessed".
    workers : int, optional
        See :class:`ReportWriter`.
    command : str
        The command writing it (recorded in the folder).

    Returns
    -------
    Path
        ``out_dir``.
    """
    if verification is not None and not isinstance(verification, Verification):
        verification = Verification.from_dict(verification)
    with ReportWriter(result, out_dir, animation=animation, workers=workers, command=command) as writer:
        return writer.finish(verification, verdicts, extra_html=extra_html)
