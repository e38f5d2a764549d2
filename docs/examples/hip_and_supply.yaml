# yaml-language-server: $schema=../../schemas/sweep.schema.json
# The worked example of docs/batch.md: the catalog unit of the hopping problem, two hip lever ratios at two supply
# voltages, each design simulated by the full pipeline on a short motion (4 jobs).
name: hip_and_supply
description: "hip lever ratio x supply voltage, pipeline on 0.32 s of hopping"
base: ../../problems/biobiped1_hopping_catalog.yaml
overrides: [pipeline.duration_s=0.32]
job: {kind: pipeline, timeout_s: 300}
axes:
  - {kind: values, name: hip_np, field: actuators.joints.hip.lever_ratio, values: [3.0, 4.0]}
  - {kind: values, name: supply_v, field: actuators.supply_voltage_v, values: [24.0, 36.0]}
report: {objective: margin, best: 4, full_reports: 0}
