# yaml-language-server: $schema=../../schemas/sweep.schema.json
# The shipped problem files, each screened against the whole maxon catalog (every motor x
# compatible gearhead x n_p 1..10) at three supply voltages: which units could drive the motion.
description: "Shipped problems x supply voltage: analytic catalog screen"
job:
  kind: screen
  screen_scope: catalog
  timeout_s: 300
axes:
  - kind: problems
    files: [../biobiped1_hopping.yaml, ../biobiped1_hopping_catalog.yaml, ../biobiped1_running.yaml]
  - kind: values
    name: supply_v
    field: actuators.supply_voltage_v
    values: [24.0, 36.0, 48.0]
report:
  objective: mass
  best: 9
  full_reports: 0
