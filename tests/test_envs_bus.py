"""The half and full bus's Gymnasium environments: check_env on every id, seeds, the physics against the
independent reference (sim.analysis.reference) and against sim.run's lean loop, Stable-Baselines3's
clients, rendering and the body's forces as the action (the vector env of every vehicle:
tests/test_envs_vector.py)."""

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import sim.envs  # noqa: E402  (registers the ids)
from gymnasium.utils.env_checker import check_env  # noqa: E402
from sim.errors import ConfigError, UserError  # noqa: E402
from sim.suite.tasks import OBSERVATIONS  # noqa: E402

BUSES = ["half_bus", "full_bus"]
STATIONS = {"half_bus": ("fl", "rl"), "full_bus": ("fl", "fr", "rl", "rr")}
BODY = {"half_bus": ("heave", "pitch"), "full_bus": ("heave", "pitch", "roll")}
# The first policy steps reach every road: the bump, bumps and pothole start at 0.2 s, the kerb brought
# to 0.6 m ahead (at 3 m/s: 0.2 s).
SHORT = {"episode_s": 0.3, "overrides": ("roads.kerb.start_m=0.6",)}
BUS_IDS = [env_id for vehicle in BUSES for env_id in sim.envs.VEHICLE_ENV_IDS[vehicle].values()]
# check_env on every id costs about 2 s each here: the step task of each bus in the fast tier, the rest slow.
CHECKED = [pytest.param(i, marks=() if i.endswith("/Step-v0") else pytest.mark.slow) for i in BUS_IDS]


def _names(vehicle):
    body = [f"{dof}{suffix}" for dof in BODY[vehicle] for suffix in ("", "_velocity" if dof == "heave" else "_rate",
                                                                      "_acceleration")]
    return [f"{base}_{s}" for base in OBSERVATIONS for s in STATIONS[vehicle]] + body


def test_every_road_of_each_bus_has_an_id():
    from sim.config import VEHICLE_ROADS

    for vehicle in BUSES:
        tasks = set(sim.envs.VEHICLE_ENV_IDS[vehicle])
        assert tasks == set(VEHICLE_ROADS[vehicle]) | {"random"}, vehicle
        assert all(env_id in gym.registry for env_id in sim.envs.VEHICLE_ENV_IDS[vehicle].values())


@pytest.mark.parametrize("env_id", CHECKED)
def test_check_env_passes_for_every_bus_id(env_id):
    vehicle = env_id.split("/")[0]
    env = gym.make(env_id, **SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*Box observation space (minimum|maximum) value is")
        check_env(env.unwrapped)
    n = len(STATIONS[vehicle])
    assert env.observation_space.shape == (len(_names(vehicle)),)
    assert env.action_space.shape == (n,) and (env.action_space.low == -1).all() and (env.action_space.high == 1).all()


@pytest.mark.parametrize("vehicle", BUSES)
def test_the_observation_names_are_the_station_columns_then_the_body(vehicle):
    env = gym.make(f"{vehicle}/Step-v0", **SHORT)
    assert list(env.unwrapped.setup.observation_names) == _names(vehicle)
    assert env.unwrapped.setup.observation_size == len(_names(vehicle))


def _episode(env, seed, actions):
    rows, rewards, infos = [env.reset(seed=seed)[0]], [], []
    for action in actions:
        observation, reward, terminated, truncated, info = env.step(action)
        rows.append(observation)
        rewards.append(reward)
        infos.append(info)
        if terminated or truncated:
            break
    return np.array(rows, dtype=float), np.array(rewards), infos, (terminated, truncated)


@pytest.mark.parametrize("env_id", ["half_bus/Iso-v0", "full_bus/Random-v0"])
def test_the_same_seed_gives_the_same_episode(env_id):
    env = gym.make(env_id, episode_s=0.3)
    n = env.action_space.shape[0]
    actions = np.random.default_rng(1).uniform(-1, 1, (30, n)).astype(np.float32)
    a, b, c = (_episode(env, seed, actions) for seed in (7, 8, 7))
    assert np.array_equal(a[0], c[0]) and np.array_equal(a[1], c[1])
    assert not np.array_equal(a[0], b[0])
    assert a[3] == (False, True) and len(a[1]) == 30


def _fixed_force_rows(vehicle, task, fractions, seed=3, **options):
    env = gym.make(f"{vehicle}/{task.capitalize()}-v0", episode_s=0.3, **options)
    rows, _, infos, _ = _episode(env, seed, [np.array(fractions, dtype=np.float32)] * 30)
    return env.unwrapped, rows, infos


# The ISO road's reference integrates a sampled two-track profile: about 10 s here, the slow tier.
@pytest.mark.parametrize("vehicle, task", [("half_bus", "step"), ("full_bus", "pothole"),
                                           pytest.param("full_bus", "iso", marks=pytest.mark.slow)])
def test_a_fixed_action_moves_the_bus_as_the_reference_equations(vehicle, task):
    # The independent check: M q'' + C q' + K q = K_W W + C_W W' + B_F F of the same bus, integrated by
    # scipy without MuJoCo (sim.analysis.reference), on the episode's own road with the env's forces.
    from sim.analysis import reference
    from sim.suite.vehicles import vehicle_of

    fractions = [0.3, -0.2, 0.1, 0.0][:len(STATIONS[vehicle])]
    env, rows, infos = _fixed_force_rows(vehicle, task, fractions)
    forces = np.array([info["force_n"] for info in infos])
    assert np.allclose(forces, np.array(fractions) * 20000.0, rtol=1e-6)  # Box fraction x actuator.force_limit_n
    road = env.road
    roads = lambda t: tuple(map(np.asarray, road.values(t)))  # noqa: E731 - (W_s, W_s') in station order
    expected = reference.simulate(vehicle_of(env.setup.config, vehicle), roads, env.setup.period_s, len(rows),
                                  forces_n=np.vstack([forces, forces[-1:]]))
    names = env.setup.observation_names
    for s in STATIONS[vehicle]:
        for name, value in ((f"suspension_deflection_{s}", expected[f"Y1_{s}"] - expected[f"Y2_{s}"]),
                            (f"body_velocity_{s}", expected[f"Y1_dot_{s}"]),
                            (f"wheel_velocity_{s}", expected[f"Y2_dot_{s}"])):
            column = rows[:, names.index(name)]
            assert np.max(np.abs(column - value)) < 1e-4 * np.max(np.abs(value)), name
    for dof, column in (("heave", "Z"), ("pitch", "pitch"), ("roll", "roll")):
        if dof in BODY[vehicle]:
            value = expected[column]
            assert np.max(np.abs(rows[:, names.index(dof)] - value)) < 1e-4 * np.max(np.abs(value)), dof
    # The reward's terms: each the quarter bus's formula at every station, their mean (weights 1).
    k = 10
    travel = np.mean([-((expected[f"Y1_{s}"][k] - expected[f"Y2_{s}"][k]) / 0.05) ** 2 for s in STATIONS[vehicle]])
    tyre = np.mean([-((expected[f"Y2_{s}"][k] - expected[f"W_{s}"][k]) / 0.005) ** 2 for s in STATIONS[vehicle]])
    assert infos[k - 1]["reward_travel"] == pytest.approx(travel, rel=1e-3, abs=1e-9)
    assert infos[k - 1]["reward_tyre"] == pytest.approx(tyre, rel=1e-3, abs=1e-9)
    assert infos[k - 1]["reward_force"] == pytest.approx(np.mean(-(np.array(fractions) * 4.0) ** 2), rel=1e-6)


@pytest.mark.parametrize("vehicle, task", [("half_bus", "bump"), ("full_bus", "kerb")])
def test_zero_action_is_sim_run_s_passive_episode(vehicle, task):
    # sim.run --vehicle V --ctrl passive runs the bus's lean loop; the env's rows are its trace's rows.
    from sim.suite.fast_episode import run_fast_bus_episode

    env, rows, _ = _fixed_force_rows(vehicle, task, [0.0] * len(STATIONS[vehicle]), overrides=SHORT["overrides"])
    result = run_fast_bus_episode(env.setup.config, "passive", task, 3, vehicle)
    trace, names = result.trace, env.setup.observation_names
    assert len(trace["t"]) == len(rows) - 1
    for s in STATIONS[vehicle]:
        np.testing.assert_allclose(rows[:-1, names.index(f"suspension_deflection_{s}")],
                                   np.asarray(trace[f"Y1_{s}"]) - np.asarray(trace[f"Y2_{s}"]), rtol=0, atol=1e-7)
        np.testing.assert_allclose(rows[:-1, names.index(f"wheel_velocity_{s}")], trace[f"Y2_dot_{s}"],
                                   rtol=0, atol=1e-6)
    np.testing.assert_allclose(rows[:-1, names.index("heave")], trace["Z"], rtol=0, atol=1e-7)
    assert np.abs(rows[:, names.index("heave")]).max() > 1e-4  # the road moved the bus


def test_bus_options_that_are_the_quarter_bus_s_are_refused():
    with pytest.raises(UserError, match="randomise: the full_bus's environments take their plant from the config"):
        gym.make("full_bus/Step-v0", randomise={"m1": {"uniform": [0, 0.1]}})
    with pytest.raises(UserError, match="unknown task 'gravel' of the half_bus; choose one of: step, bump"):
        sim.envs.quarter.VehicleEnv(task="gravel", vehicle="half_bus")
    with pytest.raises(ConfigError, match="preview.range_m: 5.0: the half_bus's environments have no road-preview"):
        gym.make("half_bus/Step-v0", overrides=["preview.range_m=5"])
    with pytest.raises(ConfigError, match="ideal actuator and perfect"):
        gym.make_vec("full_bus/Step-v0", num_envs=2, vectorization_mode="vector_entry_point",
                     overrides=["actuator.bandwidth_hz=20"])
    env = gym.make("half_bus/Step-v0", episode_s=0.1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"must have shape \(2,\)"):
        env.step(np.zeros(4))


class _ConstantPolicy:
    def __init__(self, fraction: float, stations: int):
        self.fraction, self.stations = fraction, stations

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.full((len(observation), self.stations), self.fraction, dtype=np.float32), None


@pytest.mark.parametrize("env_id", [pytest.param(i, marks=() if i.endswith("/Step-v0") else pytest.mark.slow)
                                    for i in BUS_IDS])
def test_sb3_make_vec_env_and_evaluate_policy_run_every_bus_id(env_id):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.evaluation import evaluate_policy

    stations = len(STATIONS[env_id.split("/")[0]])
    venv = make_vec_env(env_id, n_envs=2, env_kwargs={**SHORT, "episode_s": 0.25})
    rewards, lengths = evaluate_policy(_ConstantPolicy(0.5, stations), venv, n_eval_episodes=2,
                                       return_episode_rewards=True)
    assert lengths == [25, 25]
    # Half the 20 kN limit against the 5 kN reference at every station: the force term alone is -4 a step.
    assert all(np.isfinite(rewards)) and max(rewards) <= -4.0 * 25
    venv.close()


@pytest.mark.render
@pytest.mark.parametrize("vehicle, task", [("half_bus", "bump"), ("full_bus", "rig")])
def test_rendering_returns_frames_of_the_moving_bus(vehicle, task):
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    env = gym.make(f"{vehicle}/{task.capitalize()}-v0", render_mode="rgb_array", render_size=(240, 136), **SHORT)
    env.reset(seed=0)
    rest = env.render()
    n = env.action_space.shape[0]
    for _ in range(25):
        env.step(np.ones(n, dtype=np.float32))
    moved = env.render()
    env.reset(seed=0)
    again = env.render()
    env.close()
    assert rest.shape == (136, 240, 3) and rest.dtype == np.uint8 and rest.std() > 5  # a picture, not a blank
    assert np.abs(moved.astype(int) - rest.astype(int)).mean() > 0.1  # the bus and its road moved
    assert np.array_equal(rest, again)  # the same episode, drawn again in the same context


# -- the body's forces as the action (action="body", sim.envs.actions) -------------------------------

@pytest.mark.parametrize("vehicle", BUSES)
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_body_actions_reach_the_corners_as_the_wanted_generalised_forces(vehicle):
    from controllers.coupled_base import corner_to_modal_map
    from sim.suite.vehicles import bus_parameters

    env = gym.make(f"{vehicle}/Step-v0", action="body", **SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*Box observation space (minimum|maximum) value is")
        check_env(env.unwrapped)
    dofs = len(BODY[vehicle])
    assert env.action_space.shape == (dofs,)
    t = corner_to_modal_map(bus_parameters(env.unwrapped.setup.config, vehicle))
    # the most each mode gets from the corners at 20 kN: heave N x 20 kN, pitch sum |x| x 20 kN, roll sum |y| x 20 kN
    scales = np.abs(t).sum(axis=1) * 20000.0
    env.reset(seed=0)
    inside = np.array([0.3, -0.2, 0.1][:dofs], dtype=np.float32)  # within the box: exactly Q, pinv(T) Q
    forces = env.step(inside)[4]["force_n"]
    np.testing.assert_allclose(t @ forces, inside.astype(float) * scales, rtol=1e-9)
    np.testing.assert_allclose(forces, np.linalg.pinv(t) @ (inside.astype(float) * scales), rtol=1e-9)
    forces = env.step(np.ones(dofs, dtype=np.float32))[4]["force_n"]  # every mode at its most at once: clipped
    assert np.abs(forces).max() <= 20000.0 * (1 + 1e-12)
    # the same corner forces given per station make the same episode
    stations = gym.make(f"{vehicle}/Step-v0", **SHORT)
    body, corner = env.reset(seed=4)[0], stations.reset(seed=4)[0]
    for _ in range(5):
        body, _, _, _, info = env.step(inside)
        corner = stations.step((info["force_n"] / 20000.0).astype(np.float32))[0]
    np.testing.assert_allclose(body, corner, rtol=1e-5, atol=1e-7)


def test_body_actions_batched_equal_single_and_the_quarter_bus_refuses_them():
    venv = gym.make_vec("full_bus/Step-v0", num_envs=2, vectorization_mode="vector_entry_point", action="body",
                        episode_s=0.1)
    single = gym.make("full_bus/Step-v0", action="body", episode_s=0.1)
    assert venv.single_action_space.shape == (3,)
    actions = np.random.default_rng(3).uniform(-1, 1, (5, 2, 3)).astype(np.float32)
    venv.reset(seed=0)
    single.reset(seed=1)
    for k in range(5):
        observation, reward, _, _, info = venv.step(actions[k])
        expected, expected_reward, _, _, expected_info = single.step(actions[k, 1])
        np.testing.assert_allclose(info["force_n"][1], expected_info["force_n"], rtol=1e-12)
        np.testing.assert_allclose(observation[1], expected, rtol=1e-6, atol=1e-9)
        assert reward[1] == pytest.approx(expected_reward, rel=1e-9)
    with pytest.raises(UserError, match="action 'body': the quarter bus's one force is its body's heave force"):
        gym.make("quarter_bus/Step-v0", action="body")
    with pytest.raises(UserError, match="action 'modal': choose one of stations, body"):
        gym.make("half_bus/Step-v0", action="modal")
