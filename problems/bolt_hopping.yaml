# yaml-language-server: $schema=../schemas/problem.schema.json
# Vertical hopping of ODRI's Bolt, a biped without ankles (hip abduction, hip and knee flexion per leg),
# imported from its URDF (problems/robots/bolt/bolt.urdf, a copy of the file in the example-robot-data
# package; licences in problems/robots/bolt/README.md) and reduced to the sagittal plane: both hip
# abductions locked at 0 deg, hip and knee flexion kept, the feet (URDF links FL_FOOT, FR_FOOT) as the
# contact points. Bolt's joints turn about +y: hip + = extension, knee + = flexion (the opposite signs of
# BioBiped1's). The profile is the paper's hopping profile in those signs, on the catalog's maxon RE 30
# 310007 + GP 32 C 166940 (the paper's units, with their ratings) and springs scaled to Bolt's 1.3 kg.
description: "Bolt (ODRI) from its URDF, sagittal reduction, 3.125 Hz hopping profile, RE 30 + GP 32 C"
robot:
  urdf: robots/bolt/bolt.urdf
  joints:
    FL_HFE: {group: hip, leg: left, range_deg: [-90.0, 90.0]}
    FL_KFE: {group: knee, leg: left, range_deg: [0.0, 120.0]}
    FR_HFE: {group: hip, leg: right, range_deg: [-90.0, 90.0]}
    FR_KFE: {group: knee, leg: right, range_deg: [0.0, 120.0]}
  locked: {FL_HAA: 0.0, FR_HAA: 0.0}
  contacts:
    - {name: foot_l, frame: FL_FOOT, foot: left}
    - {name: foot_r, frame: FR_FOOT, foot: right}
motion:
  kind: hopping
reference:
  kind: hopping
  q1_deg: {hip: 0.0, knee: 10.0}
  q2_deg: {hip: -20.0, knee: 50.0}
  cycle_s: 0.32
  turnaround_s: 0.010
actuators:
  supply_voltage_v: 24.0
  # the gearheads' motoring/back-driven efficiency switch 10 W wide (default 0.5 W): Bolt's joints work
  # near zero power much of the cycle; at 0.5 W the OCP's final stage needed 945 iterations and its
  # optimum's open-loop re-simulation departed by 26 % of a joint's peak velocity (measured)
  efficiency_switch_w: 10.0
  joints:
    hip:
      motor: "310007"
      gearhead: "166940"
      lever_ratio: 1.0
      stiffness_nm_per_rad: 40.0
      damping_nm_s_per_rad: 0.05
    knee:
      motor: "310007"
      gearhead: "166940"
      lever_ratio: 1.0
      stiffness_nm_per_rad: 20.0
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
    kp: {hip: 40.0, knee: 20.0}
    kd: {hip: 4.0, knee: 2.0}
  motor_pd:
    kp: {hip: 32.0, knee: 32.0}
    kd: {hip: 5.0, knee: 5.0}
  feedforward: true
  derivative_filter: {cutoff_hz: 10.0}
  integrator: {method: cvodes, rtol: 1.0e-5, atol: 1.0e-7, output_step_s: 0.001}
# optimize: both legs in the OCP (symmetry none: the optimizer's mirror pairs joints by _l/_r name
# suffixes, and Bolt's are FL_/FR_ prefixes), a coarser mesh than problems/ocp_hopping.yaml, the
# ratings imposed in the final stage (the continuation's stages without them, the first with a 20 W
# switch). Measured (2 cores, 114-138 s, twice): solved, 0.73953 J, flight 202 ms, clearance 5.3 cm, design
# FEASIBLE (margin +0.392, knee gearhead peak torque), energies within 0.2 % of the re-simulation's,
# closed loop 0.24 deg; but status implausible: the open-loop re-simulation departs by 40 % of a
# joint's peak velocity at the interval boundaries (the touch-down between collocation points; README
# "Known limitations"). With the paper's Table I units the final stage did not solve (1000 iterations).
ocp:
  transcription: {kind: radau, degree: 2}
  mesh: {intervals: 80, flight_share: 0.5}
  cycle: {min_s: 0.25, max_s: 0.6}
  symmetry: none
  anchor: liftoff
  constraints:
    voltage: {enabled: true}
    joint_range: {enabled: true}
    flight_time: {enabled: true, min_s: 0.2}
    clearance: {enabled: true, min_m: 0.05}
    stance_time: {enabled: true, min_s: 0.08}
    peak_grf: {enabled: true, max_bw: 6.0}
  objective: {positive_work: 1.0, joule_losses: 0.1}
  continuation:
    - {contact_smoothing_m: 3.0e-3, friction_velocity_m_per_s: 0.3, intervals: 40, efficiency_switch_w: 20.0, ratings: false}
    - {contact_smoothing_m: 1.0e-3, friction_velocity_m_per_s: 0.1, intervals: 40, ratings: false}
    - {contact_smoothing_m: 3.0e-4, friction_velocity_m_per_s: 0.03, intervals: 40, ratings: false}
    - {contact_smoothing_m: 1.7320508e-4, friction_velocity_m_per_s: 0.017320508, ratings: false}
  initial_guess: pipeline
  settle_cycles: 3
  solver: {max_iter: 1000, tol: 1.0e-6, mumps_pivot_order: 0, mesh_start_mu_init: 1.0e-3}
