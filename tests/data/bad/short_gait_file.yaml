# A gait CSV of 21 rows (every 5 %): enough for the loader, too few for the
# default 12-harmonic fit (25 samples below 100 %); validate passed it and run refused it.
description: "BioBiped1 running from human data, 0.8621 s cycle, Table I settings"
robot: ../../../problems/robots/biobiped1.yaml
motion:
  kind: running
  initial_speed_m_per_s: 1.3
  initial_clearance_m: 0.003
reference:
  kind: running
  file: gait_21_rows.csv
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
