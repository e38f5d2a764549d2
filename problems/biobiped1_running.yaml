# yaml-language-server: $schema=../schemas/problem.schema.json
# Running of BioBiped1 from human mean joint angles (Radkhah & von Stryk, IROS 2011, Sec. V-B, Table I).
# The paper's human data are not public: the reference is the BMC-RIC mean running cycle at
# 2.5 m/s (Fukuchi, Duarte & Ferber, CC BY 4.0; shipped in biped_ocp/data/gait with attribution),
# time-scaled to the paper's cycle time 0.8621 s, left leg half a cycle after the right.
# The base moves in x and z with the trunk pitch held, as on a boom (the paper does not balance
# the trunk).
# Choices the paper does not give (Table I values untouched):
# - reference.clip_to_range: the robot cannot leave its joint ranges (hip -13.7 < -10 deg at push-off,
#   ankle 22.1 > 20 deg at mid-stance); clipping also keeps the stance hip 1 cm higher at toe-off,
#   which halves how early the swing heel lands (kinematic estimate 44 -> 22 ms).
# - motion.initial_speed_m_per_s 1.3: the speed the human angles give the robot's 0.727 m legs with
#   the stance foot not slipping (mean 1.35 m/s; 1.48 m/s unclipped); the stiff robot settles at
#   1.33 m/s whatever the start (2.1 m/s is braked away in the first step: the human's 2.1 m/s needs
#   the human's longer legs). initial_clearance_m 3 mm: the heel touches 10 ms in instead of
#   carrying the weight at t = 0, so theta_c (eq. 4) does not start with a jump that puts the
#   right hip motor at its no-load speed (24 V back-EMF) for the first 7 ms.
# - contact: a human foot with shoe as in PredSim (KULeuvenNeuromechanics/PredSim,
#   AdaptOpenSimModel/add_contact_spheres.m: Simbody SmoothSphereHalfSpaceForce, stiffness 1e6,
#   radius 0.032 m, dissipation 2 s/m, mu 0.8, transition velocity 0.2 m/s). Each sphere is
#   F = 8.4e4 N/m^1.5 d^1.5 (1 + 1.5 c v) (Simbody: k' = 0.5*1e6^(2/3), F = 4/3 k' sqrt(R k') d^1.5),
#   the same Hunt-Crossley law as here; one heel/toe point stands for three spheres: 2.5e5 N/m^1.5
#   (5 mm at 1 BW, 8 mm at 2 BW). The stiff 2e6 N/m^1.5 / 3 s/m / 0.01 m/s setting gave 26 BW
#   spikes and a CVODES failure in step 3; softer ground alone does not remove the impacts (below).
# - derivative filter 20 Hz: 10 Hz smooths theta_c so much that the elastic robot leaves the stiff
#   robot's gait (collapse or failure); 15 Hz fails at 1.25 s, 25-40 Hz reach the voltage limit.
# Known limitation: the human angles on these legs (toe contact only 75 mm ahead of the ankle) lower
# the hip in the last 10 % of stance, so the swing heel lands 20-30 ms early, still moving forward
# at ~2 m/s and down at ~0.8 m/s, and the servoed legs take that impact: 10-11 BW per step next to
# 1.6-2.6 BW stance humps (human 2.17 BW); the hips come within 0.05 V of 24 V at the re-landing.
# No contact setting fixes this (a 2 cm-soft 5e4 N/m^1.5 floor still gives 5.6 BW).
# Modelling choices of the controller the paper does not state (as in the hopping files):
# - back-EMF: step 3's controller inverts eq. (1) with the simulated motor speed (the state dtheta,
#   as an encoder would measure it): U = R_a/k_t tau_cmd/(e z) + k_v z dtheta, not k_v z dtheta_c;
# - only derivatives are filtered: dtheta_c and ddtheta_c come from the derivative filter, while the
#   feedforward tau_mc = I* ddtheta_c + d* dtheta_c + tau_st (eq. 5) takes step 1's raw tau_st (its
#   impact spikes included) and the P term kp (theta_c - theta) the raw theta_c of eq. (4);
# - contact at heel and toe: unlike hopping both points carry load (measured over 1.5 s, elastic
#   robot: heel 31 / 36 %, toe 20 / 14 % of the vertical impulse, right / left foot).
description: "BioBiped1 running from human data, 0.8621 s cycle, Table I settings"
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
  joints:
    hip:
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
      lever_ratio: 2.0
      stiffness_nm_per_rad: 280.0
      damping_nm_s_per_rad: 0.05
    knee:
      motor: *re30
      gearhead: *gp32
      lever_ratio: 1.0
      stiffness_nm_per_rad: 130.0
      damping_nm_s_per_rad: 0.05
    ankle:
      motor: *re30
      gearhead: *gp32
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
  motor_pd:
    kp: {hip: 16.0, knee: 16.0, ankle: 16.0}
    kd: {hip: 2.0, knee: 2.0, ankle: 2.0}
  feedforward: true
  derivative_filter: {cutoff_hz: 20.0}
  integrator: {method: cvodes, rtol: 1.0e-5, atol: 1.0e-7, output_step_s: 0.001}
