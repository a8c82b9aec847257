"""Actuator lag, rate limit, saturation and sensor noise (sim.suite.realism) through the task and both runners."""

import math

import numpy as np
import pytest

from sim.config import load_config
from sim.suite.episode import run_episode
from sim.suite.fast_episode import run_fast_episode
from sim.suite.realism import Realism


def test_default_and_paper_configs_are_ideal():
    assert Realism.from_config(load_config()) is None
    assert Realism.from_config(load_config("configs/paper.yaml")) is None
    assert Realism.from_config(load_config("configs/realistic.yaml")) is not None


def test_lag_is_the_sampled_first_order_step_response():
    actuator = Realism(0.001, bandwidth_hz=10.0)
    forces = [actuator.actuate(1000.0) for _ in range(50)]
    k = np.arange(1, 51)
    np.testing.assert_allclose(forces, 1000.0 * (1 - np.exp(-2 * math.pi * 10.0 * 0.001 * k)), rtol=1e-12)
    actuator.reset()
    assert actuator.force_n == 0.0


def test_rate_limit_then_saturation():
    actuator = Realism(0.002, force_limit_n=1500.0, rate_limit_n_s=250000.0)  # 500 N per period
    assert [actuator.actuate(10000.0) for _ in range(4)] == [500.0, 1000.0, 1500.0, 1500.0]
    assert actuator.actuate(-10000.0) == 1000.0


def test_noise_has_its_std_and_the_same_seed_gives_the_same_noise():
    realism = Realism(0.001, noise_std={"body_acceleration": 0.05})
    draws = []
    for seed in (1, 1):
        random = np.random.RandomState(seed)
        draws.append([float(realism.observe({"body_acceleration": np.array(0.0)}, random)["body_acceleration"])
                      for _ in range(4000)])
    assert draws[0] == draws[1]
    assert np.std(draws[0]) == pytest.approx(0.05, rel=0.05)
    with pytest.raises(ValueError, match="unknown observations"):
        Realism(0.001, noise_std={"road_height": 0.1})


@pytest.mark.parametrize("road", ["step", "iso"])
def test_realistic_runs_are_reproducible_and_identical_in_both_runners(road):
    config = load_config("configs/realistic.yaml", ["simulation.duration_s=0.6"])
    slow, fast = run_episode(config, "pid", road, 4), run_fast_episode(config, "pid", road, 4)
    assert slow.ok and fast.ok
    np.testing.assert_array_equal(fast.trace.to_array(), slow.trace.to_array())
    again = run_fast_episode(config, "pid", road, 4)
    np.testing.assert_array_equal(again.trace.to_array(), fast.trace.to_array())
    assert len(fast.trace) == 300  # 500 Hz control: the period differs from the 1 ms step


def test_the_bus_feels_the_lagged_force():
    config = load_config("configs/realistic.yaml", ["simulation.duration_s=0.2", "sensors.body_velocity_std_m_s=0"])
    result = run_fast_episode(config, "pid", "step", 0)
    force = result.trace.F
    assert np.max(np.abs(np.diff(force))) <= 500000.0 * 0.002 + 1e-9  # the rate limit holds
    assert abs(force[0]) < 0.12 * 20000.0  # one 2 ms lag step of a saturated command: 1 - exp(-0.126)
