# yaml-language-server: $schema=../schemas/problem.schema.json
# Co-design of springs and lever ratios with the hopping motion.
# The problem of ocp_hopping.yaml as it is (BioBiped1, the catalog's RE 30 310007 + GP 32 C 166940 with
# their ratings and 70 % gearhead efficiency, flight >= 200 ms, clearance >= 5 cm, |U| <= 24 V, minimum
# electrical energy, its continuation, mesh and solver settings) plus an ocp.design section: the SEA
# spring stiffness K and the lever ratio n_p of each joint group (left and right share one value) are
# decision variables, log-scaled, started at the paper's values (K 260 / 100 / 290 N m/rad, n_p 3).
# Bounds: K within 50..1000 N m/rad, n_p within 1..10 (the sizing screen's grid); the available n_p
# are the integers 1..10. The gearhead's torque ratings follow n_p (its output carries the spring
# torque / n_p). `biped-ocp optimize problems/ocp_codesign_hopping.yaml` runs: the baseline (this
# problem without its design section, i.e. ocp_hopping.yaml, solved the same way), the relaxation
# (K and n_p continuous), the neighbouring discrete designs (n_p fixed at the available values around
# the relaxed ones, K free), the best of them solved as an ordinary problem and re-simulated (step 3's
# gains scaled with the reflected inertia), every entry's sensitivity checked by finite differences;
# the report folder holds the chosen design as a problem file (codesigned.yaml).
# Measured (160 intervals, 2 cores shared with other jobs, compile cache warm; 296 s, of which about 50 s
# the twelve finite-difference re-solves, 2 at a time): baseline 4.33941 (= ocp_hopping), relaxation 1.28936 with n_p hip and
# knee at their upper bound 10; discrete designs n_p (10, 10, 2) 1.29067, (9, 10, 2) 1.29293, (10, 10, 1)
# 1.29563, (9, 10, 1) 1.29775; reported (10, 10, 2), K 128.4 / 221.3 / 178.6 N m/rad: 1.29067, 70.3 %
# below the baseline, 0.10 % above the relaxation; every sensitivity agrees with its finite difference
# (n_p knee -0.4424 / -0.4424); design FEASIBLE (margin +0.456, knee gearhead peak torque); closed loop
# with the scaled gains 0.55 deg; open loop 0.007 deg, velocity 5.1 %, current 24.7 % of its small peak
# (0.13 A, within the 0.2 A floor): status ok. The design file solved cold from the pipeline's guess
# diverges in the first continuation stage (dual infeasibility 1e11 after 160 iterations).
description: "BioBiped1 hopping OCP with co-design of K and n_p per joint group: flight >= 200 ms, clearance >= 5 cm, |U| <= 24 V and the units' ratings, minimum electrical energy"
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
  joints:
    # maxon RE 30 60 W 24 V (310007) + GP 32 C 66:1 (166940) from the catalog, with their ratings
    # (imposed on the OCP: ocp.constraints.ratings) and the gearhead's 70 % efficiency
    hip:
      motor: "310007"
      gearhead: "166940"
      lever_ratio: 3.0
      stiffness_nm_per_rad: 260.0
      damping_nm_s_per_rad: 0.05
    knee:
      motor: "310007"
      gearhead: "166940"
      lever_ratio: 3.0
      stiffness_nm_per_rad: 100.0
      damping_nm_s_per_rad: 0.05
    ankle:
      motor: "310007"
      gearhead: "166940"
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
  transcription: {kind: radau, degree: 2}
  mesh: {intervals: 160, flight_share: 0.5}
  cycle: {min_s: 0.25, max_s: 0.6}
  symmetry: mirror
  anchor: liftoff
  constraints:
    voltage: {enabled: true}
    joint_range: {enabled: true}
    flight_time: {enabled: true, min_s: 0.2}
    clearance: {enabled: true, min_m: 0.05}
    # without these two the optimizer shrinks stance to a 3 ms impulsive bounce between collocation
    # points (234 BW peak GRF; the re-simulation misses it by 24 deg): measured, see the report
    stance_time: {enabled: true, min_s: 0.08}
    peak_grf: {enabled: true, max_bw: 6.0}
  objective: {positive_work: 1.0, joule_losses: 0.1}
  # The problem's mesh: 160 intervals of Radau IIA degree 2 (L-stable, order 3); the coarse
  # continuation stages use degree 3, with which the 40-interval mesh resolves the contact steps
  # (degree 2 there failed the 0.3 mm step: README "Local optima").
  # continuation: a 40-interval solve with a 30x softer contact (3 mm smoothing, friction velocity
  # 0.3 m/s), sharpened on that mesh to 1 mm, 0.55 mm, 0.3 mm and 0.173 mm, interpolated onto the
  # 160-interval mesh and re-solved there at 0.173 mm, then the problem's own contact (each stage
  # warm-started; a step that fails or jumps is halved by ocp.step_control). Measured with the catalog
  # units and their ratings (9 solves, 1163 iterations, 100 s on 2 cores with the compile cache warm):
  # 4.339412813444346 (positive work 4.141 J, Joule 1.983 J), the same to the last digit on a second
  # run; peak |U| 8.21 / 10.13 / 8.60 V, the knee's gearhead peak torque at its 7.5 N m rating (exceeded
  # between collocation points by less than 2 %, counted as held: design margin -0.00002).
  continuation:
    - {contact_smoothing_m: 3.0e-3, friction_velocity_m_per_s: 0.3, intervals: 40, transcription: &radau3 {kind: radau, degree: 3}}
    - {contact_smoothing_m: 1.0e-3, friction_velocity_m_per_s: 0.1, intervals: 40, transcription: *radau3}
    - {contact_smoothing_m: 5.5e-4, friction_velocity_m_per_s: 0.055, intervals: 40, transcription: *radau3}
    - {contact_smoothing_m: 3.0e-4, friction_velocity_m_per_s: 0.03, intervals: 40, transcription: *radau3}
    - {contact_smoothing_m: 1.7320508e-4, friction_velocity_m_per_s: 0.017320508, intervals: 40, transcription: *radau3}
    - {contact_smoothing_m: 1.7320508e-4, friction_velocity_m_per_s: 0.017320508}
  initial_guess: pipeline
  settle_cycles: 3
  # MUMPS with AMD ordering (IPOPT's automatic choice made each iteration about 8x slower here); the
  # 160-interval stage started from the 40-interval solution runs IPOPT's monotone barrier from 1e-3
  solver: {max_iter: 1000, tol: 1.0e-6, mumps_pivot_order: 0, mesh_start_mu_init: 1.0e-3}
  # the catalog motors' inductance is a state (a 0.2 ms electrical time constant): at 160 intervals the open-loop
  # re-simulation departs by 12.0 % of a joint's peak velocity and 11.1 % of its peak current, and the step-3
  # controller (the paper's gains) by 5.52 deg / 22.6 mm over 5 cycles (measured): the tolerances say so
  design:
    stiffness_nm_per_rad:
      hip: {min: 50.0, max: 1000.0}
      knee: {min: 50.0, max: 1000.0}
      ankle: {min: 50.0, max: 1000.0}
    lever_ratio:
      hip: {min: 1.0, max: 10.0}
      knee: {min: 1.0, max: 10.0}
      ankle: {min: 1.0, max: 10.0}
    lever_ratio_choices: [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]
    rounding_steps: 2
    finite_difference_step: 0.02
    closed_loop_gains: scaled
  resimulation: {velocity_tolerance: 0.15, current_tolerance: 0.15, closed_loop_joint_tolerance_deg: 6.0,
                 closed_loop_base_tolerance_m: 0.025}
