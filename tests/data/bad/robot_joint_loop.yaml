# Two extra links that are each other's parent: a loop that never reaches the base link.
name: BioBiped1
source: "Radkhah & von Stryk, IROS 2011, Fig. 3 (masses, lengths, joint ranges); radii and contact geometry chosen"
base_link: trunk
links:
  - {name: loop_a, mass_kg: 0.1, shape: {kind: box, size_m: [0.05, 0.05, 0.05]}}
  - {name: loop_b, mass_kg: 0.1, shape: {kind: box, size_m: [0.05, 0.05, 0.05]}}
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
  - {name: loop_a, type: revolute, parent: loop_b, child: loop_a, axis: [0, 1, 0]}
  - {name: loop_b, type: revolute, parent: loop_a, child: loop_b, axis: [0, 1, 0]}
  - {name: hip_r, type: revolute, parent: trunk, child: thigh_r, origin_m: [0.0, -0.075, 0.0], axis: [0, -1, 0], range_deg: [-10, 50], group: hip}
  - {name: knee_r, type: revolute, parent: thigh_r, child: shank_r, origin_m: [0.0, 0.0, -0.33], axis: [0, -1, 0], range_deg: [-90, 0], group: knee}
  - {name: ankle_r, type: revolute, parent: shank_r, child: foot_r, origin_m: [0.0, 0.0, -0.33], axis: [0, -1, 0], range_deg: [-60, 20], group: ankle}
  - {name: hip_l, type: revolute, parent: trunk, child: thigh_l, origin_m: [0.0, 0.075, 0.0], axis: [0, -1, 0], range_deg: [-10, 50], group: hip}
  - {name: knee_l, type: revolute, parent: thigh_l, child: shank_l, origin_m: [0.0, 0.0, -0.33], axis: [0, -1, 0], range_deg: [-90, 0], group: knee}
  - {name: ankle_l, type: revolute, parent: shank_l, child: foot_l, origin_m: [0.0, 0.0, -0.33], axis: [0, -1, 0], range_deg: [-60, 20], group: ankle}
contacts:
  - {name: heel_r, link: foot_r, position_m: [-0.025, 0.0, -0.067], foot: right}
  - {name: toe_r, link: foot_r, position_m: [0.075, 0.0, -0.067], foot: right}
  - {name: heel_l, link: foot_l, position_m: [-0.025, 0.0, -0.067], foot: left}
  - {name: toe_l, link: foot_l, position_m: [0.075, 0.0, -0.067], foot: left}
