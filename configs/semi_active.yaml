# The realistic plant of configs/realistic.yaml with a semi-active damper in place of the actuator
# (issue 14 item 4, docs/nonlinear.md), laid over configs/default.yaml:
#   python -m sim.run --ctrl all --road bump --config configs/semi_active.yaml
#   python -m sim.benchmark --config configs/semi_active.yaml --ctrl passive sa_skyhook sa_skyhook_onoff
# Every controller's requested force becomes the nearest the damper gives (F = -c s', c in [c_min, c_max]).
# Units are SI throughout. Keep the nonlinear and sensors sections equal to realistic.yaml's.

simulation:
  control_period_s: 0.002  # a 500 Hz suspension ECU, as realistic.yaml; physics stays at 1 ms

nonlinear:                 # realistic.yaml's plant, plus the damper
  tyre_liftoff: true
  bump_stops: true
  spring_hardening: true
  damper_asymmetric: true
  semi_active: true              # default.yaml's c_min 1 000, c_max 25 000 N s/m and 10 ms response time

actuator:
  force_limit_n: 20000.0   # bounds the requests (the controllers clip to it); the damper's force is -c s'
  bandwidth_hz: null       # the damper's response time is its lag (sim.config refuses both)
  rate_limit_n_s: null

sensors:                   # as realistic.yaml
  suspension_deflection_std_m: 0.0005
  suspension_velocity_std_m_s: 0.01
  body_acceleration_std_m_s2: 0.05
  body_velocity_std_m_s: 0.005
  wheel_acceleration_std_m_s2: 0.2
  wheel_velocity_std_m_s: 0.01
