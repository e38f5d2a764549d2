"""The tolerance re-run: the pipeline again at tighter integrator tolerances, compared on key figures."""

from __future__ import annotations

import numpy as np

from biped_ocp.model.biped import BipedModel
from biped_ocp.pipeline.run import run_pipeline
from biped_ocp.results import PipelineResult


def convergence_check(loaded, biped: BipedModel, result: PipelineResult, factor: float = 100.0) -> dict:
    """Re-run the pipeline with tolerances divided by ``factor`` and compare key figures.

    Returns
    -------
    dict
        Tolerances of both runs and, per actuated joint / foot, the change of peak |U| [V] and of
        the peak vertical GRF [body weights].
    """
    from biped_ocp.spec.loader import LoadedProblem

    p = loaded.problem
    integ = p.pipeline.integrator
    tight = replace_integrator(p, rtol=integ.rtol / factor, atol=integ.atol / factor)
    tight_loaded = LoadedProblem(problem=tight, path=loaded.path, overrides=loaded.overrides)
    fine = run_pipeline(tight_loaded, biped)
    base_u = np.abs(result.elastic["voltage"]).max(axis=0)
    fine_u = np.abs(fine.elastic["voltage"]).max(axis=0)
    w = biped.weight
    base_f = result.elastic["grf_z"].max(axis=0) / w
    fine_f = fine.elastic["grf_z"].max(axis=0) / w
    base_s = result.stiff["grf_z"].max(axis=0) / w
    fine_s = fine.stiff["grf_z"].max(axis=0) / w
    return {
        "rtol": [integ.rtol, integ.rtol / factor], "atol": [integ.atol, integ.atol / factor],
        "status_tight": fine.status,
        "peak_voltage_change_v": dict(zip(biped.actuated, (fine_u - base_u).tolist())),
        "max_peak_voltage_change_v": float(np.abs(fine_u - base_u).max()),
        "peak_grf_elastic_change_bw": float(np.abs(fine_f - base_f).max()),
        "peak_grf_stiff_change_bw": float(np.abs(fine_s - base_s).max()),
        "rms_voltage_change_v": float(np.abs(np.sqrt((fine.elastic["voltage"] ** 2).mean(0))
                                             - np.sqrt((result.elastic["voltage"] ** 2).mean(0))).max()),
        "saturation_share_change_pct": float(np.abs(fine.elastic["saturated"].mean(0)
                                                    - result.elastic["saturated"].mean(0)).max() * 100),
    }


def replace_integrator(problem, **changes):
    """Copy of a frozen problem with integrator settings changed."""
    integ = problem.pipeline.integrator.model_copy(update=changes)
    pipe = problem.pipeline.model_copy(update={"integrator": integ})
    return problem.model_copy(update={"pipeline": pipe})


