# A design study of the quarter bus across a speed bump and a pothole (python -m sim.design, docs/design.md):
# ride comfort on ISO 8608 class C at 20 m/s (exact, stationary) against the peak suspension travel and the
# settling time of the transients (simulated: each design driven over the config's roads.bump, 8 cm, and
# roads.pothole, 5 cm deep, both at 10 m/s, for 6 s each in the lean loop of sim.run; the worst of the two).
name: quarter_bump
vehicle: quarter_bus
roads:
  - {road_class: C, speed_m_s: 20.0}
  - {road: bump, duration_s: 6.0}
  - {road: pothole, duration_s: 6.0}
objectives: [wk_rms_body_acc_m_s2, peak_deflection_m, settling_time_s]
# constraints: left out, so all three with their defaults on the ISO road (3-sigma travel within the rattle
# space, 3-sigma dynamic tyre load below the static load, 3-sigma force within 20 kN); a design that has not
# settled by the end of a run is infeasible
families:
  skyhook: {c_sky: [100.0, 200000.0]}
  pd: {kp: [100.0, 1000000.0], kd: [100.0, 1000000.0]}
  lqr: {travel_ref_m: [0.001, 1.0], tyre_ref_m: [0.0001, 0.1], force_ref_n: [100.0, 100000.0]}
search: {trials: 48, population: 12, seed: 0}
verify: {points: 0}   # the MuJoCo verification is the stationary objectives'; the transient ones are simulated
