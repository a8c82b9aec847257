"""sim.suite.fast_episode gives bit for bit the traces of sim.suite.episode.run_episode."""

import numpy as np
import pytest

from sim.config import load_config
from sim.suite.episode import run_episode
from sim.suite.fast_episode import run_fast_episode
from sim.roads.base import BumpRoad


@pytest.mark.parametrize("config_path", [None, "configs/paper.yaml"], ids=["default", "paper"])
@pytest.mark.parametrize("road", ["step", "bump"])
@pytest.mark.parametrize("name", ["passive", "p", "pi", "pd", "pid"])
def test_traces_are_bit_identical(config_path, road, name):
    config = load_config(config_path, ["simulation.duration_s=1.0"])
    slow, fast = run_episode(config, name, road, 3), run_fast_episode(config, name, road, 3)
    assert slow.status == fast.status == "ok"
    np.testing.assert_array_equal(fast.trace.to_array(), slow.trace.to_array())
    assert fast.metrics == slow.metrics


# The batch's tests hold each copy against the lean loop (sim.run's episode, and what runs a copy the batch cannot
# give): these tie it to run_episode for the rest of the batched controllers, on the random road, and on the bump
# where no other test does (skyhook's: below; the whole-vehicle ones': tests/test_coupled_one_station.py).
_BATCHED = ["skyhook", "groundhook", "hybrid", "lqr", "hinf", "h2", "modal_skyhook", "roll_skyhook", "full_lqr"]
_BATCHED_CASES = [(n, "iso") for n in _BATCHED] + [(n, "bump") for n in ("groundhook", "hybrid", "lqr", "hinf", "h2")]


@pytest.mark.parametrize("name, road", _BATCHED_CASES, ids=["-".join(c) for c in _BATCHED_CASES])
def test_traces_are_bit_identical_for_the_batched_controllers(name, road):
    """The Python lean loop (the compiled one against it, the linear laws to 1e-12: tests/test_compiled_episode.py)."""
    config = load_config(None, ["simulation.duration_s=0.5"])
    slow, fast = run_episode(config, name, road, 0), run_fast_episode(config, name, road, 0, compiled=False)
    assert slow.status == fast.status == "ok"
    np.testing.assert_array_equal(fast.trace.to_array(), slow.trace.to_array())
    assert fast.metrics == slow.metrics


def test_sub_stepped_control_is_bit_identical():
    config = load_config(None, ["simulation.duration_s=0.5", "simulation.control_period_s=0.004"])
    slow, fast = run_episode(config, "pid", "bump", 0), run_fast_episode(config, "pid", "bump", 0)
    np.testing.assert_array_equal(fast.trace.to_array(), slow.trace.to_array())


def test_a_diverging_run_fails_at_the_same_time_with_the_same_message():
    config = load_config("configs/paper.yaml", ["simulation.duration_s=0.5"])
    slow, fast = run_episode(config, "nn", "step", 0), run_fast_episode(config, "nn", "step", 0)
    assert slow.status == fast.status == "failed"
    assert fast.message == slow.message
    np.testing.assert_array_equal(fast.trace.to_array(), slow.trace.to_array())


def test_road_profile_replaces_the_task_road():
    config = load_config(None, ["simulation.duration_s=0.5"])
    road = BumpRoad(0.05, 2.0, 10.0, 0.0)
    result = run_fast_episode(config, "passive", "step", 0, road_profile=road)
    np.testing.assert_array_equal(result.trace.W, road.height(result.trace.t))


@pytest.mark.parametrize("vehicle, road", [("quarter_bus", "bump"), ("half_bus", "step"), ("full_bus", "pothole")])
@pytest.mark.parametrize("name", ["passive", "skyhook"])
def test_one_door_for_every_vehicle_dm_control_and_lean_loop_agree(vehicle, road, name):
    """run_episode and run_fast_episode take every vehicle: the same trace and metrics to the bit."""
    config = load_config(None, ["simulation.duration_s=0.4", f"run.vehicle={vehicle}"])
    slow = run_episode(config, name, road, 2, vehicle=vehicle)
    fast = run_fast_episode(config, name, road, 2, vehicle=vehicle)
    assert slow.status == fast.status == "ok", (slow.message, fast.message)
    assert slow.trace.stations == fast.trace.stations == (("",) if vehicle == "quarter_bus" else slow.corners)
    np.testing.assert_array_equal(fast.trace.to_array(), slow.trace.to_array())
    assert fast.metrics == slow.metrics and len(fast.trace) == 400
