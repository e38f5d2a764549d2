# yaml-language-server: $schema=../../schemas/sweep.schema.json
# The highest hop each catalog unit can do within its ratings, with the motion optimized for it
# (biped-ocp batch): BioBiped1's hopping OCP of biobiped1_hopping_sizing.yaml (its mesh, contact
# continuation and regularizations) maximizing the clearance at mid-flight, every rating of the unit
# imposed; units RE 25 / RE 30 / RE 40 (24 V) with every compatible gearhead of reduction 40..120, at
# n_p 3 on every joint. Every design starts from the base design's optimum (job.warm_start: base: the
# paper's RE 30 + GP 32 C solved cold once per worker), so local and Dask runs give the same records; a
# design whose solve from there fails within 400 iterations is "no feasible motion found" from that start.
# The report draws the task frontier: the highest clearance found against the actuator mass (the best
# found from that start, not a bound).
description: "BioBiped1 hopping: the highest clearance found per catalog unit within its ratings (OCP)"
base: ../biobiped1_hopping_sizing.yaml
overrides:
  - report.animation=false
  - "ocp.objective={clearance: 1.0, joule_losses: 0.001}"
  - ocp.constraints.clearance.min_m=0.01
  - ocp.solver.max_iter=400
job:
  kind: ocp
  timeout_s: 1800
  warm_start: base
axes:
  - kind: units
    motors: ["118752", "310007", "148867"]   # RE 25 20 W, RE 30 60 W, RE 40 150 W, all 24 V
    gearheads: compatible
    ratio_min: 40
    ratio_max: 120
  - kind: values
    name: n_p
    field: "actuators.joints.*.lever_ratio"
    values: [3.0]
report:
  objective: mass
  best: 10
  full_reports: 0
