"""The batched episode compiled whole (sim.batch.compiled_loop) is the Python loop, bit for bit."""

import dataclasses

import mujoco
import numpy as np
import pytest

from controllers.pid import PID
from controllers.registry import register
from controllers.skyhook import Skyhook
from sim.batch import compiled_loop
from sim.batch import physics as batch_physics
from sim.config import load_config
from sim.suite.episode import build_controller
from sim.suite.tasks import load_task as load
from tests import test_batch_physics
from tests.test_batch_physics import _plants

_LAWS = ["passive", "p", "pi", "pd", "pid", "skyhook", "groundhook", "hybrid"]


def _config(path=None, duration_s=0.4):
    return test_batch_physics._config(path, duration_s)


def _assert_same(compiled, python):
    for a, b in zip(compiled, python, strict=True):
        assert (a.status, a.message) == (b.status, b.message)
        np.testing.assert_array_equal(a.trace.to_array(), b.trace.to_array())
        assert a.metrics.keys() == b.metrics.keys()
        for name, value in a.metrics.items():  # equal, or both None, or both NaN
            assert value == b.metrics[name] or (value != value and b.metrics[name] != b.metrics[name]), name


def test_the_compiled_step_calls_the_library_the_bindings_loaded():
    assert compiled_loop.mj_step_address() is not None, "libmujoco or MjModel._address not found: the Python loop runs"
    # dlopen of the bindings' file returned the loaded library: one libmujoco is mapped, not two.
    with open("/proc/self/maps") as maps:
        mapped = {line.split()[-1] for line in maps if "libmujoco" in line}
    assert len(mapped) == 1, mapped


@pytest.mark.parametrize("path", [None, "configs/paper.yaml"], ids=["limited-force", "paper-unlimited"])
@pytest.mark.parametrize("road", ["step", "bump", "iso"])
@pytest.mark.parametrize("controller", _LAWS)
def test_the_compiled_loop_gives_the_python_loops_results_bit_for_bit(controller, road, path):
    config = _config(path)
    assert compiled_loop.law_of(build_controller(config, controller)) is not None
    plants = _plants(config.plant, 6)
    compiled = batch_physics.run_batched_episodes(config, plants, controller, road, 0, compiled=True)
    python = batch_physics.run_batched_episodes(config, plants, controller, road, 0, compiled=False)
    _assert_same(compiled, python)


@pytest.mark.parametrize("m1", [80.0, 1.0], ids=["slow-divergence", "fast-divergence"])
def test_diverging_copies_are_frozen_as_the_python_loop_freezes_them(m1):
    config = _config("configs/paper.yaml", duration_s=0.6)
    plants = [config.plant, dataclasses.replace(config.plant, m1=m1), dataclasses.replace(config.plant, m1=3000.0)]
    compiled = batch_physics.run_batched_episodes(config, plants, "pd", "step", 0, compiled=True)
    python = batch_physics.run_batched_episodes(config, plants, "pd", "step", 0, compiled=False)
    assert not compiled[1].ok
    _assert_same(compiled, python)


def test_the_road_table_has_the_times_mj_step_reaches():
    config = _config(duration_s=0.2)
    plants = _plants(config.plant, 3)
    env = load("iso", {"config": config, "random": 0})
    batch = batch_physics.BatchedBuses(batch_physics.batched_model(plants, 0.001), env.task.road)
    batch.reset()
    times, height, rate, _ = compiled_loop.road_table(batch.road, batch.data.time, 0.001, 200)
    reached = [batch.data.time]
    for _ in range(200):
        mujoco.mj_step(batch.model, batch.data)
        reached.append(batch.data.time)
    np.testing.assert_array_equal(times, reached)
    np.testing.assert_array_equal(np.stack([height, rate]), np.array([env.task.road.at(t) for t in times[:-1]]).T)


class _Doubled(PID):
    def __call__(self, observation):
        return 2.0 * super().__call__(observation)


class _Clipped(Skyhook):
    def clip(self, force):
        return super().clip(0.5 * force)


@pytest.mark.parametrize("kind", [_Doubled, _Clipped])
def test_a_subclass_that_changes_the_law_keeps_the_python_loop(kind, monkeypatch):
    config = _config()
    base = build_controller(config, "pid" if kind is _Doubled else "skyhook")
    controller = kind(base.params, base.control_period_s, base.force_limit_n)
    assert compiled_loop.law_of(controller) is None
    assert compiled_loop.law_of(base) is not None


def test_a_plugin_subclass_runs_batched_through_the_python_loop(monkeypatch):
    import controllers.registry as registry

    monkeypatch.setattr(registry, "_CLASSES", dict(registry._CLASSES))
    register("doubled_pid_test")(type("DoubledPID", (_Doubled,), {}))
    config = _config(duration_s=0.2)
    config = config.replace(controllers={**config.controllers, "doubled_pid_test": config.controllers["pid"]})
    plants = _plants(config.plant, 3)
    doubled = batch_physics.run_batched_episodes(config, plants, "doubled_pid_test", "step", 0)
    plain = batch_physics.run_batched_episodes(config, plants, "pid", "step", 0)
    assert all(a.ok for a in doubled)
    assert not np.array_equal(doubled[0].trace.F, plain[0].trace.F)  # its own law ran, not the compiled PID's
