# yaml-language-server: $schema=../schemas/problem.schema.json
# Synchronous two-legged hopping of BioBiped1 AS BUILT (paper Secs. II and VI): knee and ankle driven by
# unidirectional SEAs (the extensor cable only pulls: knee extension +, ankle plantarflexion -), the
# flexors passive springs (robots/biobiped1_built.yaml); the hip a bidirectional SEA as simulated.
# Step 2 asks a u-SEA cable only for the pulling part of the stiff robot's torque (theta_c = q_st,
# cable just slack, where the stiff actuator pushed); the passive flexors, part of the stiff robot's
# dynamics too, carry the rest. Everything else as biobiped1_hopping.yaml (paper Sec. V-A, Table I):
#
# Synchronous two-legged hopping of BioBiped1 (Radkhah & von Stryk, IROS 2011, Sec. V-A, Table I).
# Choices the paper does not give (documented here, checked by the tests and the report):
# - hopping profile: a sigma-smoothed triangle wave between q1 and q2 (constant joint speed with
#   short turnarounds), which reproduces the reported peak joint speeds 21 / 42 / 37 rpm;
# - contact: Hunt-Crossley, k = 2e6 N/m^1.5, c = 3 s/m, mu = 0.8 at heel and toe points;
# - derivative filter: zero-phase 4th-order Butterworth at 10 Hz before differentiating theta_c
#   (the paper does not give it; at 40 Hz the feedforward makes every joint saturate, see README);
# - turnaround of the profile 10 ms: peak reference speeds 21.4 / 42.7 / 37.4 rpm.
description: "BioBiped1 as built (u-SEA knee and ankle, passive flexors) hopping, 3.125 Hz, Table I units"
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
      sea: unidirectional
      pull_direction: 1      # extensor cable: knee extension
    ankle:
      motor: *re30
      gearhead: *gp32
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
