# yaml-language-server: $schema=../schemas/problem.schema.json
# Periodic two-legged hopping of BioBiped1 AS BUILT by trajectory optimization (paper Secs. II, VI):
# knee and ankle driven by unidirectional SEAs (the extensor cable only pulls: knee extension +,
# ankle plantarflexion -) with passive monoarticular flexor springs (robots/biobiped1_built.yaml),
# the hip a bidirectional SEA. The real robot hopped with 200 ms flight and 5 cm ground clearance:
# does the OCP find that with the paper's units (Table I, eta = 1, 24 V)? Everything else as
# problems/ocp_hopping.yaml (the b-SEA robot), so the two optima compare: flight >= 200 ms,
# toe/heel clearance >= 5 cm at mid-flight, |U| <= 24 V, minimum electrical energy per cycle,
# free cycle time in [0.25, 0.6] s, x(T) = x(0), t = 0 at lift-off; both legs together (mirrored).
# The initial guess is the settled cycle of problems/biobiped1_hopping_built.yaml's pipeline.
# The NLP's plant replaces each cable's max(0, tau) by softplus(tau, 0.1 N m) (ocp.cable_smoothing_nm:
# at most 0.069 N m above the exact torque, below 1e-6 N m beyond 1.2 N m of slack or pull); the
# re-simulations use the exact max.
# Driver peak current, motor speed and gearhead torque limits: not given by the paper (off).
# Measured (`biped-ocp optimize problems/ocp_hopping_built.yaml`, see README): with the cables kept
# taut (cable_tension >= 0.5 N m below) every stage solves (Solve_Succeeded, 79 s), both
# re-simulations within tolerance: 22.1 (21.2 J positive work, 9.4 J Joule per cycle), peak |U|
# 24.0 / 23.7 / 11.7 V, against the b-SEA robot's 6.56 on the same machine (6.3 J, 2.4 J, 13.3 /
# 7.7 / 5.2 V; 11.5 on another machine, where IPOPT reached another local optimum).
description: "BioBiped1 as built (u-SEA knee/ankle, passive flexors) hopping OCP: flight >= 200 ms, clearance >= 5 cm, |U| <= 24 V, minimum electrical energy"
robot: robots/biobiped1_built.yaml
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
      sea: unidirectional
      pull_direction: 1      # extensor cable: knee extension
    ankle:
      motor: "310007"
      gearhead: "166940"
      lever_ratio: 3.0
      stiffness_nm_per_rad: 290.0
      damping_nm_s_per_rad: 0.05
      sea: unidirectional
      pull_direction: -1     # extensor (plantarflexor) cable: ankle plantarflexion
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
    clearance: {enabled: true, min_m: 0.05}
    # without these two the optimizer shrinks stance to a 3 ms impulsive bounce between collocation
    # points (234 BW peak GRF; the re-simulation misses it by 24 deg): measured, see the report
    stance_time: {enabled: true, min_s: 0.08}
    peak_grf: {enabled: true, max_bw: 6.0}
    # every u-SEA cable pulls >= 0.5 N m all cycle (taut). Without it the optimum (objective 5.85)
    # let the knee and ankle cables sit within 0.5 N m of slack 93-96 % of the flight, where the NLP's
    # softplus cable (0.1 N m) still pulls and the exact one does not: the open-loop re-simulation
    # missed it by 16.4 deg and the closed loop by 30 deg (status implausible). At 0.5 N m the smooth
    # cable is exact to 7e-4 N m; at 1.5 N m (measured) the objective was 83.7 with every joint at
    # 24 V and the closed loop drifted 19 deg over 5 cycles
    cable_tension: {enabled: true, min_nm: 0.5}
  objective: {positive_work: 1.0, joule_losses: 0.1}
  # continuation: a 40-interval solve with a 10x softer contact, interpolated onto the 160-interval
  # mesh (monotone barrier from 1e-3, solver.mesh_start_mu_init), re-solved there, then a 3x softer
  # contact, then the problem's own contact (each stage warm-started); measured with the cable
  # tension: 484 + 81 + 86 + 21 iterations, all Solve_Succeeded. (Sharpening the cables instead,
  # a stage at cable_smoothing_nm 0.03 after the 0.1 optimum, diverged: constraint violation 3.8.)
  continuation:
    - {contact_smoothing_m: 1.0e-3, friction_velocity_m_per_s: 0.1, intervals: 40}
    - {contact_smoothing_m: 1.0e-3, friction_velocity_m_per_s: 0.1}
    - {contact_smoothing_m: 3.0e-4, friction_velocity_m_per_s: 0.03}
  initial_guess: pipeline
  settle_cycles: 3
  cable_smoothing_nm: 0.1
  # MUMPS with AMD ordering (8x faster per iteration than the automatic choice on ocp_hopping).
  # CasADi's derivatives of the expanded NLP (hessian: expanded), not the per-point ones: measured on
  # the machine of 2026-12-24, the per-point path (the same derivatives to rounding) reached an optimum
  # the step-3 controller cannot hold (closed loop 20.8 deg / 28.1 mm over five cycles: implausible);
  # this one re-simulates within tolerance (open loop 0.053 deg, closed loop 1.11 deg / 2.9 mm), 81 s
  solver: {max_iter: 1000, tol: 1.0e-6, mumps_pivot_order: 0, mesh_start_mu_init: 1.0e-3, hessian: expanded}
