# yaml-language-server: $schema=../schemas/problem.schema.json
# The lowest per-joint peak voltages found for motions near the paper's hopping reference, on the
# catalog unit of the paper's joints with every rating imposed. The value is a local optimum of a
# non-convex problem (the best found, an upper bound on the true minimum for this tracking band, not a
# lower bound on what any controller needs); the motion it finds need not leave the ground, and a
# narrower band gives a higher value.
# One periodic OCP on one 0.32 s cycle (fixed, t = 0 at the reference's t = 0), the supply bound
# lifted: minimize the sum over the six joints of the peak |U| (epigraph variables) while every
# actuated joint stays within 11 deg of the reference at every collocation point. 11 deg is no
# tighter than the pipeline's own tracking error on its settled (4th) cycle: 4.1 / 9.6 / 2.3 deg
# (hip / knee / ankle, measured with this file's units and pipeline settings). The pipeline's motion
# is then nearly admissible, so the value found should lie below the pipeline's peak commands (24.0 /
# 24.0 / 23.5 V on that cycle, hip and knee clipped at the supply). A Joule-loss term of weight 1e-3
# separates optima of equal peaks. Robot and pipeline as in biobiped1_hopping.yaml.
# Measured (2 cores): status ok, 38.7656 in 92 + 54 + 30 iterations, 40 s; peak |U| 8.28 / 3.45 /
# 7.65 V; the hip's RMS motor torque at its rating (the binding limit: 1.5 % over it between the
# collocation points, within the 2 % allowed); the same unit on the pipeline's motion is infeasible
# (hip supply voltage 1.18, RMS torque 1.07: `biped-ocp run` on this file).
# Contact: 10x softer penetration smoothing (1e-3 m) and friction velocity (0.1 m/s) than the
# shipped 1e-4 m / 0.01 m/s, for the pipeline (the comparison) and the OCP alike: at the shipped
# values the final IPOPT stage had not converged after 2200 s (measured on the paper's Table I
# units; the softer stage solves in 19 iterations). Closed-loop re-simulation tolerance 11 deg: the
# same controller's own tracking error of the paper's reference is 9.6 deg.
description: "Lowest peak voltage per joint found (a local optimum) within 11 deg of the paper's hopping reference, RE 30 + GP 32 C rated (supply lifted)"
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
  # the motors' inductance neglected, as in the paper's eq. (1): with it a state (a 0.2 ms electrical
  # time constant) the 160-interval optimum's open-loop re-simulation departs by 27.6 % of a joint's
  # peak current (measured)
  inductance: neglected
  # the gearheads' motoring/back-driven efficiency switch 10 W wide (default 0.5 W): this problem's
  # joints work near zero power much of the cycle, and at 0.5 W the switch's sign changes between
  # collocation points leave the re-simulated hip RMS motor torque 3.6 % above what the OCP held at
  # its points (5 W: 2.2 %; 10 W: 1.5 %, within the 2 % allowed; measured at 160 intervals)
  efficiency_switch_w: 10.0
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
  # continuation: 40 intervals with a 20 W efficiency switch, then 160 intervals at the file's, both
  # without the ratings (an NLP of their own); then the problem with every rating imposed
  continuation:
    - {intervals: 40, efficiency_switch_w: 20.0, ratings: false}
    - {intervals: 160, ratings: false}
  initial_guess: pipeline
  settle_cycles: 3
  # MUMPS with AMD ordering (measured: the same optimum, 38.0443, 9.39 / 1.92 / 7.71 V, in 79 + 20
  # iterations and 3.9 s of solve against 98 + 24 iterations and 5.2 s with the automatic choice)
  solver: {max_iter: 1000, tol: 1.0e-6, mumps_pivot_order: 0}
  resimulation: {closed_loop_joint_tolerance_deg: 11.0}
