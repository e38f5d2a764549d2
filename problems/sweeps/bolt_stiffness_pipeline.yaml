# yaml-language-server: $schema=../../schemas/sweep.schema.json
# Bolt imported from its URDF (problems/bolt_hopping.yaml): knee and hip spring stiffness, pipeline.
description: "Bolt (URDF import) hopping: knee x hip SEA stiffness, three-step pipeline"
base: ../bolt_hopping.yaml
overrides:
  - pipeline.duration_s=0.96
  - report.animation=false
job:
  kind: pipeline
  timeout_s: 180
axes:
  - kind: values
    name: k_knee
    field: actuators.joints.knee.stiffness_nm_per_rad
    values: [10.0, 20.0]
  - kind: values
    name: k_hip
    field: actuators.joints.hip.stiffness_nm_per_rad
    values: [20.0, 40.0]
report:
  objective: mass
  best: 4
  full_reports: 1
