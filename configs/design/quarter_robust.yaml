# The robust and H2 syntheses as design families (issue 23): their performance weights searched, beside the
# LQR's, on the quarter bus on ISO 8608 class C at 20 m/s (python -m sim.design, docs/design.md). Each hinf
# design is a synthesis (about 0.6 s), so the hinf family has fewer trials; weights that admit no controller
# are infeasible designs.
name: quarter_robust
vehicle: quarter_bus
roads:
  - {road_class: C, speed_m_s: 20.0}
objectives: [wk_rms_body_acc_m_s2, rms_suspension_travel_m, rms_force_n]
# constraints: left out, so all three with their defaults (as configs/design/quarter_iso_c.yaml)
families:
  hinf: {travel_ref_m: [0.005, 0.5], tyre_ref_m: [0.0005, 0.05], force_ref_n: [500.0, 50000.0]}
  h2: {travel_ref_m: [0.005, 0.5], tyre_ref_m: [0.0005, 0.05], force_ref_n: [500.0, 50000.0]}
  lqr: {travel_ref_m: [0.001, 1.0], tyre_ref_m: [0.0001, 0.1], force_ref_n: [100.0, 100000.0]}
search: {trials: 120, population: 20, seed: 0}
verify: {points: 3, seeds: 3, duration_s: 60.0}
