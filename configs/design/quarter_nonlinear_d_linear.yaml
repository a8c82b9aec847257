# The linear plant's twin of configs/design/quarter_nonlinear_d.yaml (issue 22): the same road (ISO D at 20 m/s),
# families, ranges, search and no constraint, on the paper's linear plant (no stops, no lift-off), so every design
# is evaluated by the exact stationary statistics: the ranking the nonlinear study is set beside (python -m
# sim.design, docs/design.md; a few seconds of CPU, no MuJoCo verification).
name: quarter_nonlinear_d_linear
vehicle: quarter_bus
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
