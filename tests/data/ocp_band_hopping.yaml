# yaml-language-server: $schema=../../schemas/problem.schema.json
# A test problem (not shipped): the lowest per-joint peak voltages within 11 deg of the paper's hopping
# reference, the supply bound lifted, on Table I units (not rated), no flight phase. One periodic OCP on
# one 0.32 s cycle: cheap at 8-16 intervals, which is what the tests that solve a small OCP use it for
# (the driver, its reports, faults, batch jobs, the wall-time backstop). A 10x softer contact than the
# shipped 1e-4 m / 0.01 m/s, for the pipeline and the OCP alike.
description: "Test problem: lowest peak voltage per joint found within 11 deg of the paper's hopping reference (supply lifted)"
robot: ../../problems/robots/biobiped1.yaml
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
      # Table I (the paper's rounded datasheet values of maxon RE 30 310007 and GP 32 C 166940), as the
      # pipeline this problem is compared with; not rated (the catalog records made the 8-interval
      # problem of the tests diverge: objective 4821 after 1000 iterations, measured)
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
  friction_velocity_m_per_s: 0.1
  smoothing_m: 1.0e-3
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
  mesh: {intervals: 160}
  cycle: {duration_s: 0.32}
  symmetry: mirror
  anchor: reference
  constraints:
    voltage: {enabled: false}
    joint_range: {enabled: true}
    flight_time: {enabled: false}
    clearance: {enabled: false}
    tracking_tolerance: {enabled: true, tolerance_deg: 11.0}
  objective: {peak_voltage: 1.0, joule_losses: 1.0e-3}
  continuation:
    - {intervals: 40}
  initial_guess: pipeline
  settle_cycles: 3
  # MUMPS with AMD ordering (measured: the same optimum, 38.0443, 9.39 / 1.92 / 7.71 V, in 79 + 20
  # iterations and 3.9 s of solve against 98 + 24 iterations and 5.2 s with the automatic choice)
  solver: {max_iter: 1000, tol: 1.0e-6, mumps_pivot_order: 0}
  resimulation: {closed_loop_joint_tolerance_deg: 11.0}
