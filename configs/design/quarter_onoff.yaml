# The on-off (two-state) semi-active skyhook as a design family (issue 22) beside the clipped skyhook, both
# simulated (no linear form), on the quarter bus on ISO 8608 class C at 20 m/s (python -m sim.design,
# docs/design.md). The on-off damper's hard and soft settings are searched, c_off below c_on in every design.
# Kept small: every trial is a 30-s MuJoCo run.
name: quarter_onoff
vehicle: quarter_bus
roads:
  - {road_class: C, speed_m_s: 20.0}
objectives: [wk_rms_body_acc_m_s2, rms_suspension_travel_m]
families:
  sa_skyhook: {c_sky: [2000.0, 50000.0]}
  sa_skyhook_onoff: {c_on: [5000.0, 50000.0], c_off: [0.0, 5000.0, linear]}
search: {trials: 8, population: 4, seed: 0}
verify: {points: 0, seeds: 1, duration_s: 30.0}
