# A design study on the nonlinear plant (issue 22): bump stops and tyre lift-off on (configs/design/
# nonlinear_plant.yaml), so no family is evaluated by the linear exact statistics: every design is simulated in
# MuJoCo on the study's ISO road (the verification's seeds x duration_s each), and nothing is verified (no exact
# value). ISO C at 30 m/s, where the passive bus's 3 sigma of travel (0.155 m) passes the 0.08 m stops
# (python -m sim.design, docs/design.md). Kept small: every trial is a MuJoCo run.
name: quarter_nonlinear
vehicle: quarter_bus
base_config: configs/design/nonlinear_plant.yaml
roads:
  - {road_class: C, speed_m_s: 30.0}
objectives: [wk_rms_body_acc_m_s2, rms_suspension_travel_m]
constraints: {tyre_load: {}}
families:
  passive: {c1: [1000.0, 20000.0]}
  skyhook: {c_sky: [2000.0, 100000.0]}
search: {trials: 6, population: 3, seed: 0}
verify: {points: 0, seeds: 1, duration_s: 20.0}
