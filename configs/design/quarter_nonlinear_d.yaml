# A design study where the nonlinearities bind for the designs themselves (issue 22): ISO D at 20 m/s, where on
# the linear plant no design keeps 3 sigma of the dynamic tyre load below the static load (the nine-road table,
# docs/design.md) and the passive bus's 3 sigma of travel (0.25 m) is three times the 0.08 m stops; bump stops
# and tyre lift-off on (configs/design/nonlinear_plant.yaml), so every design is simulated (2 seeds of 30 s, the
# seeds' mean each objective) and none verified. No constraint: the wheel lifts whatever the suspension there,
# and the stops bound the travel. Its twin on the linear plant, configs/design/quarter_nonlinear_d_linear.yaml,
# gives the linear plant's ranking on the same road (python -m sim.design, docs/design.md; ~2 min of CPU).
name: quarter_nonlinear_d
vehicle: quarter_bus
base_config: configs/design/nonlinear_plant.yaml
roads:
  - {road_class: D, speed_m_s: 20.0}
objectives: [wk_rms_body_acc_m_s2, rms_suspension_travel_m]
constraints: {}
families:
  passive: {c1: [300.0, 40000.0], k1: [40000.0, 800000.0]}
  skyhook: {c_sky: [2000.0, 200000.0]}
  lqr: {travel_ref_m: [0.002, 0.3], force_ref_n: [300.0, 30000.0]}
search: {trials: 12, population: 4, seed: 0}
verify: {points: 0, seeds: 2, duration_s: 30.0}
