"""Verification of simulated trajectories (SPEC C3): residuals of eqs. (1)-(5) and of the rigid-body
dynamics (:mod:`biped_ocp.verify.residuals`), the tolerance re-run, and plausibility checks."""

from biped_ocp.verify.residuals import (
    actuator_residuals,
    convergence_check,
    replace_integrator,
    rigid_body_residual,
    verify_pipeline,
)

__all__ = ["actuator_residuals", "convergence_check", "replace_integrator", "rigid_body_residual", "verify_pipeline"]
