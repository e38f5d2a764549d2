# yaml-language-server: $schema=../../schemas/sweep.schema.json
# 516 designs of BioBiped1 hopping, each checked by the three-step pipeline (biped-ocp batch).
# Units from the maxon catalog: RE 25 / RE 30 / RE 40 (24 V) with every compatible gearhead of
# reduction 30..160 (43 motor-gear units; motor + gearhead mass 0.3 to 1.0 kg per joint, so the
# Pareto front of mass against energy means something) x n_p 2, 3, 4 on every joint x knee spring
# stiffness 60..240 N m/rad. 0.96 s of motion (three hopping cycles) per design.
description: "BioBiped1 hopping: catalog units x n_p x knee stiffness, three-step pipeline"
base: ../biobiped1_hopping_catalog.yaml
overrides:
  - pipeline.duration_s=0.96
  - report.animation=false
job:
  kind: pipeline
  timeout_s: 120
axes:
  - kind: units
    motors: ["118752", "310007", "148867"]   # RE 25 20 W, RE 30 60 W, RE 40 150 W, all 24 V
    gearheads: compatible
    ratio_min: 30
    ratio_max: 160
  - kind: values
    name: n_p
    field: "actuators.joints.*.lever_ratio"
    values: [2.0, 3.0, 4.0]
  - kind: range
    name: k_knee
    field: actuators.joints.knee.stiffness_nm_per_rad
    start: 60.0
    stop: 240.0
    num: 4
report:
  objective: mass
  best: 10
  full_reports: 3
