# The paper's runs as published: Table 1, the gains of Section 4 and an
# unlimited actuator force. Units are SI throughout.

run:
  controller: pid        # a registered controller, or "all" for every one
  road: step             # step | bump
  seed: 0                # episode seed: the same seed gives the same episode

simulation:
  timestep_s: 0.001      # physics step
  control_period_s: 0.001  # the controller runs once per period (1 kHz); a multiple of the step
  duration_s: 5.0        # the paper's figures span 0-5 s
  integrator: RK4        # RK4 | Euler | implicit | implicitfast

plant:                   # Table 1 of the paper
  m1: 2500.0             # bus body mass, kg
  m2: 320.0              # suspension (wheel) mass, kg
  k1: 80000.0            # suspension spring constant, N/m
  k2: 500000.0           # wheel and tyre spring constant, N/m
  c1: 350.0              # suspension damping constant, N s/m
  c2: 15020.0            # wheel and tyre damping constant, N s/m

nonlinear:               # the paper's linear plant (docs/nonlinear.md)
  tyre_liftoff: false
  bump_stops: false
  spring_hardening: false
  damper_asymmetric: false
  damper_quadratic: false
  semi_active: false

actuator:
  force_limit_n: null     # unlimited, as in the paper
  bandwidth_hz: null      # an ideal actuator, as in the paper
  rate_limit_n_s: null

roads:
  step:                  # the bus leaving a pothole (the paper's road input)
    height_m: 0.1
    rise_time_s: 0.02    # (1 - cos) rise, so that W' stays finite
    start_s: 0.0
  bump:                  # a (1 - cos) speed hump
    height_m: 0.08
    length_m: 3.0
    speed_m_s: 10.0      # 36 km/h
    start_m: 2.0         # distance from the wheel to the bump's start at t = 0

controllers:             # parameters of each registered controller
  passive: {}
  p:   {kp: 126143.0}                             # N/m, gains of Section 4
  pi:  {kp: 126143.0, ki: 167433.0}               # ki in N/(m s)
  pd:  {kp: 126143.0, kd: 283452.0}               # kd in N s/m
  pid: {kp: 126143.0, ki: 167433.0, kd: 283452.0}
  skyhook: {c_sky: 18400.0}          # N s/m: body damping ratio 0.7 on k1 k2/(k1+k2) (controllers/skyhook.py)
  groundhook: {c_ground: 4000.0}     # N s/m: wheel-mode damping ratio 0.56 -> 0.71
  hybrid: {c_sky: 18400.0, c_ground: 4000.0}
  lqr:                   # controllers/lqr.py: J = (Y1''/a)^2 + (travel/s)^2 + (tyre/t)^2 + (F/Fr)^2
    acc_ref_m_s2: 1.0
    travel_ref_m: 0.05
    tyre_ref_m: 0.005
    force_ref_n: 5000.0
    m1: 2500.0           # the design model: Table 1 (not linked to plant.*: robustness runs)
    m2: 320.0
    k1: 80000.0
    k2: 500000.0
    c1: 350.0
    c2: 15020.0
  nn:                    # Table 2 as published, with a plain gradient step (see docs/nn.md)
    kp: 126143.0         # N/m, the P controller beside the network (Section 4's Kp)
    learning_rate: 0.0001  # eta (Table 2)
    momentum: 0.01       # mu (Table 2)
    alpha: 0.8           # Table 2
    beta: 0.8            # Table 2
    n_linear: 6          # Table 2: 6 + 6
    n_nonlinear: 6
    activation: tanh     # Table 2: HT
    iterations: 50000    # N (Table 2)
    update: plain        # theta += eta * e * dy/dtheta + mu * last step
    recurrence_bound: null  # no bound
    leakage: 0.0
    force_scale_n: 1.0   # the network's output and its error in N, as written
    inputs:
      suspension_deflection: 0.01
      suspension_velocity: 0.1
      body_velocity: 0.1
      body_acceleration: 1.0
    weights: null        # on-line learning from the initial weights, as the paper describes
    init_seed: 0
    init_scale: 0.1
    learn_online: true
  nn_coupled:            # the coupled network (docs/coupled.md) with nn's Table 2 values above, for the bus
    kp: 126143.0
    learning_rate: 0.0001
    momentum: 0.01
    alpha: 0.8
    beta: 0.8
    n_linear_per_station: 6
    n_nonlinear_per_station: 6
    activation: tanh
    update: plain
    recurrence_bound: null
    leakage: 0.0
    force_scale_n: 1.0
    inputs:
      suspension_deflection: 0.01
      suspension_velocity: 0.1
      body_velocity: 0.1
      body_acceleration: 1.0
    coupling: full
    output_feedback: station
    weights: null
    init_seed: 0
    init_scale: 0.1
    learn_online: true
