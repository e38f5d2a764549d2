"""Reference motions: the desired joint trajectories q_d(t) of the three-step pipeline.

One responsibility: turn a motion description (the paper's hopping postures, or a human gait
cycle in a CSV file) into a :class:`ReferenceMotion`, a truncated Fourier series per actuated
joint that evaluates q_d, dq_d/dt and d^2q_d/dt^2 exactly, both in NumPy and as a CasADi
expression (so an integrator can use the reference inside its right-hand side).

Robot joint conventions (all sagittal joints rotate about -y; x forward, z up):

* hip   + = flexion (thigh forward), range [-10, 50] deg;
* knee  0 = straight, negative = flexion, range [-90, 0] deg;
* ankle + = dorsiflexion (toes up), 0 = foot perpendicular to the shank, range [-60, 20] deg.

Joint order everywhere: :data:`JOINT_NAMES` = (hip_r, knee_r, ankle_r, hip_l, knee_l, ankle_l).
Angles are in rad, times in s inside this module; degrees only in ``*_deg`` arguments and in
the gait CSV files.

Reference: K. Radkhah, O. von Stryk, "Actuation requirements for hopping and running of the
musculoskeletal robot BioBiped1", IROS 2011, Sec. V.

The package: :mod:`.series` (the result type and the Fourier fit), :mod:`.hopping`,
:mod:`.gait` (gait CSV files) and :mod:`.running`.
"""

from biped_ocp.reference.gait import (
    GAIT_ANGLE_COLUMNS,
    GAIT_KNEE_MIN_FLEXION_DEG,
    GAIT_KNEE_WRONG_SIGN_SHARE,
    GAIT_MAX_ABS_ANGLE_DEG,
    GAIT_MIN_RANGE_OF_MOTION_DEG,
    GAIT_MIN_SAMPLES,
    GAIT_PCT_COLUMN,
    GAIT_VGRF_COLUMN,
    GAIT_VGRF_RANGE_BW,
    GaitCycle,
    load_gait_csv,
)
from biped_ocp.reference.hopping import (
    HOPPING_CYCLE_S,
    HOPPING_Q1_DEG,
    HOPPING_Q2_DEG,
    HOPPING_TURNAROUND_S,
    hopping_reference,
)
from biped_ocp.reference.running import (
    DEFAULT_RUNNING_CSV,
    RUNNING_CYCLE_S,
    RUNNING_N_HARMONICS,
    running_reference,
)
from biped_ocp.reference.series import (
    BIOBIPED1_JOINT_RANGES_DEG,
    JOINT_NAMES,
    RangeExcursion,
    ReferenceMotion,
    fit_fourier_series,
)

__all__ = [
    "BIOBIPED1_JOINT_RANGES_DEG",
    "DEFAULT_RUNNING_CSV",
    "HOPPING_CYCLE_S",
    "HOPPING_Q1_DEG",
    "HOPPING_Q2_DEG",
    "HOPPING_TURNAROUND_S",
    "JOINT_NAMES",
    "RUNNING_CYCLE_S",
    "RUNNING_N_HARMONICS",
    "GAIT_ANGLE_COLUMNS",
    "GAIT_KNEE_MIN_FLEXION_DEG",
    "GAIT_KNEE_WRONG_SIGN_SHARE",
    "GAIT_MIN_RANGE_OF_MOTION_DEG",
    "GAIT_MAX_ABS_ANGLE_DEG",
    "GAIT_MIN_SAMPLES",
    "GAIT_PCT_COLUMN",
    "GAIT_VGRF_COLUMN",
    "GAIT_VGRF_RANGE_BW",
    "GaitCycle",
    "RangeExcursion",
    "ReferenceMotion",
    "fit_fourier_series",
    "hopping_reference",
    "load_gait_csv",
    "running_reference",
]
