# Default configuration: Table 1 of Yildirim (2004) with a realistic actuator.
# Units are SI throughout; a key's suffix names its unit (_s, _m, _n, _m_s).
# configs/paper.yaml is the same plant as the paper ran it: unlimited force.

run:
  controller: pid        # a registered controller, or "all" for every one
  road: step             # step | bump | iso | sine | chirp | bumps | csv (half/full bus: step | bump | pothole | kerb | rig | iso | csv)
  seed: 0                # episode seed: the same seed gives the same episode
  vehicle: quarter_bus   # quarter_bus | half_bus | full_bus (bus: below; docs/bus.md)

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

nonlinear:               # the plant beyond the paper's linear one (docs/nonlinear.md); all off: the paper's plant, traces unchanged
  tyre_liftoff: false    # true: the tyre pushes but cannot pull, max(0, k2 d + c2 d') with d its compression; the wheel flies while that would be < 0 (every vehicle)
  bump_stops: false      # true: the suspension travel Y1 - Y2 ends in progressive rubber stops, springs inside the model (every corner)
  compression_travel_m: 0.08   # rattle space from rest to the compression (jounce) stop, m; > 0
  rebound_travel_m: 0.08       # from rest to the rebound stop, m; > 0
  stop_stiffness_n_m: [800000.0, 1600000.0, 4000000.0]  # the rate each stage adds, N/m: 10, 30 and 80 x k1 after 0, 10 and 20 mm
  stop_stage_spacing_m: 0.01   # travel between stages, m
  stop_stiffness_source: "assumption of this project, no measured bus bump stop at hand: a rubber stop stiffens as it is squeezed; 10, 30 and 80 x k1 over 20 mm"
  spring_hardening: false      # true: the spring force is k1 (s + eps s^3) (Duffing form), s = Y1 - Y2 from rest; tabled inside the model
  spring_epsilon_1_m2: 50.0    # eps, 1/m^2: +50 % rate-equivalent force at 10 cm (an assumption, no measured bus spring here)
  spring_table_start_m: 0.01   # the table of k1 eps s^3: |s| = start + i step, i = 0..stages, linear between, last slope beyond
  spring_table_step_m: 0.01
  spring_table_stages: 10
  damper_asymmetric: false     # true: rebound (s' > 0) damping damper_rebound_ratio x c1, compression c1
  damper_rebound_ratio: 3.0    # an assumption: dampers are commonly valved harder in rebound than in compression
  # -- issue 14 items 3 and 4: the quadratic and the semi-active damper (docs/nonlinear.md) --
  damper_quadratic: false      # true: the damper force is c1 s' + c_q s'|s'| (orifice flow: pressure ~ flow^2), tabled in s' inside the model
  damper_quadratic_n_s2_m2: 2000.0      # c_q, N s^2/m^2: +2 kN at 1 m/s (an assumption, no measured bus damper here)
  damper_quadratic_table_step_m_s: 0.1  # the table: exact at |s'| = i step, i = 0..stages, linear between, last slope beyond
  damper_quadratic_table_stages: 20
  semi_active: false           # true: the actuator is a continuously variable damper: F = -c s', c in [c_min, c_max] (every corner)
  semi_active_c_min_n_s_m: 1000.0       # c_min, N s/m (>= 0): the valve fully open
  semi_active_c_max_n_s_m: 25000.0      # c_max, N s/m: the valve closed (above skyhook's c_sky = 18 400)
  semi_active_response_time_s: 0.01     # time constant of the first-order lag of c, s (>= control period); an assumption of the order of MR and CVSA valves

actuator:
  # A realistic hydraulic actuator for a bus wheel station delivers about
  # 20 kN, close to the 24.5 kN static load of the quarter body. The paper's
  # runs are unlimited (configs/paper.yaml: null).
  force_limit_n: 20000.0
  bandwidth_hz: null     # first-order lag of the force, Hz; null: ideal (configs/realistic.yaml sets it)
  rate_limit_n_s: null   # bound on |dF/dt|, N/s; null: none

sensors:                 # Gaussian noise std on each observation, SI units; 0: a perfect sensor
  suspension_deflection_std_m: 0.0
  suspension_velocity_std_m_s: 0.0
  body_acceleration_std_m_s2: 0.0
  body_velocity_std_m_s: 0.0
  wheel_acceleration_std_m_s2: 0.0
  wheel_velocity_std_m_s: 0.0

preview:                 # road preview (docs/preview.md): a look-ahead sensor ahead of each wheel; off by default
  range_m: 0.0           # m of road ahead each scan covers, one sample per control period of travel; 0: no sensor
  delay_s: 0.0           # a scan reaches the controller this late, s; a whole number of control periods
  noise_std_m: 0.0       # Gaussian noise on each sample of each scan, m
  dropout: 0.0           # probability that a period's scan is lost (the controller keeps the last one), [0, 1]
  rear: own              # bus: own (every wheel its own sensor) | wheelbase (the rear wheels get the front wheels' scans of their track, wheelbase / speed old, instead) | both (own and the front's, fused)

roads:
  step:                  # the bus leaving a pothole (the paper's road input)
    height_m: 0.1
    rise_time_s: 0.02    # (1 - cos) rise, so that W' stays finite
    start_s: 0.0
    speed_m_s: 10.0      # half/full bus: the rear wheels meet the step wheelbase / speed later
  bump:                  # a (1 - cos) speed hump
    height_m: 0.08
    length_m: 3.0
    speed_m_s: 10.0      # 36 km/h
    start_m: 2.0         # distance from the wheel to the bump's start at t = 0
  iso:                   # ISO 8608 random road (sim/roads/iso8608.py), phases from run.seed
    road_class: C        # A (very good) .. H (very poor); Gd(0.1 /m) = 16e-6 m^3 x 4^(class index)
    speed_m_s: 20.0      # 72 km/h
    length_m: null       # m; null: the distance driven (speed x duration) + fade_in_m; 1 / length_m is the frequency spacing; a given length shorter than the drive is an error
    waviness: 2.0        # w of Gd(n) = Gd(n0) (n / n0)^-w
    n_min_cycles_m: 0.011  # the standard's band of spatial frequencies
    n_max_cycles_m: 2.83
    fade_in_m: 5.0       # (1 - cos) ramp of the amplitude, so that the bus starts at rest on level road
    coherence_model: isotropic   # half/full bus: left-right track coherence (sim/roads/two_track.py): isotropic (Dodds & Robson 1973, Kamash & Robson 1978) | independent | identical
    coherence_separation_m: null # m, the distance between the wheel tracks; null: bus.track_m
  sine:
    amplitude_m: 0.01
    frequency_hz: 1.0    # a 10 m wavelength at 10 m/s
    speed_m_s: 10.0      # W is a function of time; the speed places it on the road: half/full bus: the rear
                         # wheels meet it wheelbase / speed later; the preview sensor looks ahead along it
  chirp:                 # linear sweep, then the end frequency
    amplitude_m: 0.005
    start_hz: 0.5
    end_hz: 20.0
    sweep_s: 5.0
    speed_m_s: 10.0      # as the sine's
  bumps:                 # a sequence of equal (1 - cos) bumps
    count: 3
    height_m: 0.05
    length_m: 1.0
    spacing_m: 8.0       # start to start
    speed_m_s: 10.0
    start_m: 2.0
  csv:                   # a measured profile: rows distance_m,height_m (sim/roads/profiles.py)
    path: configs/roads/example_profile.csv  # relative: from the working folder, else the project
    speed_m_s: 10.0
    start_m: 0.0
    two_track_path: configs/roads/example_two_track.csv  # full bus: rows distance_m,left_m,right_m
  pothole:               # half/full bus: a (1 - cos) dip under the left track only
    depth_m: 0.05
    length_m: 1.0
    speed_m_s: 10.0
    start_m: 2.0         # distance from the front wheels to the pothole's start at t = 0
  kerb:                  # half/full bus: a (1 - cos) bump under one track only
    height_m: 0.1
    length_m: 1.0
    speed_m_s: 3.0       # a kerb is taken slowly
    start_m: 1.0
    side: left           # left | right (the half bus has the left track only)
  rig:                   # half/full bus: the in-phase four-post rig
    road: step           # any quarter-bus road (step | bump | iso | sine | chirp | bumps | csv) under every wheel at once

bus:                     # run.vehicle half_bus / full_bus (models/bus.py, docs/bus.md "Parameters and sources")
  # The full bus; the half bus is its left half (mass and inertias / 2). Each corner
  # carries Table 1 (plant.*) and a static sprung load of plant.m1 = M / 4.
  mass_kg: 10000.0       # body (sprung) mass M = 4 x 2500 kg
  pitch_inertia_kg_m2: 127500.0   # Iyy of a uniform 12 m x 2.55 m x 3 m box, M (l^2 + h^2) / 12
  roll_inertia_kg_m2: 12918.75    # Ixx, M (w^2 + h^2) / 12
  yaw_inertia_kg_m2: 125418.75    # Izz, M (l^2 + w^2) / 12 (no yaw joint)
  wheelbase_m: 6.0       # a = b = 3 m
  track_m: 2.1
  cg_x_m: 0.0            # centre of mass ahead of the wheelbase midpoint (|cg_x_m| < wheelbase / 2)
  cg_y_m: 0.0            # left of the track midpoint (|cg_y_m| < track / 2; 0 for the half bus)
  corners:               # a corner's own m2 k1 c1 k2 c2; null: plant.*
    fl: {m2: null, k1: null, c1: null, k2: null, c2: null}
    fr: {m2: null, k1: null, c1: null, k2: null, c2: null}
    rl: {m2: null, k1: null, c1: null, k2: null, c2: null}
    rr: {m2: null, k1: null, c1: null, k2: null, c2: null}
  seats:                 # passengers (sim/analysis/seats.py, docs/ride.md): x forward of the wheelbase midpoint, y left of the track midpoint, m; inside the 12 m x 2.55 m body
    - {name: driver, x_m: 5.2, y_m: 0.55}        # behind the front axle's overhang, left-hand drive
    - {name: front_left, x_m: 3.8, y_m: 0.8}     # the front row, over the front axle (3 m ahead)
    - {name: front_right, x_m: 3.8, y_m: -0.8}
    - {name: middle_left, x_m: 0.0, y_m: 0.8}    # between the axles
    - {name: middle_right, x_m: 0.0, y_m: -0.8}
    - {name: rear_left, x_m: -5.2, y_m: 0.8}     # the rear row, behind the rear axle
    - {name: rear_right, x_m: -5.2, y_m: -0.8}

controllers:             # parameters of each registered controller
  passive: {}
  p:   {kp: 126143.0}                             # N/m, gains of Section 4
  pi:  {kp: 126143.0, ki: 167433.0}               # ki in N/(m s)
  pd:  {kp: 126143.0, kd: 283452.0}               # kd in N s/m
  pid: {kp: 126143.0, ki: 167433.0, kd: 283452.0}
  skyhook: {c_sky: 18400.0}          # N s/m: body damping ratio 0.7 on k1 k2/(k1+k2) (controllers/skyhook.py)
  groundhook: {c_ground: 4000.0}     # N s/m: wheel-mode damping ratio 0.56 -> 0.71
  hybrid: {c_sky: 18400.0, c_ground: 4000.0}
  # -- issue 14: semi-active laws (controllers/semi_active.py, docs/nonlinear.md); on-off c_on, c_off = the damper's c_max, c_min --
  sa_skyhook: {c_sky: 18400.0}                  # F = -c_sky Y1' when Y1' (Y1' - Y2') > 0, else 0
  sa_groundhook: {c_ground: 4000.0}             # F = +c_ground Y2' when Y2' (Y1' - Y2') < 0, else 0
  sa_hybrid: {c_sky: 18400.0, c_ground: 4000.0} # the sum of the two clipped terms
  sa_skyhook_onoff: {c_on: 25000.0, c_off: 1000.0}     # F = -c (Y1' - Y2'), c_on when skyhook would dissipate
  sa_groundhook_onoff: {c_on: 25000.0, c_off: 1000.0}
  sa_hybrid_onoff: {c_on: 25000.0, c_off: 1000.0, c_sky: 18400.0, c_ground: 4000.0}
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
  mpc:                   # controllers/mpc.py: lqr's cost over a horizon under the actuator's limits, one QP each period (docs/robust.md "MPC")
    horizon: 20          # control periods predicted (20 ms at 1 kHz: --ctrl all runs it); bench/bench_mpc.py times 50
    acc_ref_m_s2: 1.0    # the cost: lqr's references (Bryson), and below its design model (not linked to plant.*)
    travel_ref_m: 0.05
    tyre_ref_m: 0.005
    force_ref_n: 5000.0
    m1: 2500.0
    m2: 320.0
    k1: 80000.0
    k2: 500000.0
    c1: 350.0
    c2: 15020.0
    compression_travel_m: null   # soft rattle-space limit from rest, m; null: nonlinear.compression_travel_m (the bump stops')
    rebound_travel_m: null       # null: nonlinear.rebound_travel_m
    travel_slack_weight: 1000.0  # a slack s costs this x T ((s/travel_ref)^2 + s/travel_ref): 1000 x the travel term
    travel_stride: 5             # the travel limit at every 5th predicted step and the last
    rate_limit_n_s: null         # hard |dF/dt| bound, N/s; null: actuator.rate_limit_n_s (none if null)
    solver: active_set           # active_set: exact dual active-set QP, compiled (controllers/mpc_active_set.py) | osqp
    max_iterations: 1000         # the solve budget (active-set changes, osqp: ADMM iterations); past it: the last plan, counted
    tolerance: 1.0e-4            # osqp only: eps_abs = eps_rel
    polish: true                 # osqp only: polishing, the exact optimum on the active set
    time_limit_s: 0.0            # osqp only: wall-clock limit per solve, s; 0: none (a limit makes runs depend on load)
  nn:                    # the neural controller of Fig. 3 (controllers/nn.py, docs/nn.md)
    kp: 126143.0         # N/m, the P controller beside the network (Section 4's Kp)
    learning_rate: 0.01  # eta of the normalised step: y moves by ~eta * F_P / force_scale_n per step
    momentum: 0.01       # mu (Table 2)
    alpha: 0.8           # output feedback (Table 2)
    beta: 0.8            # hidden self-feedback (Table 2)
    n_linear: 6          # Table 2: 6 + 6 hidden neurons
    n_nonlinear: 6
    activation: tanh     # Table 2: hyperbolic tangent
    iterations: 50000    # N (Table 2): on-line steps of python -m sim.train
    update: normalised   # plain (Table 2's gradient step) | normalised (NLMS-like, stable)
    recurrence_bound: 0.95  # keeps beta + alpha ||WH||_1 <= 0.95: a contracting recurrence
    leakage: 1.0e-6      # per-step weight decay (sigma modification): bounded weights
    force_scale_n: 10000.0  # F_NN = force_scale_n * y; the error is F_P / force_scale_n
    inputs:              # sensor -> scale in SI units (the network sees value / scale)
      suspension_deflection: 0.01
      suspension_velocity: 0.1
      body_velocity: 0.1
      body_acceleration: 1.0
    weights:             # per vehicle, each trained on it (python -m sim.train --vehicle V, docs/nn.md); one file for all, or null: random init
      quarter_bus: controllers/weights/nn_default.pt
      half_bus: controllers/weights/nn_half_bus.pt   # one network for every corner (each learns on line on its own)
      full_bus: controllers/weights/nn_full_bus.pt
    init_seed: 0
    init_scale: 0.1
    learn_online: true   # Fig. 3: the network keeps learning during control
    teacher: p           # feedback-error learning's teacher: p (Fig. 3: F_P = -kp (Y1 - Y2)) | skyhook (-c_sky Y1', a comfort teacher)
    c_sky: 18400.0       # N s/m: the skyhook teacher's gain (controllers.skyhook's)
  rl:                    # the RL baseline (controllers/rl.py, docs/rl.md): a policy of python -m sim.train --ctrl rl
    weights: controllers/weights/rl_default.pt  # its period, spaces and force scale are in the file
  # Whole-vehicle (coupled) controllers of the half and full bus (controllers/coupled.py, docs/coupled.md)
  modal_skyhook:         # Q = -(c_heave Z', c_pitch theta', c_roll phi') - k_roll phi, F = pinv(T) Q, clipped per corner
    c_corner: 18400.0    # N s/m: a null modal gain is this per-corner skyhook's equivalent (c * sum of lever^2)
    c_heave: null        # N s/m (null: c_corner x corners = 73 600 on the full bus)
    c_pitch: null        # N m s/rad (null: c_corner sum x_c^2 = 662 400)
    c_roll: null         # N m s/rad (null: c_corner sum y_c^2 = 81 144; full bus only)
    k_roll: 0.0          # N m/rad on the roll angle (the roll option; roll_skyhook sets it)
    saturation: clip     # clip (pinv(T) Q clipped per corner) | forces | accelerations: box least squares of T F = Q
  roll_skyhook:          # modal skyhook aimed at the sideways rocking (issue 13 part 2)
    c_corner: 18400.0
    c_heave: null
    c_pitch: null
    c_roll: 184000.0     # N m s/rad: critical damping of the roll mode stiffened by k_roll
    k_roll: 350000.0     # N m/rad: about the suspension's own roll stiffness k1 sum y_c^2 = 352 800
    saturation: clip
  full_lqr:              # controllers/full_lqr.py: 14-state (half bus 8) LQR on sim/analysis/reference.py's model
    acc_ref_m_s2: 1.0            # Bryson references: J = sum (z_i / ref_i)^2; the per-corner lqr's body-point one
    heave_acc_ref_m_s2: null     # m/s^2 (null: acc_ref / sqrt(corners) = 0.5 on the full bus)
    pitch_acc_ref_rad_s2: null   # rad/s^2 (null: acc_ref / sqrt(sum x_c^2) = 1/6)
    roll_acc_ref_rad_s2: null    # rad/s^2 (null: acc_ref / sqrt(sum y_c^2) = 0.476; full bus only)
    travel_ref_m: 0.05
    tyre_ref_m: 0.005
    force_ref_n: 5000.0
    roll_ref_rad: null           # rad: the roll option, a term (phi/ref)^2 in J (null: none; full bus only)
    roll_angle: estimated        # phi of the state estimate: estimated (relative to the road's plane) | gyro (in space)
  full_mpc:              # controllers/mpc_coupled.py: full_lqr's model and cost as a constrained MPC, one exact QP solve per period (docs/robust.md)
    horizon: 20          # control periods predicted; the cost's references are full_lqr's keys (here their defaults)
    compression_travel_m: null   # each corner's soft rattle space, m; null: nonlinear.compression_travel_m
    rebound_travel_m: null
    travel_slack_weight: 1000.0  # as controllers.mpc's
    travel_stride: 5
    rate_limit_n_s: null         # hard |dF/dt| per corner, N/s; null: actuator.rate_limit_n_s
    max_iterations: 1000         # the solve budget; on the pothole with 1.5 kN and 50 kN/s: 131 active-set, 475 osqp (tests/test_mpc_coupled.py)
    tolerance: 1.0e-4            # osqp only
    polish: true                 # osqp only
    solver: active_set           # active_set: the exact QP (controllers/mpc_period.py) | osqp: OSQP's ADMM
  nn_coupled:            # one recurrent hybrid network for the whole bus (controllers/nn_coupled.py, docs/coupled.md)
    kp: 126143.0         # N/m, the P controller beside the network at every corner (as controllers.nn)
    learning_rate: 0.01  # the normalised step moves each y_c by ~eta * F_P,c / force_scale_n (as nn)
    momentum: 0.01
    alpha: 0.8
    beta: 0.8
    n_linear_per_station: 6      # hidden: nn's 6 + 6 once per station (24 + 24 on the full bus)
    n_nonlinear_per_station: 6
    activation: tanh
    update: normalised
    recurrence_bound: 0.95
    leakage: 1.0e-6
    force_scale_n: 10000.0
    inputs:              # per station, stacked over the stations; sensor -> scale (SI)
      suspension_deflection: 0.01
      suspension_velocity: 0.1
      body_velocity: 0.1
      body_acceleration: 1.0
    coupling: full       # full: the cross-station weights learn (from zero) | none: held at zero (= decoupled nn)
    output_feedback: station  # station: alpha y_c into station c's neurons | all: alpha sum_c y_c (J all ones)
    weights:             # per vehicle: the whole-bus network trained on it (python -m sim.train --ctrl nn_coupled --vehicle V); or a decoupled nn's file, at every station; null: random
      quarter_bus: controllers/weights/nn_default.pt   # one station: the nn's
      half_bus: controllers/weights/nn_coupled_half_bus.pt
      full_bus: controllers/weights/nn_coupled_full_bus.pt
    init_seed: 0
    init_scale: 0.1
    learn_online: true
  rl_coupled:            # one PPO policy for the whole vehicle (controllers/rl_coupled.py, docs/rl.md)
    weights:             # per vehicle: the policy trained on it (python -m sim.train --vehicle V --ctrl rl)
      quarter_bus: controllers/weights/rl_default.pt   # one station: rl's
      half_bus: controllers/weights/rl_coupled_half_bus.pt
      full_bus: controllers/weights/rl_coupled_full_bus.pt

rl:                      # Gymnasium environments and the RL baseline (sim/envs, docs/rl.md)
  control_period_s: 0.01 # the policy acts at 100 Hz; the force is held in between (a multiple of timestep_s)
  history: 1             # frames of the observation the policy sees (oldest first)
  reward:                # r = -(comfort (Y1''/a)^2 + travel ((Y1-Y2)/s)^2 + tyre ((Y2-W)/t)^2 + force (F/Fr)^2) per step
    comfort: 1.0         # weights (>= 0); the references are controllers.lqr's: the RL policy and LQR share a cost
    travel: 1.0
    tyre: 1.0
    force: 1.0
    acc_ref_m_s2: 1.0
    travel_ref_m: 0.05
    tyre_ref_m: 0.005
    force_ref_n: 5000.0
    divergence_penalty: 1000.0  # the reward of the step that diverges (the episode then ends)
