# yaml-language-server: $schema=../schemas/problem.schema.json
# Sizing with the motion re-optimized per unit (`biped-ocp size problems/biobiped1_hopping_sizing.yaml --ocp`).
# The fixed motion is biobiped1_hopping_catalog's (the paper's hopping reference, the catalog's RE 30
# 310007 + GP 32 C 166940 at n_p 3, its inductance neglected here); the screen ranks the catalog on its
# demands, step 3 confirms the best units. The OCP in the loop (sizing.ocp) then re-optimizes, for the
# best unit of each motor frame x gearhead family within the screen's margin, the task the fixed motion
# performs on the stiff robot (step 1, measured on this file: a longest flight of 66 ms per 0.32 s cycle,
# the lowest contact point 4.5 mm above the ground at mid-flight; the cycle is free in [0.25, 0.6] s:
# with it fixed at 0.32 s the first stages diverged from the pipeline's guess, dual infeasibility 5e11
# after 440 iterations, measured), with the unit's ratings imposed and minimum electrical energy, and judges each optimum's re-simulation by the same limits as step 3.
# The regularizations of ocp_hopping (stance >= 80 ms, peak GRF <= 6 BW) keep stance from collapsing
# into an impulsive bounce between collocation points; the report names them when they are active.
description: "BioBiped1 hopping sized with the motion re-optimized per unit: the paper's hop (0.32 s cycle, flight >= 66 ms, clearance >= 4.5 mm), catalog units, their ratings imposed"
robot: robots/biobiped1.yaml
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
  inductance: neglected
  joints:
    # the same units as catalog entries: maxon RE 30 310007 and GP 32 C 166940 datasheet values
    # (k_t 25.9 mN m/A, R 0.611 ohm, rotor 33.5 g cm^2, gearhead 66.22:1, 0.7 g cm^2, 70 % efficiency)
    hip: {motor: "310007", gearhead: "166940", lever_ratio: 3.0, stiffness_nm_per_rad: 260.0, damping_nm_s_per_rad: 0.05}
    knee: {motor: "310007", gearhead: "166940", lever_ratio: 3.0, stiffness_nm_per_rad: 100.0, damping_nm_s_per_rad: 0.05}
    ankle: {motor: "310007", gearhead: "166940", lever_ratio: 3.0, stiffness_nm_per_rad: 290.0, damping_nm_s_per_rad: 0.05}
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
  # as ocp_hopping: 160 intervals of Radau IIA degree 2, from a 40-interval degree-3 continuation that
  # sharpens the contact (on 40 intervals alone every unit's re-simulation departed by 18-53 % of a
  # joint's peak velocity, measured)
  transcription: {kind: radau, degree: 2}
  mesh: {intervals: 160, flight_share: 0.25}
  cycle: {min_s: 0.25, max_s: 0.6}
  symmetry: mirror
  anchor: liftoff
  constraints:
    voltage: {enabled: true}
    joint_range: {enabled: true}
    flight_time: {enabled: true, min_s: 0.066}
    clearance: {enabled: true, min_m: 0.0045}
    stance_time: {enabled: true, min_s: 0.08}
    peak_grf: {enabled: true, max_bw: 6.0}
  objective: {positive_work: 1.0, joule_losses: 0.1}
  continuation:
    - {contact_smoothing_m: 3.0e-3, friction_velocity_m_per_s: 0.3, intervals: 40, transcription: &radau3 {kind: radau, degree: 3}}
    - {contact_smoothing_m: 1.0e-3, friction_velocity_m_per_s: 0.1, intervals: 40, transcription: *radau3}
    - {contact_smoothing_m: 5.5e-4, friction_velocity_m_per_s: 0.055, intervals: 40, transcription: *radau3}
    - {contact_smoothing_m: 3.0e-4, friction_velocity_m_per_s: 0.03, intervals: 40, transcription: *radau3}
    - {contact_smoothing_m: 1.7320508e-4, friction_velocity_m_per_s: 0.017320508, intervals: 40, transcription: *radau3}
    - {contact_smoothing_m: 1.7320508e-4, friction_velocity_m_per_s: 0.017320508}
  initial_guess: pipeline
  settle_cycles: 3
  solver: {max_iter: 1000, tol: 1.0e-6, mumps_pivot_order: 0, mesh_start_mu_init: 1.0e-3}
  resimulation: {velocity_tolerance: 0.15, current_tolerance: 0.15, closed_loop_cycles: 0}
sizing:
  motor_families: [RE, EC-4pole, DCX]
  ocp: {units: 8, screen_margin: 0.1}
