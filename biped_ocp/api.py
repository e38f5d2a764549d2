"""The Python API: the same verbs as the CLI, returning plain result objects.

>>> from biped_ocp import api
>>> loaded = api.load("problems/biobiped1_hopping.yaml", ["pipeline.duration_s=0.64"])
>>> outcome = api.pipeline(loaded)                       # doctest: +SKIP
>>> outcome.result.status                                # doctest: +SKIP
'ok'
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from biped_ocp.model.biped import BipedModel, build_biped
from biped_ocp.results import PipelineResult
from biped_ocp.spec.loader import LoadedProblem, load_problem


def load(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> LoadedProblem:
    """Load and validate a problem file (raises :class:`biped_ocp.errors.SpecError`)."""
    return load_problem(path, overrides)


def validate(paths: list[str | Path]) -> dict[str, list[str]]:
    """Validate several problem files; returns the problems found per file (empty list: valid)."""
    from biped_ocp.errors import UserError

    out = {}
    for path in paths:
        try:
            load_problem(path)
            out[str(path)] = []
        except UserError as exc:
            out[str(path)] = getattr(exc, "problems", [str(exc)])
    return out


def model(loaded: LoadedProblem) -> BipedModel:
    """Build the biped model (Pinocchio tree, CasADi dynamics, actuators, contact)."""
    return build_biped(loaded)


@dataclass(frozen=True)
class PipelineOutcome:
    """The pipeline result with its verification.

    Attributes
    ----------
    result : PipelineResult
    verification : dict
        Residuals of eqs. (1)-(5) and rigid-body dynamics, and the tolerance convergence check.
    biped : BipedModel
    """

    result: PipelineResult
    verification: dict
    biped: BipedModel


def pipeline(loaded: LoadedProblem, biped: BipedModel | None = None, convergence: bool = True) -> PipelineOutcome:
    """Run the three-step pipeline and verify it with the CasADi model."""
    from biped_ocp.pipeline.run import run_pipeline
    from biped_ocp.pipeline.tolerance import convergence_check
    from biped_ocp.verify import verify_pipeline

    biped = biped or build_biped(loaded)
    result = run_pipeline(loaded, biped)
    verification = verify_pipeline(biped, result) if len(result.elastic.time) > 2 else {}
    if convergence and result.success:
        verification["tolerance_convergence"] = convergence_check(loaded, biped, result)
    return PipelineOutcome(result=result, verification=verification, biped=biped)


def report_dir(loaded: LoadedProblem, root: str | Path | None = None) -> Path:
    """``<report.directory>/<problem file stem>`` (relative directories resolve against the CWD)."""
    base = Path(root) if root is not None else Path(loaded.problem.report.directory)
    return base / loaded.path.stem


def write_pipeline_report(loaded: LoadedProblem, outcome: PipelineOutcome, out_dir: str | Path | None = None,
                          animation: bool | None = None) -> Path:
    """Write the pipeline report folder; returns its path."""
    from biped_ocp.report.pipeline_report import write_pipeline_report as write
    from biped_ocp.reproduction import reproduction_html

    out = Path(out_dir) if out_dir is not None else report_dir(loaded)
    anim = loaded.problem.report.animation if animation is None else animation
    extra = reproduction_html(outcome.result, outcome.biped)
    return write(outcome.result, out, verification=outcome.verification, animation=anim, extra_html=extra)
