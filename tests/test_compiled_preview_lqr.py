"""preview_lqr in the compiled batched loop, every vehicle: without a road-preview scan (the batched loops have
no such sensor: a sweep refuses ``preview.range_m`` > 0) it is the discrete LQR with its own gain, run as a
linear state-space law (sim.batch.linear_law), to rounding: 1e-12 of each trace column's peak, 1e-12 relative
in each metric, against its own ``__call__`` (tests/test_batch_linear_law.py), the Python batched loop and
``sim.run``'s episode loop."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.preview_lqr import PreviewLQR
from sim.batch import batched, compiled_loop
from sim.config import load_config
from sim.suite.episode import build_bus_controller, build_controller
from sim.suite.fast_episode import run_fast_bus_episode, run_fast_episode
from tests.compiled_support import compiled_and_python
from tests.compiled_support import assert_close, column_error
from tests.test_batch_linear_law import _bus_configs, _quarter_config
from tests.test_batch_physics import _plants

def test_its_law_has_its_own_gain_not_lqrs():
    """Its forces against its own ``__call__``: tests/test_batch_linear_law.py (parametrised with it)."""
    config = load_config()
    code, gains = compiled_loop.law_of(build_controller(config, "preview_lqr"))
    lqr = compiled_loop.law_of(build_controller(config, "lqr"))
    assert code == lqr[0] == compiled_loop.LINEAR and len(lqr[1]) == len(gains)
    assert not np.array_equal(lqr[1], gains)  # its own (discrete) gain


def test_a_subclass_with_its_own_feedforward_keeps_the_python_loop():
    class Ahead(PreviewLQR):
        def feedforward(self, scan, age_s):
            return super().feedforward(scan, age_s)

    base = build_controller(load_config(), "preview_lqr")
    assert compiled_loop.law_of(Ahead(base.params, base.control_period_s, base.force_limit_n)) is None


@pytest.mark.parametrize("path,road", [(None, "step"), (None, "bump"), (None, "iso"), ("configs/paper.yaml", "bump")])
def test_the_quarter_bus_compiled_is_the_python_loop_and_each_copy_the_episode_loop(path, road, monkeypatch):
    config = _quarter_config(path, duration_s=0.5)
    plants = _plants(config.plant, 4)
    compiled, python = compiled_and_python(monkeypatch, "quarter_bus", lambda compiled: batched.run_batched_episodes(
        config, plants, "preview_lqr", road, 0, compiled=compiled))
    assert_close(compiled, python)
    assert_close(compiled, [run_fast_episode(config.replace(plant=plant), "preview_lqr", road, 0, compiled=False)
                              for plant in plants])
    lqr = batched.run_batched_episodes(config, plants, "lqr", road, 0)  # another controller: the test can fail
    assert min(column_error(a.trace, b.trace) for a, b in zip(compiled, lqr)) > 1e-3


def test_a_preview_sensor_is_refused_by_the_batched_copies():
    config = load_config(None, ["preview.range_m=2.0", "simulation.duration_s=0.3"])
    with pytest.raises(ValueError, match="road preview cannot run batched"):
        batched.run_batched_episodes(config, _plants(config.plant, 2), "preview_lqr", "bump", 0)


@pytest.mark.parametrize("vehicle,road", [("full_bus", "step"), ("full_bus", "iso"), ("half_bus", "bump")])
def test_the_bus_compiled_is_the_python_loop_and_the_episode_loop(vehicle, road, monkeypatch):
    base, configs = _bus_configs(vehicle)
    compiled, python = compiled_and_python(monkeypatch, vehicle, lambda compiled: batched.BatchedEpisodes(
        configs, base, "preview_lqr", [road] * 3, [0] * 3, vehicle).run_batched(compiled=compiled))
    assert_close(compiled, python)
    assert_close(compiled, [run_fast_bus_episode(config, build_bus_controller(base, "preview_lqr", vehicle), road, 0,
                                                  vehicle, compiled=False) for config in configs])
