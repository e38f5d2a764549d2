# running without a flight phase.
# Periodic running of BioBiped1 at 2.0 m/s by trajectory optimization (issue 9; SPEC C4).
# Robot, actuators (the paper's running units, Table I: RE 30 + GP 32 C, n_g = 66, n_p = 2 / 1 / 2,
# eta = 1), springs 280 / 130 / 250 N m/rad and the human-foot contact as in biobiped1_running.yaml
# (whose pipeline runs the paper's human angles at 1.3 m/s: the pipeline is run for the record, the
# initial guess is the template gait, see running.guess).
# The OCP: a symmetric running gait solved on half a cycle (t = 0 at the left foot's lift-off, a
# flight phase of at least 40 ms, then the right foot's stance; at T/2 the legs swap and the base has
# advanced by 2.0 m/s x T/2), free cycle time in [0.4, 1.0] s, |U| <= 24 V, joint ranges, peak
# vertical GRF <= 4 BW (the pipeline's human angles give 10 BW heel impacts on these legs), swing
# foot >= 1 cm above the ground during stance, minimum electrical energy (positive electrical work
# from the supply plus a small Joule-loss term, as ocp_hopping).
# Driver peak current, motor speed and gearhead torque limits: not given by the paper (off).
description: "BioBiped1 periodic running OCP at 2.0 m/s: flight phase, peak GRF <= 4 BW, |U| <= 24 V, minimum electrical energy"
robot: ../../../problems/robots/biobiped1.yaml
motion:
  kind: running
  initial_speed_m_per_s: 1.3
  initial_clearance_m: 0.003
reference:
  kind: running
  cycle_s: 0.8621
  clip_to_range: true
actuators:
  supply_voltage_v: 24.0
  joints:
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
  motor_pd:
    kp: {hip: 16.0, knee: 16.0, ankle: 16.0}
    kd: {hip: 2.0, knee: 2.0, ankle: 2.0}
  feedforward: true
  derivative_filter: {cutoff_hz: 20.0}
  integrator: {method: cvodes, rtol: 1.0e-5, atol: 1.0e-7, output_step_s: 0.001}
ocp:
  transcription: {kind: radau, degree: 3}
  # intervals per half cycle
  mesh: {intervals: 80, flight_share: 0.3}
  cycle: {min_s: 0.4, max_s: 1.0}
  symmetry: half_cycle
  anchor: liftoff
  running:
    speed_m_per_s: 2.0
    swing_clearance_m: 0.01
    guess: template
  constraints:
    voltage: {enabled: true}
    joint_range: {enabled: true}
    flight_time: {enabled: false}
    clearance: {enabled: false}
    stance_time: {enabled: true, min_s: 0.08}
    peak_grf: {enabled: true, max_bw: 4.0}
  objective: {positive_work: 1.0, joule_losses: 0.1}
  continuation:
    - {contact_smoothing_m: 1.0e-3, friction_velocity_m_per_s: 0.5, intervals: 30}
  initial_guess: pipeline
  settle_cycles: 1
  solver: {max_iter: 1500, tol: 1.0e-6}
