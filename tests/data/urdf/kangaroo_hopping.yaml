# Vertical hopping of the hand-written URDF test robot tests/data/urdf/kangaroo.urdf (sagittal
# reduction: ankles locked at 10 deg, the arm abducted 20 deg with the hand following it).
description: "URDF import test: kangaroo.urdf hopping"
robot:
  urdf: kangaroo.urdf
  joints:
    hip_l: {group: hip, leg: left}
    knee_l: {group: knee, range_deg: [-120.0, 0.0]}
    hip_r: {group: hip}
    knee_r: {group: knee, leg: right, range_deg: [-120.0, 0.0]}
  locked: {ankle_l: 10.0, ankle_r: 10.0, shoulder: 20.0}
  contacts:
    - {name: heel_l, sphere: foot_l, index: 0, foot: left}
    - {name: toe_l, sphere: foot_l, index: 1, foot: left}
    - {name: heel_r, sphere: foot_r, foot: right}
    - {name: toe_r, frame: foot_r, offset_m: [0.09, 0.0, -0.05], foot: right}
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
pipeline:
  duration_s: 0.64
  stiff_pd:
    kp: {hip: 200.0, knee: 60.0}
    kd: {hip: 50.0, knee: 13.0}
  motor_pd:
    kp: {hip: 32.0, knee: 32.0}
    kd: {hip: 5.0, knee: 5.0}
