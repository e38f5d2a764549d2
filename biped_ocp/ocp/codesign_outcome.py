"""What a co-design found: typed records of its solves, the discrete designs it tried, its
sensitivity check and the comparison with the baseline (:func:`biped_ocp.ocp.codesign.solve_codesign`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class DesignValue:
    """One design entry through the co-design.

    Attributes
    ----------
    label, kind, group, unit : str
        ``K[knee]``; the plant block (``stiffness``, ``lever_ratio``); the joint group; its SI unit.
    lower, upper : float
        Bounds [unit].
    start : float
        The problem's own value (the baseline's) [unit].
    relaxed : float
        The continuous optimum [unit].
    chosen : float
        The reported (discrete) design's value [unit].
    at_bound : str
        ``lower``, ``upper`` or '': where the reported design's value lies.
    bound_multiplier : float
        Multiplier of its log bound at the relaxed optimum [objective per unit of log bound; + upper].
    sensitivity : float or None
        d J* / d log p at the chosen design from the multipliers [objective unit].
    """

    label: str
    kind: str
    group: str
    unit: str
    lower: float
    upper: float
    start: float
    relaxed: float
    chosen: float
    at_bound: str
    bound_multiplier: float
    sensitivity: float | None = None


@dataclass(frozen=True)
class CodesignSolve:
    """One IPOPT solve of the co-design (baseline, relaxation, a discrete design's steps, the fixed re-solve).

    Attributes
    ----------
    what : str
    status : str
    success : bool
    iterations : int
    objective : float
    wall_s : float
        Solve wall time [s].
    """

    what: str
    status: str
    success: bool
    iterations: int
    objective: float
    wall_s: float


@dataclass(frozen=True)
class DiscreteCandidate:
    """A discrete design: the lever ratios fixed at available values, the springs re-optimized.

    Attributes
    ----------
    lever_ratios : dict of str -> float
        Entry label -> the fixed n_p [1].
    stiffness : dict of str -> float
        Entry label -> K at this candidate's optimum [N m/rad].
    objective : float
    success : bool
        Every homotopy step solved.
    status : str
        IPOPT's status of the last step.
    iterations : int
        Summed over the steps.
    wall_s : float
        Summed over the steps [s].
    """

    lever_ratios: dict
    stiffness: dict
    objective: float
    success: bool
    status: str
    iterations: int
    wall_s: float

    def name(self) -> str:
        """``n_p hip 10, knee 10, ankle 2``."""
        return "n_p " + ", ".join(f"{k.split('[')[1].rstrip(']')} {v:g}" for k, v in self.lever_ratios.items())


@dataclass(frozen=True)
class FiniteDifference:
    """Central difference of J* in log p_e against the multiplier sensitivity.

    Attributes
    ----------
    entry : str
    step_log : float
        Step in log p.
    measured, predicted : float
        d J* / d log p_e [objective unit].
    statuses : tuple of str
        IPOPT's statuses of the + and - re-solves.
    iterations : tuple of int
    tolerance : float
        Relative agreement asked (``ocp.design.finite_difference_tolerance``).
    floor : float
        Absolute agreement accepted where both are near zero (a stationary entry) [objective unit].
    """

    entry: str
    step_log: float
    measured: float
    predicted: float
    statuses: tuple
    iterations: tuple
    tolerance: float
    floor: float

    @property
    def solved(self) -> bool:
        """Both re-solves succeeded."""
        return all(s in ("Solve_Succeeded", "Solved_To_Acceptable_Level") for s in self.statuses)

    @property
    def agrees(self) -> bool:
        """Solved, and |measured - predicted| <= tolerance |predicted|, or both within the floor."""
        if not self.solved or not (math.isfinite(self.measured) and math.isfinite(self.predicted)):
            return False
        if abs(self.measured) <= self.floor and abs(self.predicted) <= self.floor:
            return True
        return abs(self.measured - self.predicted) <= self.tolerance * abs(self.predicted)

    def line(self) -> str:
        """``K[knee]: measured 0.412, predicted 0.405 (agrees)``."""
        state = "agrees" if self.agrees else ("re-solve failed: " + ", ".join(self.statuses) if not self.solved
                                              else "DISAGREES")
        return f"{self.entry}: measured {self.measured:.4g}, predicted {self.predicted:.4g} ({state})"


@dataclass(frozen=True)
class CodesignOutcome:
    """The co-design's answer beside its baseline.

    Attributes
    ----------
    entries : tuple of DesignValue
    baseline_objective : float
        The problem's own design solved with the problem's continuation and starts (the fair baseline).
    relaxed_objective : float
        The continuous co-design optimum (K and n_p free within their bounds).
    candidates : tuple of DiscreteCandidate
        The discrete designs tried (the neighbours of the relaxed n_p among the available ones).
    chosen : DiscreteCandidate or None
        The best solved candidate (None: none solved, or no discrete step asked).
    fixed_objective : float or None
        The chosen design re-solved as an ordinary problem (fixed K and n_p) [objective unit].
    finite_differences : tuple of FiniteDifference
        One per entry at the chosen design.
    solves : tuple of CodesignSolve
    lever_ratio_choices : tuple of float
    gains_rule : str
        How the step-3 gains of the re-simulated closed loop follow the design.
    gains : dict
        ``{"kp": {group: value}, "kd": {...}}`` used for the closed loop.
    sensitivity_method : str
    problem_yaml : str
        The chosen design as a problem file ('' without one).
    """

    entries: tuple
    baseline_objective: float
    relaxed_objective: float
    candidates: tuple
    chosen: DiscreteCandidate | None
    fixed_objective: float | None
    finite_differences: tuple
    solves: tuple
    lever_ratio_choices: tuple
    gains_rule: str
    gains: dict = field(default_factory=dict)
    sensitivity_method: str = ""
    problem_yaml: str = ""

    @property
    def failure(self) -> str:
        """Why the co-design has no design to report ('' where it has one)."""
        if self.chosen is not None:
            return ""
        if not self.candidates:
            return "the relaxation did not solve (" + ", ".join(f"{s.what}: {s.status}" for s in self.solves
                                                             if not s.success) + ")"
        return ("no discrete design solved: " + "; ".join(f"{c.name()} ended {c.status} after {c.iterations} "
                                                          "iterations" for c in self.candidates))

    @property
    def final_objective(self) -> float:
        """The objective of the reported design: the fixed re-solve's, else the chosen candidate's, else
        the relaxation's."""
        if self.fixed_objective is not None:
            return self.fixed_objective
        return self.chosen.objective if self.chosen is not None else self.relaxed_objective

    @property
    def reduction(self) -> float:
        """1 - final / baseline [1] (positive: the co-design is better)."""
        return 1.0 - self.final_objective / self.baseline_objective if self.baseline_objective else math.nan

    @property
    def gap(self) -> float:
        """final / relaxed - 1 [1]: what the discrete choice costs against the continuous optimum."""
        return self.final_objective / self.relaxed_objective - 1.0 if self.relaxed_objective else math.nan

    @property
    def at_bounds(self) -> tuple:
        """Entries whose reported value lies on a bound (the bound, not physics, decided them)."""
        return tuple(e for e in self.entries if e.at_bound)

    @property
    def sensitivity_agrees(self) -> bool:
        """Every finite-difference check solved and agrees (True when none was asked)."""
        return all(fd.agrees for fd in self.finite_differences)

    def comparison(self) -> str:
        """``81.0 % below the baseline, 0.52 % above the relaxation`` (a discrete design below the
        relaxation says that the relaxation is a local optimum)."""
        base = (f"{100 * self.reduction:.1f} % below the baseline" if self.reduction >= 0 else
                f"{-100 * self.reduction:.1f} % ABOVE the baseline: the co-design did not improve on it")
        if self.gap >= 0:
            return f"{base}, {100 * self.gap:.2f} % above the relaxation"
        return (f"{base}, {-100 * self.gap:.2f} % below the relaxation (the relaxation is a local optimum: a "
                "discrete design found a better one)")

    def lines(self) -> list[str]:
        """Console lines: baseline, relaxation, discrete design, reduction, gap, bounds, checks."""
        out = [f"co-design: baseline (the problem's own design, its continuation) {self.baseline_objective:.6g}, "
               f"relaxed optimum {self.relaxed_objective:.6g}, reported design {self.final_objective:.6g} "
               f"({self.comparison()})"]
        if self.chosen is not None:
            out.append(f"  discrete design: {self.chosen.name()}; K " + ", ".join(
                f"{k.split('[')[1].rstrip(']')} {v:.4g}" for k, v in self.chosen.stiffness.items()) + " N m/rad"
                + f" (best of {len(self.candidates)} neighbouring discrete designs: "
                + ", ".join(f"{c.name()} {c.objective:.5g}" if c.success else f"{c.name()} {c.status}"
                            for c in self.candidates) + ")")
        for e in self.at_bounds:
            unit = "" if e.unit == "1" else f" {e.unit}"
            out.append(f"  {e.label} at its {e.at_bound} bound ({e.lower:g} .. {e.upper:g}{unit}) in the reported design: "
                       "the bound, not the physics, decides it" + (f" (d J / d log {e.label} {e.sensitivity:.3g})"
                                                                  if e.sensitivity is not None else ""))
        for fd in self.finite_differences:
            out.append(f"  sensitivity check {fd.line()}")
        out.append(f"  closed loop: {self.gains_rule}")
        return out

    def disagreement_paragraph(self) -> str:
        """Why the co-design's sensitivity check fails ('' where it agrees)."""
        bad = [fd for fd in self.finite_differences if not fd.agrees]
        if not bad:
            return ""
        return ("The co-design's design sensitivity does not check out: " + "; ".join(fd.line() for fd in bad)
                + ". The multiplier sensitivity d J*/d log p and a central finite difference of warm re-solves "
                "should agree at a converged optimum; where they do not (or a re-solve fails) the optimum is not "
                "a smooth local optimum of the design (a jump to another local optimum, an active set that "
                "changes within the step, or a solve not converged), and the reported design is not confirmed.")

    def to_dict(self) -> dict:
        """JSON-ready form."""
        out = dataclasses.asdict(self)
        out.pop("problem_yaml")
        out.update(failure=self.failure, final_objective=self.final_objective, reduction=self.reduction, gap=self.gap,
                   sensitivity_agrees=self.sensitivity_agrees,
                   finite_differences=[{**dataclasses.asdict(fd), "agrees": fd.agrees} for fd in self.finite_differences])
        return out
