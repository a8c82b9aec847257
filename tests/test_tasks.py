"""dm_control tasks: specs, observations, reward, determinism, force limit, every controller."""

import dm_env
import numpy as np
import pytest

import controllers
import sim
from sim.config import load_config
from sim.suite.episode import run_episode
from sim.suite.fast_episode import run_fast_episode
from sim.errors import UserError
from sim.suite.tasks import OBSERVATIONS, TASKS

DEFAULT = load_config()
SHORT = load_config(overrides=["simulation.duration_s=0.5"])


@pytest.mark.parametrize("task", list(TASKS))
def test_observations_match_their_spec_and_are_finite(task):
    env = sim.load(task, {"config": SHORT})
    spec = env.observation_spec()
    assert list(spec) == list(OBSERVATIONS)
    timestep = env.reset()
    for _ in range(50):
        for name, value in timestep.observation.items():
            spec[name].validate(value)
            assert np.all(np.isfinite(value)), name
        timestep = env.step(np.array([500.0]))
        assert 0.0 <= timestep.reward <= 1.0


@pytest.mark.parametrize("task", list(TASKS))
def test_episode_has_duration_over_period_steps(task):
    env = sim.load(task, {"config": SHORT})
    timestep, steps = env.reset(), 0
    while not timestep.last():
        timestep = env.step(np.zeros(1))
        steps += 1
    assert steps == 500
    assert timestep.step_type == dm_env.StepType.LAST


@pytest.mark.parametrize("task", list(TASKS))
def test_action_spec_is_the_force_limit(task):
    spec = sim.load(task, {"config": DEFAULT}).action_spec()
    assert spec.shape == (1,) and spec.minimum[0] == -20000.0 and spec.maximum[0] == 20000.0
    unlimited = sim.load(task, {"config": load_config("configs/paper.yaml")}).action_spec()
    assert np.isinf(unlimited.maximum[0])


def test_force_beyond_the_limit_is_clipped():
    env = sim.load("step", {"config": SHORT, "record": True})
    env.reset()
    env.step(np.array([1e6]))
    env.step(np.array([-1e6]))
    np.testing.assert_array_equal(env.task.recorder.trace().F, [20000.0, -20000.0])


@pytest.mark.parametrize("task", list(TASKS))
def test_same_seed_same_episode_bit_for_bit(task):
    first = run_episode(SHORT, "pid", task, seed=7).trace.to_array()
    second = run_episode(SHORT, "pid", task, seed=7).trace.to_array()
    assert first.tobytes() == second.tobytes()


def test_unknown_task_lists_the_choices():
    with pytest.raises(UserError, match=r"unknown task 'rig'; choose one of: step, bump"):
        sim.load("rig")


def test_body_acceleration_observation_is_the_accelerometer_without_gravity():
    env = sim.load("bump", {"config": SHORT})
    env.reset()
    for _ in range(300):
        timestep = env.step(np.array([100.0]))
    physics = env.physics
    body = physics.model.jnt_dofadr[physics.model.joint("body_heave").id]
    assert timestep.observation["body_acceleration"] == pytest.approx(physics.data.qacc[body], abs=1e-9)


# 1 s holds the step (at 0 s), the whole bump (0.2-0.5 s at 10 m/s) and the first swing of the wheel
# and body after each: where a controller's force on either road would blow up. The lean loop is the
# one sim.run, sim.compare and sim.benchmark run (tests/test_fast_episode.py: the same trace as
# run_episode's); the 5-s runs of every controller are those of `sim.run --ctrl all` (the goldens).
MATRIX_DURATION_S = 1.0
# read once: a config is frozen, and reading one costs more than the episode (0.2 s)
MATRIX_CONFIGS = {name: load_config(name, [f"simulation.duration_s={MATRIX_DURATION_S}"])
                  for name in ("configs/default.yaml", "configs/paper.yaml")}


@pytest.mark.parametrize("task", list(TASKS))
@pytest.mark.parametrize("config_name", list(MATRIX_CONFIGS))
@pytest.mark.parametrize("name", [n for n in controllers.names() if n != "nn"])
def test_every_controller_runs_both_tasks_without_divergence(name, task, config_name):
    result = run_fast_episode(MATRIX_CONFIGS[config_name], name, task)
    assert result.ok, result.message
    assert len(result.trace) == 1000
    assert np.all(np.isfinite(result.trace.to_array()))


@pytest.mark.parametrize("fraction, expected", [
    (0.0, 1.0), (0.019, 1.0), (-0.019, 1.0),  # inside the +/-2 % settling band of the road height
    (0.02 + 0.5, 0.1 ** 0.25),                  # half the margin outside: exp(-(s d)^2 / 2), s^2 = -2 ln 0.1
    (-(0.02 + 1.0), 0.1),                       # one road height outside the band: value_at_margin
], ids=["zero", "inside", "inside-below", "half-margin", "margin"])
def test_reward_is_one_in_the_settling_band_and_a_gaussian_outside(fraction, expected):
    env = sim.load("step", {"config": SHORT})
    env.reset()
    physics = env.physics
    height = env.task.road.height_m  # the 0.1 m step
    physics.named.data.qpos["body_heave"] += fraction * height  # the wheel stays: Y1 - Y2 moves by as much
    physics.forward()
    assert physics.suspension_deflection() == pytest.approx(fraction * height, abs=1e-12)
    assert env.task.get_reward(physics) == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("domain, task, stations", [("quarter_bus", "step", 1), ("half_bus", "step", 2),
                                                    ("full_bus", "step", 4)])
def test_one_task_family_for_every_vehicle(domain, task, stations):
    """sim.suite.load's VehicleTask: one force per station, the same seed the same episode."""
    import sim.suite
    from sim.suite.tasks import VehicleTask, observation_names

    def episode():
        env = sim.suite.load(domain, task, {"config": SHORT, "random": 3})
        assert isinstance(env.task, VehicleTask) and env.action_spec().shape == (stations,)
        timestep, seen = env.reset(), []
        assert list(timestep.observation) == list(observation_names(domain))
        for _ in range(20):
            timestep = env.step(np.full(stations, 300.0))
            seen.append(np.concatenate([np.ravel(v) for v in timestep.observation.values()]))
            assert 0.0 <= timestep.reward <= 1.0
        return np.array(seen)

    np.testing.assert_array_equal(episode(), episode())
    with pytest.raises(UserError, match="unknown task 'moon'"):
        sim.suite.load(domain, "moon")
