# yaml-language-server: $schema=../../schemas/robot.schema.json
# BioBiped1, sagittal model of Radkhah & von Stryk, IROS 2011, Fig. 3, with its units' mounts: the robot of
# biobiped1.yaml (the same links and joints) whose link masses carry the problem's motor-gear units
# (robot: robots/biobiped1_unit_masses.yaml in a problem file; `run` and `optimize` carry the masses,
# `size`, `compare` and sweeps that swap units refuse such a robot until they carry them too).
# Frames: x forward, y left, z up. Zero position: legs straight down, feet flat.
# All sagittal joints rotate about -y so that hip + = flexion (thigh forward),
# knee 0 = straight and negative = flexion, ankle + = dorsiflexion (toes up).
# Figures from the paper: trunk 150 mm wide x 270 mm high, 4.7 kg; thigh and shank 330 mm,
# 0.9 kg each; foot 67 mm high x 100 mm long, 0.45 kg; total 9.2 kg; link cylinders of radius
# 20-40 mm with uniform mass. Chosen here (the paper does not give them): trunk depth 100 mm
# (box), thigh radius 30 mm, shank radius 25 mm, foot as a 20 mm-radius cylinder along x whose
# sole lies 67 mm below the ankle; ankle 25 mm in front of the heel; hip joints 75 mm either
# side of the trunk's mid-plane at the trunk's lower edge. The trunk tilt joint is fixed at zero.
name: BioBiped1
source: "Radkhah & von Stryk, IROS 2011, Fig. 3 (masses, lengths, joint ranges); radii and contact geometry chosen"
base_link: trunk
links:
  - name: trunk
    mass_kg: 4.7
    shape: {kind: box, size_m: [0.10, 0.15, 0.27], center_m: [0.0, 0.0, 0.135]}
  - name: thigh_r
    mass_kg: 0.9
    shape: {kind: cylinder, radius_m: 0.030, length_m: 0.33, axis: [0, 0, 1], center_m: [0.0, 0.0, -0.165]}
  - name: shank_r
    mass_kg: 0.9
    shape: {kind: cylinder, radius_m: 0.025, length_m: 0.33, axis: [0, 0, 1], center_m: [0.0, 0.0, -0.165]}
  - name: foot_r
    mass_kg: 0.45
    shape: {kind: cylinder, radius_m: 0.020, length_m: 0.10, axis: [1, 0, 0], center_m: [0.025, 0.0, -0.047]}
  - name: thigh_l
    mass_kg: 0.9
    shape: {kind: cylinder, radius_m: 0.030, length_m: 0.33, axis: [0, 0, 1], center_m: [0.0, 0.0, -0.165]}
  - name: shank_l
    mass_kg: 0.9
    shape: {kind: cylinder, radius_m: 0.025, length_m: 0.33, axis: [0, 0, 1], center_m: [0.0, 0.0, -0.165]}
  - name: foot_l
    mass_kg: 0.45
    shape: {kind: cylinder, radius_m: 0.020, length_m: 0.10, axis: [1, 0, 0], center_m: [0.025, 0.0, -0.047]}
joints:
  - {name: hip_r, type: revolute, parent: trunk, child: thigh_r, origin_m: [0.0, -0.075, 0.0], axis: [0, -1, 0], range_deg: [-10, 50], group: hip, actuator_mount: {link: trunk, position_m: [0.0, -0.05, 0.05]}}
  - {name: knee_r, type: revolute, parent: thigh_r, child: shank_r, origin_m: [0.0, 0.0, -0.33], axis: [0, -1, 0], range_deg: [-90, 0], group: knee, actuator_mount: {link: thigh_r, position_m: [0.0, 0.0, -0.06]}}
  - {name: ankle_r, type: revolute, parent: shank_r, child: foot_r, origin_m: [0.0, 0.0, -0.33], axis: [0, -1, 0], range_deg: [-60, 20], group: ankle, actuator_mount: {link: shank_r, position_m: [0.0, 0.0, -0.06]}}
  - {name: hip_l, type: revolute, parent: trunk, child: thigh_l, origin_m: [0.0, 0.075, 0.0], axis: [0, -1, 0], range_deg: [-10, 50], group: hip, actuator_mount: {link: trunk, position_m: [0.0, 0.05, 0.05]}}
  - {name: knee_l, type: revolute, parent: thigh_l, child: shank_l, origin_m: [0.0, 0.0, -0.33], axis: [0, -1, 0], range_deg: [-90, 0], group: knee, actuator_mount: {link: thigh_l, position_m: [0.0, 0.0, -0.06]}}
  - {name: ankle_l, type: revolute, parent: shank_l, child: foot_l, origin_m: [0.0, 0.0, -0.33], axis: [0, -1, 0], range_deg: [-60, 20], group: ankle, actuator_mount: {link: shank_l, position_m: [0.0, 0.0, -0.06]}}
# Motor-gear units: the link masses above are taken to hold the paper's units, a maxon RE 30 60 W 24 V
# (310007) with a GP 32 C 66:1 (166940) on every joint (Table I). Their masses, from the shipped
# catalog (catalogs/maxon_catalog.yaml): RE 30 310007 0.26 kg (source CN268214), GP 32 C 166940
# 0.19 kg (source MGDB), 0.45 kg a unit; the trunk holds two (0.9 of its 4.7 kg), each thigh and
# each shank one (0.45 of 0.9 kg), the feet none. Where they sit is chosen here, not taken from the
# paper: the hip units in the trunk 50 mm above the hip axes and 50 mm either side of the mid-plane,
# the knee units on the thigh axis 60 mm below the hip, the ankle units on the shank axis 60 mm below
# the knee. A problem whose unit has a known mass adds its mass less these 0.45 kg at the mount
# (biped_ocp.model.mounts); with the paper's units, or a unit of unknown mass, the model is the one
# the link masses alone give.
included_actuator_mass_kg: {hip: 0.45, knee: 0.45, ankle: 0.45}
contacts:
  - {name: heel_r, link: foot_r, position_m: [-0.025, 0.0, -0.067], foot: right}
  - {name: toe_r, link: foot_r, position_m: [0.075, 0.0, -0.067], foot: right}
  - {name: heel_l, link: foot_l, position_m: [-0.025, 0.0, -0.067], foot: left}
  - {name: toe_l, link: foot_l, position_m: [0.075, 0.0, -0.067], foot: left}
