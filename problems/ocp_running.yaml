# yaml-language-server: $schema=../schemas/problem.schema.json
# Periodic running of BioBiped1 at 2.0 m/s by trajectory optimization.
# Robot, lever ratios n_p = 2 / 1 / 2, springs 280 / 130 / 250 N m/rad and the human-foot contact as in
# biobiped1_running.yaml (whose pipeline runs the paper's human angles at 1.3 m/s: the pipeline is run
# for the record, the initial guess is the template gait, see running.guess). The units: maxon RE 40
# 150 W 24 V (148867) + GP 42 C 43:1 (203120) from the catalog, with their ratings imposed
# (ocp.constraints.ratings) and the gearhead's 72 % efficiency. The paper's running units (RE 30 310007 +
# GP 32 C 166940, Table I) cannot run this task within their ratings: their catalog records' optimum
# without the ratings needs 16.8 N m at the hip gearhead (7.5 N m intermittent) and is INFEASIBLE by
# the design verdict (margin -1.25, measured).
# The OCP: a symmetric running gait solved on half a cycle (t = 0 at the left foot's lift-off, a
# flight phase of at least 40 ms, then the right foot's stance; at T/2 the legs swap and the base has
# advanced by 2.0 m/s x T/2), free cycle time in [0.4, 1.0] s, |U| <= 24 V, joint ranges, peak
# vertical GRF <= 4 BW (the pipeline's human angles give 10 BW heel impacts on these legs), swing
# foot >= 1 cm above the ground during stance, minimum electrical energy (positive electrical work
# from the supply plus a small Joule-loss term, as ocp_hopping).
description: "BioBiped1 periodic running OCP at 2.0 m/s: flight phase, peak GRF <= 4 BW, |U| <= 24 V, minimum electrical energy"
robot: robots/biobiped1.yaml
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
  # the motor's inductance neglected: its electrical time constant L / R = 82 uH / 0.299 ohm = 0.27 ms is a
  # tenth of the 80-interval mesh's 2.6 ms; with it as a state the final stage crawled (dual infeasibility
  # near 5e-3 after 700 iterations, stopped: measured)
  inductance: neglected
  joints:
    hip:
      motor: "148867"
      gearhead: "203120"
      lever_ratio: 2.0
      stiffness_nm_per_rad: 280.0
      damping_nm_s_per_rad: 0.05
    knee:
      motor: "148867"
      gearhead: "203120"
      lever_ratio: 1.0
      stiffness_nm_per_rad: 130.0
      damping_nm_s_per_rad: 0.05
    ankle:
      motor: "148867"
      gearhead: "203120"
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
    flight_time: {enabled: true, min_s: 0.04}
    clearance: {enabled: false}
    stance_time: {enabled: true, min_s: 0.08}
    peak_grf: {enabled: true, max_bw: 4.0}
  # the positive work smoothed (softplus, 1 W): with the exact epigraph form the final 80-interval stage
  # did not converge (dual infeasibility stalled near 0.05 for 1500 iterations, IPOPT regularizing the
  # Hessian at every step; widths 0.1 and 0.01 W neither within 5 minutes: measured). The outcome gives the
  # exact integral beside the objective's term and the bound on their difference
  objective: {positive_work: 1.0, joule_losses: 0.1, work_smoothing_w: 1.0}
  # continuation: (1) 30 intervals, a 10x softer contact and friction and the gearheads' efficiency switch
  # 20 W wide, without the ratings (from the template guess); (2) the problem's 80 intervals, contact and
  # 0.5 W switch, still without the ratings; the final solve imposes every rating, started from (2) with
  # its multipliers. With the 0.5 W switch from the template guess the first stage diverged (dual
  # infeasibility 1e11-1e13); with the ratings imposed in every stage the final one crawled (objective
  # 28.3 and dual infeasibility 2e-2 after 570 iterations, stopped: measured)
  continuation:
    - {contact_smoothing_m: 1.0e-3, friction_velocity_m_per_s: 0.5, intervals: 30, efficiency_switch_w: 20.0, ratings: false}
    - {intervals: 80, ratings: false}
  initial_guess: pipeline
  settle_cycles: 1
  # MUMPS with AMD ordering (IPOPT's automatic choice is 7): the same three stages in 84 s instead of 164 s
  # of solve (696 vs 807 iterations, J 16.845 vs 16.839; measured at load 3-7)
  solver: {max_iter: 1500, tol: 1.0e-6, mumps_pivot_order: 0, mesh_start_mu_init: 1.0e-3}
  # closed loop: the step-3 controller servos the joints only, nothing regulates the forward speed, so
  # the base's x drifts (27 mm over five cycles, 4 m, measured before this tolerance was set); the base
  # height stayed within 3 mm. Joint tolerance as ocp_hopping's.
  resimulation: {closed_loop_cycles: 5, closed_loop_joint_tolerance_deg: 5.0, closed_loop_base_tolerance_m: 0.05}
