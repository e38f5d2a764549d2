# yaml-language-server: $schema=../schemas/problem.schema.json
# Vertical hopping of a one-legged hopper with hip and knee only (problems/robots/one_leg_hopper.yaml):
# the paper's hopping profile (hip 0 -> 20 deg, knee -10 -> -50 deg, 0.32 s cycle) and Table I
# units on both joints; contact and filter settings as problems/biobiped1_hopping.yaml.
description: "One-legged hopper (hip + knee), 3.125 Hz hopping profile, Table I units (RE 30 + GP 32 C 66:1)"
robot: robots/one_leg_hopper.yaml
motion:
  kind: hopping
reference:
  kind: hopping
  q1_deg: {hip: 0.0, knee: -10.0}
  q2_deg: {hip: 20.0, knee: -50.0}
  cycle_s: 0.32
  turnaround_s: 0.010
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
contact:
  stiffness_n_per_m_pow: 2.0e6
  exponent: 1.5
  damping_s_per_m: 3.0
  friction_coefficient: 0.8
  friction_velocity_m_per_s: 0.01
pipeline:
  duration_s: 1.5
  stiff_pd:
    kp: {hip: 200.0, knee: 60.0}
    kd: {hip: 50.0, knee: 13.0}
  motor_pd:
    kp: {hip: 32.0, knee: 32.0}
    kd: {hip: 5.0, knee: 5.0}
  feedforward: true
  derivative_filter: {cutoff_hz: 10.0}
  integrator: {method: cvodes, rtol: 1.0e-5, atol: 1.0e-7, output_step_s: 0.001}
