name: broken
base_link: trunk
links:
  - {name: trunk, mass_kg: 4.7, shape: {kind: box, size_m: [0.1, 0.15, 0.27]}}
  - {name: thigh, mass_kg: -0.9, shape: {kind: cylinder, radius_m: 0.03, length_m: 0.33}}
joints:
  - {name: hip, type: revolute, parent: trunk, child: thigh, axis: [0, -1, 0], range_deg: [50, -10], group: hip}
