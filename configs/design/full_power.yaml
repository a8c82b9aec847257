# A design study of the full bus on ISO 8608 class C at 20 m/s, the two tracks coherent (python -m sim.design,
# docs/design.md): the worst seat's comfort against the mean actuator power summed over the four corners
# (each corner's mean(|F (Y1' - Y2')|)), the power exact from each corner's stationary covariance of the force
# and the suspension velocity (sim.design.bus), and checked in MuJoCo at three points a family.
name: full_power
vehicle: full_bus
roads:
  - {road_class: C, speed_m_s: 20.0}
objectives: [wk_rms_body_acc_m_s2, mean_actuator_power_w]
families:
  skyhook: {c_sky: [100.0, 200000.0]}
  pd: {kp: [100.0, 1000000.0], kd: [100.0, 1000000.0]}
  lqr: {travel_ref_m: [0.001, 1.0], tyre_ref_m: [0.0001, 0.1], force_ref_n: [100.0, 100000.0]}   # per corner
  full_lqr: {travel_ref_m: [0.001, 1.0], tyre_ref_m: [0.0001, 0.1], force_ref_n: [100.0, 100000.0]}  # whole bus
search: {trials: 200, population: 40, seed: 0}
verify: {points: 3, seeds: 3, duration_s: 60.0}
