"""The vector env of every vehicle (sim.envs.vector.BatchedVehicleEnv, each id's vector entry point): copy for
copy the single environment, Gymnasium's VectorEnv contract (spaces, dtypes, seeds, the three autoreset
modes, reset_mask), divergence and the errors, each on the quarter, half and full bus."""

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="the rl extra (gymnasium) is not installed")

import sim.envs  # noqa: E402  (registers the ids)
from gymnasium.vector import AutoresetMode  # noqa: E402
from sim.errors import ConfigError, UserError  # noqa: E402

VEHICLES = ["quarter_bus", "half_bus", "full_bus"]
STATIONS = {"quarter_bus": 1, "half_bus": 2, "full_bus": 4}
# The frame: the 6 station sensors at every station, then the body's dofs (position, rate, acceleration each).
FRAME = {"quarter_bus": 6, "half_bus": 6 * 2 + 3 * 2, "full_bus": 6 * 4 + 3 * 3}
SPEC = {"m1": {"uniform": [-0.2, 0.3]}, "k1": {"normal": [0.0, 0.1]}, "c2": {"uniform": [-0.3, 0.3]}}
FLOAT32_ULPS = 2.5e-7  # two float32 ulps: a float64 an ulp apart may round to neighbouring float32 values


def _vector(vehicle, task="Step", n=3, **options):
    return gym.make_vec(f"{vehicle}/{task}-v0", num_envs=n, vectorization_mode="vector_entry_point", **options)


def _actions(venv, steps, seed=0):
    n, m = venv.action_space.shape
    return np.random.default_rng(seed).uniform(-1, 1, (steps, n, m)).astype(np.float32)


def _rollout(venv, actions, seed):
    rows = [venv.reset(seed=seed)[0]]
    rewards, ends = [], []
    for action in actions:
        observation, reward, terminated, truncated, _ = venv.step(action)
        rows.append(observation)
        rewards.append(reward)
        ends.append(terminated | truncated)
    return np.array(rows), np.array(rewards), np.array(ends)


# -- copy for copy the single environment ---------------------------------------------------------------

@pytest.mark.parametrize("env_id, options, reward_rtol", [
    ("quarter_bus/Step-v0", {}, 1e-12),
    ("quarter_bus/Iso-v0", {}, 1e-12),
    # The single env that rewrites its compiled plant moves 2e-9 (relative) from the same plant compiled
    # (sim.envs.steppers.LeanStepper); the vector env equals the compiled one (the next test).
    ("quarter_bus/Random-v0", {"randomise": SPEC}, 1e-8),
    ("half_bus/Step-v0", {}, 1e-12),
    ("half_bus/Iso-v0", {}, 1e-12),
    ("full_bus/Iso-v0", {}, 1e-12),
    ("full_bus/Random-v0", {}, 1e-12),
])
def test_each_copy_is_the_single_env_through_two_autoresets(env_id, options, reward_rtol):
    # Copy i after reset(seed=s) is the single env after reset(seed=s + i); NEXT_STEP: the step after an
    # episode's end restarts the copy as the single env's reset() without a seed. The same physics and
    # reads (the road tabulated at the single env's clock): the same numbers up to the road's last ulp.
    n, steps = 3, 65  # 30-step episodes: two autoresets in each copy
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", episode_s=0.3, **options)
    singles = [gym.make(env_id, episode_s=0.3, **options) for _ in range(n)]
    actions = _actions(venv, steps)
    observation, _ = venv.reset(seed=10)
    expected = np.array([env.reset(seed=10 + i)[0] for i, env in enumerate(singles)])
    np.testing.assert_allclose(observation, expected, rtol=FLOAT32_ULPS, atol=1e-30)
    restart = np.zeros(n, dtype=bool)
    ends = 0
    for k in range(steps):
        observation, reward, terminated, truncated, info = venv.step(actions[k])
        for i, env in enumerate(singles):
            if restart[i]:
                single_obs, single_reward, single_term, single_trunc = env.reset()[0], 0.0, False, False
            else:
                single_obs, single_reward, single_term, single_trunc, single_info = env.step(actions[k, i])
                np.testing.assert_array_equal(info["force_n"][i], single_info["force_n"])
            rtol = FLOAT32_ULPS if reward_rtol < 1e-9 else 1e-5
            np.testing.assert_allclose(observation[i], single_obs, rtol=rtol, atol=1e-12)
            assert reward[i] == pytest.approx(single_reward, rel=reward_rtol, abs=1e-300)
            assert (terminated[i], truncated[i]) == (single_term, single_trunc)
        restart = terminated | truncated
        ends += int(restart.sum())
    assert ends == 2 * n
    if "randomise" in options:
        assert len({p.m1 for p in venv.unwrapped.plants}) == n  # a plant per copy


def test_a_randomised_copy_is_the_single_env_compiled_with_its_drawn_plant():
    # The plant the vector env writes into its copy (sim.envs.setup.write_plant, mj_setConst) moves as the
    # single env whose model was compiled with that plant: bit for bit.
    venv = _vector("quarter_bus", "Iso", n=2, episode_s=0.2, randomise=SPEC)
    actions = _actions(venv, 20, seed=4)
    rows, rewards, _ = _rollout(venv, actions, seed=7)
    plant = venv.unwrapped.plants[1]
    single = gym.make("quarter_bus/Iso-v0", episode_s=0.2,
                      plant={k: getattr(plant, k) for k in ("m1", "m2", "k1", "k2", "c1", "c2")})
    assert np.array_equal(single.reset(seed=8)[0], rows[0, 1])
    for k in range(20):
        observation, reward, *_ = single.step(actions[k, 1])
        assert np.array_equal(observation, rows[k + 1, 1]) and reward == rewards[k, 1], k


# -- Gymnasium's VectorEnv contract ------------------------------------------------------------------------

@pytest.mark.parametrize("vehicle", VEHICLES)
def test_spaces_dtypes_and_info_follow_the_vector_env_contract(vehicle):
    n, s = 3, STATIONS[vehicle]
    venv = _vector(vehicle, n=n, episode_s=0.1, history=2)
    assert type(venv.unwrapped).__name__ == "BatchedVehicleEnv"
    assert venv.single_observation_space.shape == (2 * FRAME[vehicle],)
    assert venv.observation_space.shape == (n, 2 * FRAME[vehicle]) and venv.action_space.shape == (n, s)
    observation, info = venv.reset(seed=0)
    assert observation.dtype == np.float32 and observation in venv.observation_space
    assert list(info["seed"]) == [0, 1, 2]
    venv.action_space.seed(0)
    for _ in range(3):
        observation, reward, terminated, truncated, info = venv.step(venv.action_space.sample())
        assert observation in venv.observation_space and np.isfinite(observation).all()
        assert reward.shape == (n,) and reward.dtype == np.float64 and (reward <= 0).all()
        assert terminated.dtype == truncated.dtype == bool and terminated.shape == truncated.shape == (n,)
    for key in ("reward_comfort", "reward_travel", "reward_tyre", "reward_force", "reward_divergence", "time_s"):
        assert info[key].shape == (n,) and info[f"_{key}"].all(), key
    np.testing.assert_allclose(info["time_s"], 0.03, rtol=1e-12)  # three 10 ms periods, each copy's clock
    assert np.shape(info["force_n"]) == ((n,) if s == 1 else (n, s))
    np.testing.assert_allclose(sum(info[f"reward_{t}"] for t in ("comfort", "travel", "tyre", "force")), reward,
                               rtol=1e-12)


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_the_same_seed_gives_the_same_rollout_and_another_seed_another(vehicle):
    task = "Random"
    a, b, c = (_rollout(_vector(vehicle, task, n=2, episode_s=0.1), _actions(_vector(vehicle, task, n=2), 12), seed)
               for seed in (3, 4, 3))
    assert np.array_equal(a[0], c[0]) and np.array_equal(a[1], c[1])
    assert not np.array_equal(a[0], b[0])
    assert a[2].sum() == 2  # each copy's 10-step episode ended once


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_next_step_autoreset_restarts_at_rest_with_a_zero_reward(vehicle):
    venv = _vector(vehicle, "Step", n=2, episode_s=0.05)
    start, _ = venv.reset(seed=1)
    for _ in range(5):
        observation, reward, terminated, truncated, _ = venv.step(np.ones(venv.action_space.shape, np.float32))
    assert truncated.all() and not terminated.any() and (reward < 0).all()
    assert not np.array_equal(observation, start)
    observation, reward, terminated, truncated, info = venv.step(np.ones(venv.action_space.shape, np.float32))
    assert np.array_equal(observation, start)  # the next episode's first frame (its actions ignored)
    assert (reward == 0).all() and not (terminated | truncated).any() and (info["time_s"] == 0).all()


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_same_step_autoreset_returns_the_final_observation_in_info(vehicle):
    venv = _vector(vehicle, "Step", n=2, episode_s=0.05, autoreset_mode=AutoresetMode.SAME_STEP)
    start, _ = venv.reset(seed=1)
    for _ in range(5):
        observation, _, _, truncated, info = venv.step(np.ones(venv.action_space.shape, np.float32))
    assert truncated.all() and info["_final_obs"].all() and info["_final_info"].all()
    assert np.array_equal(observation, start)  # restarted in the same step
    assert not np.array_equal(np.stack(info["final_obs"]), start)
    # every corner at the 20 kN limit against the 5 kN reference: (20 / 5)^2 at each, their mean
    assert info["final_info"][0]["reward_force"] == pytest.approx(-16.0, rel=1e-12)


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_reset_mask_restarts_only_its_copies(vehicle):
    # DISABLED: the caller restarts finished copies with reset_mask; the copies left out go on untouched.
    options = dict(n=3, episode_s=0.2, autoreset_mode=AutoresetMode.DISABLED)
    actions = _actions(_vector(vehicle, "Iso", **options), 12, seed=2)
    reference = _rollout(_vector(vehicle, "Iso", **options), actions, seed=5)[0]
    venv = _vector(vehicle, "Iso", **options)
    venv.reset(seed=5)
    for k in range(6):
        venv.step(actions[k])
    observation, info = venv.reset(seed=20, options={"reset_mask": np.array([False, True, False])})
    assert list(info["seed"]) == [0, 21, 0]
    single = gym.make(f"{vehicle}/Iso-v0", episode_s=0.2)
    np.testing.assert_allclose(observation[1], single.reset(seed=21)[0], rtol=FLOAT32_ULPS, atol=1e-30)
    np.testing.assert_array_equal(observation[[0, 2]], reference[6][[0, 2]])
    for k in range(6, 12):
        observation = venv.step(actions[k])[0]
        np.testing.assert_array_equal(observation[[0, 2]], reference[k + 1][[0, 2]])


# -- divergence and errors -----------------------------------------------------------------------------------

@pytest.mark.parametrize("vehicle, options", [
    ("quarter_bus", {"plant": {"m2": 1e-3}}),
    ("half_bus", {"overrides": ["run.vehicle=half_bus", "bus.corners.fl.m2=0.001"]}),
    ("full_bus", {"overrides": ["run.vehicle=full_bus", "bus.corners.rr.m2=0.001"]}),
])
def test_a_diverging_copy_terminates_with_minus_the_penalty(vehicle, options):
    # A 1 g wheel on a 500 kN/m tyre: RK4 at 1 ms is unstable on the first step (rl.reward.divergence_penalty
    # 1000); its frame is zeroed.
    venv = _vector(vehicle, n=2, episode_s=0.5, **options)
    venv.reset(seed=0)
    observation, reward, terminated, truncated, info = venv.step(np.ones(venv.action_space.shape, np.float32))
    assert list(reward) == [-1000.0, -1000.0] and terminated.all() and not truncated.any()
    assert list(info["reward_divergence"]) == [-1000.0, -1000.0] and (observation == 0).all()


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_bad_arguments_are_one_clear_error(vehicle):
    with pytest.raises(UserError, match="num_envs: 0 must be an integer in 1..65536"):
        _vector(vehicle, n=0)
    with pytest.raises(UserError, match="autoreset_mode 'later': choose one of NextStep, SameStep, Disabled"):
        _vector(vehicle, autoreset_mode="later")
    with pytest.raises(ConfigError, match="ideal actuator and perfect"):
        _vector(vehicle, n=2, overrides=["actuator.bandwidth_hz=20"])
    with pytest.raises(ConfigError, match="nonlinear.tyre_liftoff is on: the batched environment runs the linear"):
        _vector(vehicle, n=2, overrides=["nonlinear.tyre_liftoff=true"])
    venv = _vector(vehicle, n=2, episode_s=0.1)
    with pytest.raises(UserError, match=r"call reset\(\) before step\(\)"):
        venv.step(np.zeros(venv.action_space.shape))
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=rf"must have shape \(2, {STATIONS[vehicle]}\)"):
        venv.step(np.zeros(2 * STATIONS[vehicle] + 1))


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_a_road_table_beyond_the_memory_limit_is_refused_before_any_work(vehicle):
    values = 4096 * (1_000_000 * 10 + 2) * STATIONS[vehicle]  # every copy, physics step and station
    with pytest.raises(ConfigError, match=rf"episode_s: 10000.0 s x num_envs 4096: every copy's road at every "
                                          rf"physics step \({values:,} values\): needs about "):
        _vector(vehicle, n=4096, episode_s=1e4)


# -- the road table (sim.envs.road_bank) -----------------------------------------------------------------------

def _every_kind_of_road():
    from sim.roads.base import BumpRoad, StepRoad
    from sim.roads.iso8608 import iso_road
    from sim.roads.profiles import BumpsRoad, ChirpRoad, SineRoad
    from sim.roads.tracks import DelayedRoad, LevelRoad

    iso = iso_road("C", 12.0, np.random.RandomState(3), 100.0)
    return [StepRoad(0.1, 0.02, 0.05), BumpRoad(-0.05, 2.0, 10.0, 1.0), iso, SineRoad(0.01, 3.0),
            ChirpRoad(0.01, 0.5, 20.0, 0.2), BumpsRoad((1.0, 3.0), (0.05, -0.02), (1.0, 0.5), 10.0), LevelRoad(),
            DelayedRoad(iso, 0.25), DelayedRoad(StepRoad(0.1, 0.02, 0.0), 0.05)]


@pytest.mark.parametrize("road", _every_kind_of_road(), ids=lambda road: type(road).__name__)
def test_heights_and_rates_are_height_and_rate(road):
    t = np.arange(4000) * 1e-4 - 0.01
    heights, rates = road.heights_and_rates(t)
    assert np.array_equal(heights, road.height(t)) and np.array_equal(rates, road.rate(t))


def test_the_road_table_holds_each_station_s_road_at_the_episode_s_clock():
    # W, W' at MuJoCo's clock (0, h, h + h, ...) and the plate's drive 2 (W(k+1) - W(k) - W'(k) h) / h^2
    # (sim.suite.layout.drive_road_plates); a copy past its episode's end holds the last step.
    from sim.envs.road_bank import RoadBank
    from sim.roads.tracks import VehicleRoad

    h, columns = 1e-3, 40
    roads = _every_kind_of_road()
    bank = RoadBank(3, columns, 2, h)
    bank.set(0, VehicleRoad(("fl", "rl"), roads[:2], 0.1))
    bank.set(2, VehicleRoad(("fl", "rl"), roads[7:9], 0.1))
    clock = [0.0]
    for _ in range(columns - 1):
        clock.append(clock[-1] + h)
    clock = np.array(clock)
    for k in range(columns + 3):
        height, rate, drive = (a.copy() for a in bank.now())
        i = min(k, columns - 1)
        for copy, pair in ((0, roads[:2]), (2, roads[7:9])):
            for s, road in enumerate(pair):
                w, w_dot = road.height(clock)[i], road.rate(clock)[i]
                ahead = road.height(clock)[min(i + 1, columns - 1)]
                assert (height[copy, s], rate[copy, s]) == (w, w_dot)
                assert drive[copy, s] == 2.0 * (ahead - w - w_dot * h) / (h * h)
        assert (height[1] == 0).all()  # never set: level
        bank.advance()
    bank.set(2, VehicleRoad(("fl", "rl"), roads[:2], 0.1))  # copy 2 restarts alone: its step back to 0
    assert bank.now()[0][2, 1] == roads[1].height(clock)[0] and bank.now()[0][0, 1] == roads[1].height(clock)[-1]


@pytest.mark.parametrize("vehicle", ["quarter_bus", "full_bus"])
def test_a_vector_env_refuses_a_copy_or_a_pickle_in_one_line(vehicle):
    """Its compiled step holds the MjModel's and MjData's addresses: a deep copy stepped the original's memory
    (and crashed once the original was freed; session 38's review). Refused, saying what to do instead."""
    import copy
    import pickle

    venv = _vector(vehicle, n=2)
    for attempt in (lambda: copy.deepcopy(venv.unwrapped), lambda: pickle.dumps(venv.unwrapped)):
        with pytest.raises(TypeError, match=r"^a batched vector env cannot be copied or pickled .*gymnasium\.make_vec"):
            attempt()
    venv.reset(seed=0)
    venv.step(np.zeros(venv.action_space.shape))  # the env itself still steps
    venv.close()
