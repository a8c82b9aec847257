"""The Gymnasium environments (sim.envs): check_env, seeds, reward, options (the vector env of every vehicle:
tests/test_envs_vector.py)."""

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import sim.envs  # noqa: E402  (registers the ids)
from gymnasium.utils.env_checker import check_env  # noqa: E402
from sim.envs.setup import OBSERVATION_SCALES, parse_randomise  # noqa: E402
from sim.errors import ConfigError, UserError  # noqa: E402
from sim.suite.tasks import OBSERVATIONS  # noqa: E402

SPEC = {"m1": {"uniform": [-0.2, 0.4]}, "k1": {"uniform": [-0.2, 0.2]}, "c1": {"normal": [0.0, 0.1]}}


@pytest.mark.parametrize("env_id", list(sim.envs.ENV_IDS.values()))
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_check_env_passes_for_every_id(env_id):
    env = gym.make(env_id, episode_s=0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # The sensors are physical quantities: their Box is unbounded, which check_env remarks on.
        warnings.filterwarnings("ignore", message=".*Box observation space (minimum|maximum) value is")
        check_env(env.unwrapped)
    assert env.observation_space.shape == (len(OBSERVATIONS),)
    assert env.action_space.low[0] == -1.0 and env.action_space.high[0] == 1.0


def _episode(env, seed, actions):
    observation, _ = env.reset(seed=seed)
    rows = [observation]
    rewards = []
    for action in actions:
        observation, reward, terminated, truncated, info = env.step(action)
        rows.append(observation)
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.array(rows), np.array(rewards), terminated, truncated


def test_seed_reproduces_the_iso_road_and_the_plant():
    env = gym.make("quarter_bus/Iso-v0", episode_s=1.0, randomise=SPEC)
    actions = np.random.default_rng(1).uniform(-1, 1, (100, 1)).astype(np.float32)
    a = _episode(env, 7, actions)
    plant_a, road_a = env.unwrapped.plant, env.unwrapped.road
    b = _episode(env, 8, actions)
    c = _episode(env, 7, actions)
    assert np.array_equal(a[0], c[0]) and np.array_equal(a[1], c[1])
    assert env.unwrapped.plant == plant_a and plant_a.m1 != 2500.0
    assert not np.array_equal(a[0], b[0])
    t = np.linspace(0, 1, 50)
    assert np.array_equal(road_a.height(t), env.unwrapped.road.height(t))


def test_the_iso_road_of_a_seed_is_sim_run_s():
    from sim.config import load_config
    from sim.suite.tasks import load_task as load

    env = gym.make("quarter_bus/Iso-v0", episode_s=1.0)
    env.reset(seed=11)
    suite = load("iso", {"config": load_config(None, ["simulation.duration_s=1.0"]), "random": 11})  # --duration 1
    t = np.linspace(0, 1, 200)
    assert np.array_equal(env.unwrapped.road.height(t), suite.task.road.height(t))


def test_truncation_at_the_episode_length_and_reward_terms_in_info():
    env = gym.make("quarter_bus/Step-v0", episode_s=0.5)
    env.reset(seed=0)
    for k in range(50):
        _, reward, terminated, truncated, info = env.step(np.array([0.3], dtype=np.float32))
        assert not terminated
        assert truncated == (k == 49)
        terms = [info[f"reward_{t}"] for t in ("comfort", "travel", "tyre", "force")]
        assert all(t <= 0 for t in terms)
        assert reward == pytest.approx(sum(terms), rel=1e-12)
        assert info["force_n"] == pytest.approx(6000.0)
        assert info["reward_force"] == pytest.approx(-(6000.0 / 5000.0) ** 2)
    assert info["time_s"] == pytest.approx(0.5)
    with pytest.raises(UserError, match="call reset"):
        env.step(np.zeros(1, dtype=np.float32))


def test_reward_weights_weigh_each_term():
    env = gym.make("quarter_bus/Bump-v0", episode_s=1.0, reward_weights={"comfort": 2.0, "tyre": 0.0})
    base = gym.make("quarter_bus/Bump-v0", episode_s=1.0)
    env.reset(seed=0)
    base.reset(seed=0)
    for _ in range(40):
        _, _, _, _, info = env.step(np.zeros(1))
        _, _, _, _, base_info = base.step(np.zeros(1))
    assert info["reward_comfort"] == pytest.approx(2 * base_info["reward_comfort"])
    assert info["reward_tyre"] == 0.0 and base_info["reward_tyre"] < 0
    assert info["reward_travel"] == pytest.approx(base_info["reward_travel"])


@pytest.mark.parametrize("weights, message", [
    ({"comfort": -1.0}, r"reward_weights.comfort: -1.0 must be >= 0"),
    ({"travel": "a lot"}, r"reward_weights.travel: 'a lot' must be a finite number"),
    ({"force": float("nan")}, r"reward_weights.force: nan must be a finite number"),
    ({"tyre": True}, r"reward_weights.tyre: True must be a finite number"),
    ({"acc_ref_m_s2": 0.0}, r"reward_weights.acc_ref_m_s2: 0.0 must be > 0"),
    ({"comfrot": 1.0}, r"reward_weights.comfrot: unknown key; allowed: comfort, travel"),
    ([1, 2], r"must be a mapping"),
])
def test_bad_reward_weights_are_one_clear_error(weights, message):
    with pytest.raises(ConfigError, match=message):
        gym.make("quarter_bus/Step-v0", reward_weights=weights)


def test_reward_weights_from_the_config_are_checked():
    with pytest.raises(ConfigError, match=r"rl.reward.comfort: -2.0 must be >= 0"):
        gym.make("quarter_bus/Step-v0", overrides=["rl.reward.comfort=-2"])
    with pytest.raises(ConfigError, match=r"rl.reward.force: 'x' must be a number"):
        gym.make("quarter_bus/Step-v0", overrides=["rl.reward.force=x"])


@pytest.mark.parametrize("options, error, message", [
    ({"colour": "red"}, UserError, r"unknown environment option 'colour'; allowed: task, config"),
    ({"history": 0}, UserError, r"history: 0 must be an integer in 1..100"),
    ({"control_period_s": 0.0015}, ConfigError, r"whole multiple of simulation.timestep_s"),
    ({"episode_s": -1.0}, UserError, r"episode_s: -1.0 must be a finite number > 0"),
    ({"task": "moon"}, UserError, r"unknown task 'moon'; choose one of: step, bump"),
    ({"randomise": {"m9": {"uniform": [0, 1]}}}, ConfigError, r"randomise.m9: unknown plant parameter"),
    ({"randomise": {"m1": {"uniform": [0.5, 0.1]}}}, ConfigError, r"randomise.m1.uniform: \[0.5, 0.1\] must be"),
    ({"randomise": {"m1": {"uniform": [-1.5, 0.1]}}}, ConfigError, r"would make m1 <= 0"),
    ({"plant": {"m1": -3}}, UserError, r"plant.m1: -3 must be a finite number > 1e-15 kg, MuJoCo's least mass"),
    ({"plant": {"m2": 1e-300}}, UserError, r"plant.m2: 1e-300 must be a finite number > 1e-15 kg"),
    ({"overrides": ["actuator.force_limit_n=null"]}, ConfigError, r"actuator.force_limit_n: null"),
])
def test_bad_options_are_one_clear_error(options, error, message):
    with pytest.raises(error, match=message):
        gym.make("quarter_bus/Step-v0", **options)


# An absurd episode length, and randomisation ranges that reach a non-physical plant: each is a
# ValueError naming the option, the value and what is allowed, raised by gym.make before any work
# (they were a MemoryError inside the ISO generator, a PhysicsError at reset, or silent divergence).
@pytest.mark.parametrize("task, options, message", [
    ("step", {"episode_s": 0.0}, r"episode_s: 0.0 must be a finite number > 0"),
    ("step", {"episode_s": -5.0}, r"episode_s: -5.0 must be a finite number > 0"),
    ("step", {"episode_s": float("nan")}, r"episode_s: nan must be a finite number > 0"),
    ("step", {"episode_s": float("inf")}, r"episode_s: inf must be a finite number > 0"),
    ("step", {"episode_s": 1e12}, r"episode_s: 1000000000000.0 s \(100,000,000,000,000 policy steps of 0.01 s\): "
                                  r"would take about 3.17e\+03 years; the limit is 6 h"),
    ("iso", {"episode_s": 1e12}, r"episode_s: 1000000000000.0 s .*the limit is 6 h"),
    ("iso", {"episode_s": 20000.0}, r"episode_s: 20000.0 s \(2,000,000 policy steps of 0.01 s\): its ISO road of "
                                    r"400,005 m: 40,000,500 profile points .*; the limit is 20,000,000 profile points"),
    ("random", {"episode_s": 10000.0}, r"episode_s: 10000.0 s .*: its ISO road of 250,010 m: 25,001,000 profile "
                                       r"points .*; the limit is 20,000,000"),
    ("step", {"randomise": {"m1": {"normal": [0.0, 0.5]}}},
     r"randomise.m1.normal: \[0.0, 0.5\] would make m1 <= 0 \(relative: base x \(1 \+ value\); mean - 5 std = "
     r"-2.5\): a non-physical plant"),
    ("step", {"randomise": {"k2": {"normal": [5e5, 2e5], "relative": False}}},
     r"randomise.k2.normal: \[500000.0, 200000.0\] must be > 0 \(absolute values; mean - 5 std = -500000\)"),
    ("step", {"randomise": {"k1": {"uniform": [-2.0, 0.5]}}}, r"randomise.k1.uniform: \[-2.0, 0.5\] would make k1 <= 0"),
    ("step", {"randomise": {"c2": {"values": [-1.0], "relative": False}}}, r"randomise.c2.values: \[-1.0\] must be > 0"),
    ("step", {"randomise": {"m1": {"uniform": [0.0, 1e308]}}},
     r"randomise.m1.uniform: \[0.0, 1e\+308\] \(base 2500 x \(1 \+ value\)\) reaches m1 = inf kg: a non-physical "
     r"plant; each value must be a finite number > 1e-15"),
    ("step", {"randomise": {"m2": {"values": [1e-300, 300.0], "relative": False}}},
     r"randomise.m2.values: \[1e-300, 300.0\] \(absolute values\) reaches m2 = 1e-300 kg: a non-physical plant"),
])
def test_absurd_episodes_and_non_physical_plants_are_refused_at_make(task, options, message):
    with pytest.raises(ValueError, match=message) as caught:
        gym.make(sim.envs.ENV_IDS[task], **options)
    assert isinstance(caught.value, UserError) and "\n" not in str(caught.value)


def test_reset_takes_no_options_and_says_where_they_go():
    env = gym.make("quarter_bus/Step-v0", episode_s=0.1)
    with pytest.raises(UserError, match=r"reset options \['episode_s'\]: none are taken; give options to "
                                        r"gymnasium.make"):
        env.reset(seed=0, options={"episode_s": -1.0})
    venv = gym.make_vec("quarter_bus/Step-v0", num_envs=2, vectorization_mode="vector_entry_point", episode_s=0.1)
    with pytest.raises(UserError, match=r"reset options \['episode_s'\]: only reset_mask is taken"):
        venv.reset(seed=0, options={"episode_s": float("nan")})


@pytest.mark.parametrize("vector", [False, True], ids=["single", "batched"])
def test_a_non_physical_draw_is_refused_at_reset_before_the_plant_is_written(monkeypatch, vector):
    # A normal draw is unbounded: beyond NORMAL_SIGMAS (5) it can still be non-physical. With the
    # bound at 0.5 std, a spread of 0.9 passes make and draws m1 < 0 on about one seed in eight.
    import sim.envs.setup

    monkeypatch.setattr(sim.envs.setup, "NORMAL_SIGMAS", 0.5)
    options = {"episode_s": 0.1, "randomise": {"m1": {"normal": [0.0, 0.9]}}}
    seeds = [s for s in range(40) if np.random.RandomState(s).normal(0.0, 0.9) <= -1]  # the step road draws nothing
    assert seeds
    if vector:
        env = gym.make_vec("quarter_bus/Step-v0", num_envs=1, vectorization_mode="vector_entry_point", **options)
    else:
        env = gym.make("quarter_bus/Step-v0", **options)
    with pytest.raises(ConfigError, match=r"randomise.m1.normal: \[0.0, 0.9\] drew m1 = -[0-9.e+]+ kg for this "
                                          r"episode: a non-physical plant; narrow the spread"):
        env.reset(seed=seeds[0])
    plants = env.unwrapped.plants if vector else [env.unwrapped.stepper.written_plant]
    assert all(p.m1 == 2500.0 for p in plants)  # nothing was written into the model


def test_unknown_ids_are_one_clear_error():
    with pytest.raises(UserError, match=r"unknown environment id 'quarter_bus/Moon-v0'; choose one of: "
                                        r"quarter_bus/Step-v0"):
        sim.envs.make("quarter_bus/Moon-v0")
    with pytest.raises(gym.error.Error):  # Gymnasium's own error names the id too
        gym.make("quarter_bus/Moon-v0")


def test_history_stacks_frames_oldest_first():
    env = gym.make("quarter_bus/Step-v0", episode_s=0.5, history=3)
    assert env.observation_space.shape == (18,)
    first, _ = env.reset(seed=0)
    assert np.array_equal(first[:6], first[12:])
    one = gym.make("quarter_bus/Step-v0", episode_s=0.5)
    one.reset(seed=0)
    frames = [one.step(np.array([0.5]))[0] for _ in range(3)]
    stacked = [env.step(np.array([0.5]))[0] for _ in range(3)][-1]
    assert np.array_equal(stacked, np.concatenate(frames))


def test_the_randomise_spec_reads_like_a_sweep_file():
    specs = parse_randomise({"k2": {"values": [4e5, 6e5], "relative": False}, "m1": {"uniform": [0, 0.1]}})
    assert [s.name for s in specs] == ["m1", "k2"]  # PLANT_PARAMETERS order
    random = np.random.RandomState(0)
    assert specs[1].draw(5e5, random) in (4e5, 6e5)
    assert set(OBSERVATION_SCALES) == set(OBSERVATIONS)


def test_the_nonlinear_plant_runs_alone_but_not_batched_nor_randomised():
    options = {"overrides": ["nonlinear.tyre_liftoff=true"], "episode_s": 0.3}
    env = gym.make("quarter_bus/Bump-v0", **options)
    env.reset(seed=0)
    assert np.isfinite(env.step(np.ones(1))[0]).all()
    with pytest.raises(ConfigError, match=r"nonlinear.tyre_liftoff is on: the batched environment runs the linear"):
        gym.make_vec("quarter_bus/Bump-v0", num_envs=2, vectorization_mode="vector_entry_point", **options)
    with pytest.raises(ConfigError, match=r"nonlinear.tyre_liftoff is on: .* randomise and plant need the linear"):
        gym.make("quarter_bus/Bump-v0", randomise=SPEC, **options)


def _zero_force_episode_and_appendix_a(**options):
    """The Step env's observations and infos under zero force, and Appendix A (scipy, no MuJoCo) with
    the episode's plant and road at the same instants (row 0: the reset)."""
    from models.vehicle import from_plant
    from sim.analysis import reference

    env = gym.make("quarter_bus/Step-v0", episode_s=0.3, **options)
    rows, infos = [env.reset(seed=3)[0]], [None]
    done = False
    while not done:
        observation, _, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
        rows.append(observation)
        infos.append(info)
        done = terminated or truncated
    unwrapped = env.unwrapped
    expected = reference.simulate(from_plant(unwrapped.plant), reference.profile_road(unwrapped.road),
                                  unwrapped.setup.config.simulation.control_period_s, len(rows))
    return np.array(rows, dtype=float), infos, expected, unwrapped


def test_a_randomised_plant_moves_as_appendix_a_with_its_drawn_parameters():
    # Every parameter drawn: the plant the env writes into its compiled model (sim.envs.setup.write_plant)
    # must move as Appendix A, solved by scipy without MuJoCo, with the drawn m1, m2, k1, k2, c1, c2.
    spec = {name: {"uniform": [-0.3, 0.3]} for name in ("m1", "m2", "k1", "k2", "c1", "c2")}
    rows, _, reference, unwrapped = _zero_force_episode_and_appendix_a(randomise=spec)
    assert unwrapped.plant.c2 != 15020.0 and unwrapped.plant.m2 != 320.0  # a drawn plant, written at reset
    names = list(OBSERVATIONS)
    for name, expected in (("suspension_deflection", reference["Y1"] - reference["Y2"]),
                           ("body_velocity", reference["Y1_dot"]), ("wheel_velocity", reference["Y2_dot"])):
        column = rows[:, names.index(name)]
        assert np.max(np.abs(column - expected)) < 1e-4 * np.max(np.abs(expected)), name  # measured 1e-5


def test_each_reward_term_is_its_formula_on_the_states_of_appendix_a():
    # r = -(comfort (Y1''/a)^2 + travel ((Y1 - Y2)/s)^2 + tyre ((Y2 - W)/t)^2 + force (F/Fr)^2), weights 1
    # and references a = 1 m/s^2, s = 0.05 m, t = 0.005 m (configs/default.yaml rl.reward): the
    # states from Appendix A, the body acceleration from the observation (F = 0 here).
    rows, infos, reference, _ = _zero_force_episode_and_appendix_a()
    body_acc = rows[:, list(OBSERVATIONS).index("body_acceleration")]
    for k in range(1, len(rows)):
        info = infos[k]
        travel = -(((reference["Y1"] - reference["Y2"])[k]) / 0.05) ** 2
        tyre = -(((reference["Y2"] - reference["W"])[k]) / 0.005) ** 2
        assert info["reward_travel"] == pytest.approx(travel, rel=1e-3, abs=1e-9), k
        assert info["reward_tyre"] == pytest.approx(tyre, rel=1e-3, abs=1e-9), k
        assert info["reward_comfort"] == pytest.approx(-body_acc[k] ** 2, rel=1e-5, abs=1e-12), k
        assert info["reward_force"] == 0.0
    assert min(info["reward_travel"] for info in infos[1:]) < -1.0  # the 0.1 m step moves the suspension


def test_a_diverging_step_ends_the_episode_with_minus_the_penalty_in_both_envs():
    # A 1 g wheel on a 500 kN/m tyre: RK4 at 1 ms is unstable on the first step (configs/default.yaml:
    # rl.reward.divergence_penalty = 1000, the reward of that step), terminated, not truncated.
    plant = {"m2": 1e-3}
    env = gym.make("quarter_bus/Step-v0", episode_s=0.5, plant=plant)
    env.reset(seed=0)
    observation, reward, terminated, truncated, info = env.step(np.ones(1, dtype=np.float32))
    assert (reward, terminated, truncated, info["reward_divergence"]) == (-1000.0, True, False, -1000.0)
    assert np.all(observation == 0.0)
    venv = gym.make_vec("quarter_bus/Step-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        episode_s=0.5, plant=plant)
    venv.reset(seed=0)
    _, rewards, terminated, truncated, _ = venv.step(np.ones((2, 1), dtype=np.float32))
    assert list(rewards) == [-1000.0, -1000.0] and terminated.all() and not truncated.any()
