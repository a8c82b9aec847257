# The preview LQR on the full bus (issue 22): every corner its own scan (preview_lqr, preview.rear: own) against
# the rear wheels reading the front wheels' scans (preview_lqr_wheelbase, rear: wheelbase: no rear sensors), beside
# the per-corner LQR without preview, on ISO 8608 class C at 20 m/s, the two tracks coherent (python -m sim.design,
# docs/design.md). The sensor is given, not searched: a 2-m scan 50 ms late (configs/design/preview_delay.yaml), so
# the three families search the same three LQR references. Without a delay the front's record is the rear wheel's
# own scan exactly (6 m / (20 m/s x 1 ms) = 300 periods, whole) and the two preview families would be one
# (tests/test_preview_bus.py). Both are exact on the 1 kHz loop (sim.design.bus_sampled.preview_values), the LQR
# on the continuous loop.
name: full_preview
vehicle: full_bus
base_config: configs/design/preview_delay.yaml
roads:
  - {road_class: C, speed_m_s: 20.0}
objectives: [wk_rms_body_acc_m_s2, rms_suspension_travel_m, rms_force_n]
# constraints: left out, so all three with their defaults, at every corner
families:
  lqr: {travel_ref_m: [0.001, 1.0], tyre_ref_m: [0.0001, 0.1], force_ref_n: [100.0, 100000.0]}   # per corner
  preview_lqr: {travel_ref_m: [0.001, 1.0], tyre_ref_m: [0.0001, 0.1], force_ref_n: [100.0, 100000.0]}
  preview_lqr_wheelbase: {travel_ref_m: [0.001, 1.0], tyre_ref_m: [0.0001, 0.1], force_ref_n: [100.0, 100000.0]}
search: {trials: 200, population: 40, seed: 0}
verify: {points: 1, seeds: 3, duration_s: 60.0}
