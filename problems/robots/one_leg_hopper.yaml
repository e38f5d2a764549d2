# yaml-language-server: $schema=../../schemas/robot.schema.json
# A one-legged vertical hopper with hip and knee only (no ankle): a test of the tool on a robot
# whose actuated groups differ from BioBiped1's (hip, knee, ankle x 2).
# Frames: x forward, y left, z up. Zero position: leg straight down. Joints rotate about -y
# (hip + = flexion, knee 0 = straight, negative = flexion), as BioBiped1.
# Dimensions: BioBiped1's thigh and shank (330 mm, 0.9 kg); a half trunk (2.35 kg) since one leg
# carries it; the sole is a 100 mm plate at the shank's end, represented by its heel and toe points
# 25 mm behind and 75 mm in front of the shank axis.
name: OneLegHopper
source: "biped_ocp test robot: BioBiped1 (Radkhah & von Stryk, IROS 2011, Fig. 3) thigh and shank, half trunk"
base_link: trunk
links:
  - name: trunk
    mass_kg: 2.35
    shape: {kind: box, size_m: [0.10, 0.10, 0.20], center_m: [0.0, 0.0, 0.10]}
  - name: thigh
    mass_kg: 0.9
    shape: {kind: cylinder, radius_m: 0.030, length_m: 0.33, axis: [0, 0, 1], center_m: [0.0, 0.0, -0.165]}
  - name: shank
    mass_kg: 0.9
    shape: {kind: cylinder, radius_m: 0.025, length_m: 0.33, axis: [0, 0, 1], center_m: [0.0, 0.0, -0.165]}
joints:
  - {name: hip, type: revolute, parent: trunk, child: thigh, origin_m: [0.0, 0.0, 0.0], axis: [0, -1, 0], range_deg: [-10, 50], group: hip}
  - {name: knee, type: revolute, parent: thigh, child: shank, origin_m: [0.0, 0.0, -0.33], axis: [0, -1, 0], range_deg: [-90, 0], group: knee}
contacts:
  - {name: heel, link: shank, position_m: [-0.025, 0.0, -0.33], foot: sole}
  - {name: toe, link: shank, position_m: [0.075, 0.0, -0.33], foot: sole}
