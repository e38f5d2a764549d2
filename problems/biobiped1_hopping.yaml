# yaml-language-server: $schema=../schemas/problem.schema.json
# Synchronous two-legged hopping of BioBiped1 (Radkhah & von Stryk, IROS 2011, Sec. V-A, Table I).
# Choices the paper does not give (documented here, checked by the tests and the report):
# - hopping profile: a sigma-smoothed triangle wave between q1 and q2 (constant joint speed with
#   short turnarounds), which reproduces the reported peak joint speeds 21 / 42 / 37 rpm;
# - contact: Hunt-Crossley, k = 2e6 N/m^1.5, c = 3 s/m, mu = 0.8 at heel and toe points;
# - derivative filter: zero-phase 4th-order Butterworth at 10 Hz before differentiating theta_c
#   (the paper does not give it; at 40 Hz the feedforward makes every joint saturate, see README);
# - turnaround of the profile 10 ms: peak reference speeds 21.4 / 42.7 / 37.4 rpm.
# Modelling choices of the controller and of the contact the paper does not state (measured on this
# file, 1.5 s; see also `biped-ocp sensitivity`):
# - back-EMF: step 3's controller inverts eq. (1) with the simulated motor speed (the state dtheta,
#   as an encoder would measure it): U = R_a/k_t tau_cmd/(e z) + k_v z dtheta, not k_v z dtheta_c;
# - only derivatives are filtered: dtheta_c and ddtheta_c come from the derivative filter, while the
#   feedforward tau_mc = I* ddtheta_c + d* dtheta_c + tau_st (eq. 5) takes step 1's raw tau_st (its
#   touch-down spikes included) and the P term kp (theta_c - theta) the raw theta_c of eq. (4);
# - toe-only contact: q1 and q2 keep the sole pitched toe-down (hip + knee + ankle from -45 to -30 deg;
#   measured sole pitch 32-45 deg stiff, 35-54 deg elastic), so the heel points stay at least 50.6 mm
#   (stiff) / 55.4 mm (elastic) above the ground and all of the vertical impulse goes through the two
#   toe points (heel force zero at every sample); the heel points are never used in hopping.
description: "BioBiped1 hopping, 3.125 Hz, Table I settings, RE 30 310007 + GP 32 C 166940 (n_g = 66)"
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
