# The nonlinear plant's verdict study (issue 22): configs/design/quarter_nonlinear.yaml's plant and road (bump
# stops and tyre lift-off on; ISO C at 30 m/s, where the linear passive bus's 3 sigma of travel passes the
# 0.08 m stops), with every design simulated on 3 seeds of 60 s (the seeds' mean is each objective), so that the
# families' order is not one road sample's. Four families: the retuned passive suspension, the active skyhook,
# its semi-active clipped law, and the LQR (python -m sim.design, docs/design.md; about 5 min of CPU, so not in CI's doc-figure test).
name: quarter_nonlinear_seeds
vehicle: quarter_bus
base_config: configs/design/nonlinear_plant.yaml
roads:
  - {road_class: C, speed_m_s: 30.0}
objectives: [wk_rms_body_acc_m_s2, rms_suspension_travel_m]
constraints: {tyre_load: {}}
families:
  passive: {c1: [300.0, 40000.0], k1: [40000.0, 800000.0]}
  skyhook: {c_sky: [2000.0, 200000.0]}
  sa_skyhook: {c_sky: [2000.0, 200000.0]}
  lqr: {travel_ref_m: [0.002, 0.3], force_ref_n: [300.0, 30000.0]}
search: {trials: 20, population: 6, seed: 0}
verify: {points: 0, seeds: 3, duration_s: 60.0}
