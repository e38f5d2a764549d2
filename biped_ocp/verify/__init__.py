"""Verification of simulated trajectories: residuals of eqs. (1)-(5) and of the rigid-body
dynamics (:mod:`biped_ocp.verify.residuals`), and plausibility checks. The tolerance re-run is
:func:`biped_ocp.pipeline.tolerance.convergence_check` (it needs the pipeline)."""

from biped_ocp.verify.residuals import (
    actuator_residuals,
    plant_residuals,
    rigid_body_residual,
    verify_pipeline,
)

__all__ = ["actuator_residuals", "plant_residuals", "rigid_body_residual", "verify_pipeline"]
