# A design study of the quarter bus on ISO 8608 class C at 20 m/s (python -m sim.design, docs/design.md): the
# semi-active clipped laws (the ideal law's force where it dissipates, else none: controllers/semi_active.py),
# searched on simulation alone (each design 3 seeds x 60 s in the lean loop of sim.run), beside the active
# skyhook they clip (exact), on the default actuator (the law's own force applied).
name: quarter_semi_active
vehicle: quarter_bus
roads:
  - {road_class: C, speed_m_s: 20.0}
objectives: [wk_rms_body_acc_m_s2, rms_suspension_travel_m]
families:
  skyhook: {c_sky: [100.0, 200000.0]}
  sa_skyhook: {c_sky: [100.0, 200000.0]}
  sa_hybrid: {c_sky: [100.0, 200000.0], c_ground: [100.0, 50000.0]}
search: {trials: 16, population: 8, seed: 0}
verify: {points: 2, seeds: 3, duration_s: 60.0}   # the seeds and duration of the simulated families' search too
