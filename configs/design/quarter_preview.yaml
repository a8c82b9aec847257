# The preview LQR as a design family (issue 22): the LQR's references and the look-ahead sensor's range searched
# beside the plain LQR's, on the quarter bus on ISO 8608 class C at 20 m/s (python -m sim.design, docs/design.md).
# preview_m is preview.range_m, the road ahead each scan covers (0.02 m a sample at 20 m/s: 1 m is 50 samples,
# 0.05 s); its exact values are the 1 kHz loop's (sim.design.preview), the plain LQR's the continuous loop's.
name: quarter_preview
vehicle: quarter_bus
roads:
  - {road_class: C, speed_m_s: 20.0}
objectives: [wk_rms_body_acc_m_s2, rms_suspension_travel_m, rms_force_n]
# constraints: left out, so all three with their defaults (as configs/design/quarter_iso_c.yaml)
families:
  lqr: {travel_ref_m: [0.001, 1.0], tyre_ref_m: [0.0001, 0.1], force_ref_n: [100.0, 100000.0]}
  preview_lqr: {travel_ref_m: [0.001, 1.0], tyre_ref_m: [0.0001, 0.1], force_ref_n: [100.0, 100000.0],
                preview_m: [0.02, 4.0]}
search: {trials: 200, population: 40, seed: 0}
verify: {points: 1, seeds: 3, duration_s: 30.0}
