# A design study of the full bus on ISO 8608 class C at 20 m/s, the two tracks coherent (python -m sim.design,
# docs/design.md): the worst seat's comfort against the worst corner's rattle space and actuator effort.
name: full_iso_c
vehicle: full_bus
roads:
  - {road_class: C, speed_m_s: 20.0}
objectives: [wk_rms_body_acc_m_s2, rms_suspension_travel_m, rms_force_n]
# constraints: left out, so all three with their defaults, at every corner (3-sigma travel within the
# config's rattle space, 3-sigma dynamic tyre load below the static load, 3-sigma force within 20 kN)
families:
  passive: {c1: [100.0, 50000.0], k1: [10000.0, 400000.0]}   # the same c1, k1 at every corner
  skyhook: {c_sky: [100.0, 200000.0]}
  pd: {kp: [100.0, 1000000.0], kd: [100.0, 1000000.0]}
  pid: {kp: [100.0, 1000000.0], ki: [100.0, 1000000.0], kd: [100.0, 1000000.0]}
  lqr: {travel_ref_m: [0.001, 1.0], tyre_ref_m: [0.0001, 0.1], force_ref_n: [100.0, 100000.0]}   # per corner
  full_lqr: {travel_ref_m: [0.001, 1.0], tyre_ref_m: [0.0001, 0.1], force_ref_n: [100.0, 100000.0]}  # whole bus
search: {trials: 200, population: 40, seed: 0}
verify: {points: 3, seeds: 3, duration_s: 60.0}
