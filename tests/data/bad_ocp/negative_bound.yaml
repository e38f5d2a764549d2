# A negative clearance bound.
description: "BioBiped1 periodic hopping OCP: flight >= 200 ms, clearance >= 5 cm, |U| <= 24 V, minimum electrical energy"
robot: ../../../problems/robots/biobiped1.yaml
motion:
  kind: hopping
reference:
  kind: hopping
  q1_deg: {hip: 0.0, knee: -10.0, ankle: -35.0}
  q2_deg: {hip: 20.0, knee: -50.0, ankle: 0.0}
  cycle_s: 0.32
  turnaround_s: 0.010
actuators:
  supply_voltage_v: 24.0
  joints:
    hip:
      # Table I (paper's rounded datasheet values of maxon RE 30 310007 and GP 32 C 166940)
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
      lever_ratio: 3.0
      stiffness_nm_per_rad: 260.0
      damping_nm_s_per_rad: 0.05
    knee:
      motor: *re30
      gearhead: *gp32
      lever_ratio: 3.0
      stiffness_nm_per_rad: 100.0
      damping_nm_s_per_rad: 0.05
    ankle:
      motor: *re30
      gearhead: *gp32
      lever_ratio: 3.0
      stiffness_nm_per_rad: 290.0
      damping_nm_s_per_rad: 0.05
contact:
  stiffness_n_per_m_pow: 2.0e6
  exponent: 1.5
  damping_s_per_m: 3.0
  friction_coefficient: 0.8
  friction_velocity_m_per_s: 0.01
pipeline:
  duration_s: 1.5
  stiff_pd:
    kp: {hip: 200.0, knee: 60.0, ankle: 200.0}
    kd: {hip: 50.0, knee: 13.0, ankle: 50.0}
  motor_pd:
    kp: {hip: 32.0, knee: 32.0, ankle: 32.0}
    kd: {hip: 5.0, knee: 5.0, ankle: 5.0}
  feedforward: true
  derivative_filter: {cutoff_hz: 10.0}
  integrator: {method: cvodes, rtol: 1.0e-5, atol: 1.0e-7, output_step_s: 0.001}
ocp:
  transcription: {kind: radau, degree: 3}
  mesh: {intervals: 160, flight_share: 0.5}
  cycle: {min_s: 0.25, max_s: 0.6}
  symmetry: mirror
  anchor: liftoff
  constraints:
    voltage: {enabled: true}
    joint_range: {enabled: true}
    flight_time: {enabled: true, min_s: 0.2}
    clearance: {enabled: true, min_m: -0.05}
  objective: {positive_work: 1.0, joule_losses: 0.1}
  continuation:
    - {contact_smoothing_m: 1.0e-3, friction_velocity_m_per_s: 0.1}
  initial_guess: pipeline
  settle_cycles: 3
  solver: {max_iter: 1000, tol: 1.0e-6}
