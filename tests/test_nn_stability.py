"""The default neural controller never diverges: random steps and bumps, nominal and perturbed plants.

Each episode lasts 1.5 s, long enough for every road event to start within
0.5 s and end (a 5 m bump at 5 m/s takes 1 s), and the weights learnt in one
episode carry into the next: 100 episodes are 150,000 on-line updates.
"""

import dataclasses

import numpy as np
import pytest

from sim.config import load_config
from sim.suite.episode import build_controller
from sim.suite.fast_episode import run_fast_episode
from sim.suite.training import random_road

EPISODES = 100
DURATION_S = 1.5
PLANTS = {
    "nominal": {},
    "m1+20%": {"m1": 1.2}, "m1-20%": {"m1": 0.8},
    "k1+20%": {"k1": 1.2}, "k1-20%": {"k1": 0.8},
    "c1+20%": {"c1": 1.2}, "c1-20%": {"c1": 0.8},
}


def _road(random):
    road = random_road(random)
    # Every road event starts within the first 0.5 s, so that it ends inside the episode.
    if hasattr(road, "start_s"):
        return dataclasses.replace(road, start_s=min(road.start_s, 0.5))
    return dataclasses.replace(road, start_m=min(road.start_m, 0.5 * road.speed_m_s))


@pytest.mark.parametrize("plant", PLANTS, ids=list(PLANTS))
@pytest.mark.slow  # 100 episodes of 1.5 s with on-line learning: about 25 s of CPU per plant
def test_default_nn_learning_on_line_stays_finite(plant):
    base = load_config(overrides=[f"simulation.duration_s={DURATION_S}"])
    scaled = {key: getattr(base.plant, key) * factor for key, factor in PLANTS[plant].items()}
    config = base.replace(plant=dataclasses.replace(base.plant, **scaled))
    controller = build_controller(config, "nn")
    random = np.random.RandomState(2024)
    for seed in range(EPISODES):
        road = _road(random)
        result = run_fast_episode(config, controller, "step", seed, road_profile=road)
        assert result.ok, f"{plant}, episode {seed}, {road}: {result.message}"
        trace = result.trace.to_array()
        assert np.isfinite(trace).all() and np.abs(trace[:, 7]).max() <= config.actuator.force_limit_n
        assert np.isfinite(controller.kernel.theta).all()
        assert not np.array_equal(controller.kernel.theta, controller._initial_theta)  # it learnt
        controller.keep_learnt()  # the next episode goes on from here


@pytest.mark.slow  # 100 episodes of 1.5 s with on-line learning: about 25 s of CPU per plant
def test_default_nn_stays_finite_without_a_force_limit_too():
    """The paper's unlimited actuator: the bounds of the network alone keep it finite."""
    config = load_config(overrides=[f"simulation.duration_s={DURATION_S}", "actuator.force_limit_n=null"])
    controller = build_controller(config, "nn")
    random = np.random.RandomState(99)
    for seed in range(EPISODES):
        result = run_fast_episode(config, controller, "step", seed, road_profile=_road(random))
        assert result.ok and np.isfinite(result.trace.to_array()).all(), result.message
        controller.keep_learnt()
