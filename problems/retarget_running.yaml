# yaml-language-server: $schema=../schemas/problem.schema.json
# Retargeting the human running cycle onto BioBiped1 (`biped-ocp retarget`): the periodic running of
# the robot closest to the human's joint angles, at the human's speed and cycle time.
# The human: the paper's (Sec. V-B): cycle 0.8621 s, step length 0.9052 m, so 2.1 m/s; its angles
# are the shipped BMC-RIC mean cycle (the paper's data are not public), toe-off from its GRF column.
# Robot, Table I units (no ratings: the design verdict is "not rated"), springs, contact and the
# pipeline's settings as in ocp_running.yaml (the pipeline then replays the retargeted angles).
# Measured (80 intervals; README "Known limitations"): solved, peak GRF at the 4 BW bound, 191 ms of
# flight per step, RMS distance hip 8.1 / knee 7.2 / ankle 1.1 deg; the voltages at 24 V leave the
# closed loop no headroom (status implausible), and the pipeline on the retargeted file lands at 13 BW.
# The OCP: ocp_running's half-cycle running with
# - the objective: the weighted mean square distance to the human angles over the cycle [deg^2],
#   the human cycle aligned by its events (foot strike at touch-down, toe-off at lift-off), plus a
#   small electrical-energy term that makes the motor voltages well posed;
# - the task: 2.1 m/s and 0.8621 s fixed (retarget.scaling same_cycle), a flight phase of at least
#   40 ms, the landing foot's contact points descending at most 0.3 m/s at touch-down, peak vertical
#   GRF <= 4 BW, |U| <= 24 V, the joint ranges, the swing foot >= 1 cm above the ground in stance,
#   and the stance foot on the ground all through the stance phase (stance_contact: without it the
#   30-interval optimum bounced, 245 ms of flight per step, measured; its 0.002 BW is a 0.1 mm
#   penetration, reachable within the first collocation point at the touch-down bound: 0.02 BW
#   needs 0.45 mm, more than 0.3 m/s allows on the 80-interval mesh).
description: "BioBiped1 running retargeted from human joint angles: the periodic running closest to the gait file at the human's speed and cycle, touch-down <= 0.3 m/s, peak GRF <= 4 BW, |U| <= 24 V"
robot: robots/biobiped1.yaml
motion:
  kind: running
  initial_speed_m_per_s: 2.1
  initial_clearance_m: 0.003
reference:
  # the human cycle to retarget (default file: the shipped BMC-RIC mean cycle), its cycle time: the
  # paper's human's (Sec. V-B). The angles are not clipped: the OCP keeps the joint ranges and the
  # report says by how much each joint leaves the human's
  kind: running
  cycle_s: 0.8621
actuators:
  supply_voltage_v: 24.0
  joints:
    # Table I (the paper's rounded datasheet values of maxon RE 30 310007 and GP 32 C 166940), without
    # ratings: the units' limits are not rated here (the design verdict says so). With the catalog's
    # records of the same units (70 % gearhead efficiency) the first stage diverged from the template
    # guess (dual infeasibility 4.8e12 at iteration 104, measured).
    hip:
      motor: &re30
        name: "RE 30 60 W 24 V (310007), Table I"
        torque_constant_nm_per_a: 0.026
        back_emf_constant_v_s_per_rad: 0.026
        resistance_ohm: 0.611
        rotor_inertia_kg_m2: 3.3e-6
        viscous_damping_nm_s_per_rad: 0.0
      gearhead: &gp32
        name: "GP 32 C 66:1 (166940), Table I"
        ratio: 66.0
        inertia_kg_m2: 7.0e-8
        viscous_damping_nm_s_per_rad: 1.0e-5
      lever_ratio: 2.0
      stiffness_nm_per_rad: 280.0
      damping_nm_s_per_rad: 0.05
    knee:
      motor: *re30
      gearhead: *gp32
      lever_ratio: 1.0
      stiffness_nm_per_rad: 130.0
      damping_nm_s_per_rad: 0.05
    ankle:
      motor: *re30
      gearhead: *gp32
      lever_ratio: 2.0
      stiffness_nm_per_rad: 250.0
      damping_nm_s_per_rad: 0.05
contact:
  stiffness_n_per_m_pow: 2.5e5
  exponent: 1.5
  damping_s_per_m: 2.0
  friction_coefficient: 0.8
  friction_velocity_m_per_s: 0.2
pipeline:
  duration_s: 1.5
  stiff_pd:
    kp: {hip: 200.0, knee: 60.0, ankle: 200.0}
    kd: {hip: 50.0, knee: 13.0, ankle: 50.0}
  # the step-3 motor PD of the closed-loop re-simulation: ocp_hopping's gains. With
  # biobiped1_running's kp 16 / kd 2 the closed loop tracked the optimum's first cycle within 0.8 deg
  # but the error grew 2.5x per cycle (31 deg in the fifth); with these, 2.2 deg after five (measured)
  motor_pd:
    kp: {hip: 32.0, knee: 32.0, ankle: 32.0}
    kd: {hip: 5.0, knee: 5.0, ankle: 5.0}
  feedforward: true
  derivative_filter: {cutoff_hz: 20.0}
  integrator: {method: cvodes, rtol: 1.0e-5, atol: 1.0e-7, output_step_s: 0.001}
ocp:
  transcription: {kind: radau, degree: 3}
  # intervals per half cycle
  mesh: {intervals: 80, flight_share: 0.3}
  symmetry: half_cycle
  anchor: liftoff
  running:
    swing_clearance_m: 0.01
  retarget:
    human_speed_m_per_s: 2.1
    scaling: same_cycle
    weights: {hip: 1.0, knee: 1.0, ankle: 1.0}
    max_touchdown_speed_m_per_s: 0.3
  constraints:
    voltage: {enabled: true}
    joint_range: {enabled: true}
    flight_time: {enabled: true, min_s: 0.04}
    clearance: {enabled: false}
    stance_time: {enabled: true, min_s: 0.08}
    stance_contact: {enabled: true, min_bw: 0.02}
    peak_grf: {enabled: true, max_bw: 4.0}
  objective: {tracking: 1.0, positive_work: 0.1, joule_losses: 0.01}
  continuation:
    - {intervals: 30}
  starts: {from_store: false}
  solver: {max_iter: 1500, tol: 1.0e-6, mumps_pivot_order: 0, mesh_start_mu_init: 1.0e-3, max_wall_time_s: 600.0}
  resimulation: {closed_loop_cycles: 5, closed_loop_joint_tolerance_deg: 5.0, closed_loop_base_tolerance_m: 0.05}
