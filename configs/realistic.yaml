# A realistic actuator and sensors (sim/suite/realism.py), laid over configs/default.yaml:
#   python -m sim.run --ctrl skyhook --road iso --config configs/realistic.yaml
# Units are SI throughout. The plant and roads are those of default.yaml.

simulation:
  control_period_s: 0.002  # a 500 Hz suspension ECU; physics stays at 1 ms

nonlinear:                 # the plant a real bus is (docs/nonlinear.md)
  tyre_liftoff: true       # the tyre pushes but cannot pull: the wheel leaves the road on the 0.1 m step
  bump_stops: true         # the travel ends in stops (default.yaml's rattle space): the passive 0.1 m step reaches them
  spring_hardening: true   # k1 (s + eps s^3), default.yaml's eps
  damper_asymmetric: true  # rebound 3 x c1

actuator:
  force_limit_n: 20000.0   # as default.yaml: close to the quarter body's 24.5 kN static load
  bandwidth_hz: 10.0       # first-order lag: a hydraulic or electromagnetic actuator's force bandwidth
  rate_limit_n_s: 500000.0 # 0 to 20 kN in no less than 40 ms

sensors:                   # Gaussian noise std of each sensor (white; no drift, no bias)
  suspension_deflection_std_m: 0.0005   # displacement transducer across the suspension, 0.5 mm
  suspension_velocity_std_m_s: 0.01     # its derivative, filtered
  body_acceleration_std_m_s2: 0.05      # MEMS accelerometer on the body
  body_velocity_std_m_s: 0.005          # body accelerometer integrated (high-passed)
  wheel_acceleration_std_m_s2: 0.2      # accelerometer on the wheel hub (a harsher place)
  wheel_velocity_std_m_s: 0.01          # wheel accelerometer integrated
