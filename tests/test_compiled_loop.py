"""The batched episode compiled whole (sim.batch.compiled_loop) is each vehicle's Python batched loop,
bit for bit: the quarter bus's (``run_heave``, sim.batch.heave_copies) and the half and full bus's
(``run_body``, sim.batch.body_copies), both through sim.batch.batched."""

import dataclasses
import unittest.mock

import mujoco
import numpy as np
import pytest

from controllers.pid import PID
from controllers.registry import register
from controllers.skyhook import Skyhook
from sim.batch import batched, compiled_loop
from sim.batch.copies import batched_model
from sim.config import load_config
from sim.suite.episode import build_controller
from sim.suite.tasks import load_task as load
from tests import test_batch_physics
from tests.test_batch_physics import _plants

_LAWS = ["passive", "p", "pi", "pd", "pid", "skyhook", "groundhook", "hybrid"]
_VEHICLES = ["quarter_bus", "half_bus", "full_bus"]


def _config(path=None, duration_s=0.4):
    return test_batch_physics._config(path, duration_s)


def _bus_configs(vehicle, count=3, duration_s=0.35, extra=()):  # the kerb starts at 0.333 s
    base = load_config(None, [f"run.vehicle={vehicle}", f"simulation.duration_s={duration_s}", *extra])
    rng = np.random.default_rng(7)
    configs = []
    for _ in range(count):
        bus = base.bus
        fields = dict(mass_kg=bus.mass_kg * rng.uniform(0.8, 1.2), cg_x_m=rng.uniform(-0.5, 0.5))
        if vehicle == "full_bus":
            fields["cg_y_m"] = rng.uniform(-0.2, 0.2)
        configs.append(base.replace(bus=dataclasses.replace(bus, **fields)))
    return base, configs


def _episodes(base, configs, controller, road, vehicle):
    return batched.BatchedEpisodes(configs, base, controller, [road] * len(configs), [0] * len(configs), vehicle)


def _batched(vehicle, controller, road, compiled, path=None):
    """One batch of perturbed copies of ``vehicle`` through its batched episode."""
    if vehicle == "quarter_bus":
        config = _config(path)
        assert compiled_loop.law_of(build_controller(config, controller)) is not None
        return batched.run_batched_episodes(config, _plants(config.plant, 6), controller, road, 0,
                                                  compiled=compiled)
    base, configs = _bus_configs(vehicle, extra=() if path is None else ["actuator.force_limit_n=null"])
    return _episodes(base, configs, controller, road, vehicle).run_batched(compiled=compiled)


def _same(compiled, python):
    for a, b in zip(compiled, python, strict=True):
        assert (a.status, a.message) == (b.status, b.message)
        np.testing.assert_array_equal(a.trace.to_array(), b.trace.to_array())
        assert list(a.metrics) == list(b.metrics)  # the same figures, in the same order
        for name, value in a.metrics.items():  # equal, or both None, or both NaN
            assert value == b.metrics[name] or (value != value and b.metrics[name] != b.metrics[name]), name


def test_the_compiled_loop_calls_the_library_the_bindings_loaded_and_finds_every_function():
    assert compiled_loop.mj_step_address() is not None, "libmujoco or MjModel._address not found: the Python loop runs"
    assert compiled_loop.mujoco_functions() is not None
    # dlopen of the bindings' file returned the loaded library: one libmujoco is mapped, not two.
    with open("/proc/self/maps") as maps:
        mapped = {line.split()[-1] for line in maps if "libmujoco" in line}
    assert len(mapped) == 1, mapped


_ROADS = {"quarter_bus": ["step", "bump", "iso"], "half_bus": ["pothole", "iso"], "full_bus": ["pothole", "iso"]}


@pytest.mark.parametrize("path", [None, "configs/paper.yaml"], ids=["limited-force", "unlimited"])
@pytest.mark.parametrize("vehicle,road", [(v, r) for v in _VEHICLES for r in _ROADS[v]])
@pytest.mark.parametrize("controller", _LAWS)
def test_the_compiled_loop_gives_the_python_loops_results_bit_for_bit(controller, vehicle, road, path, monkeypatch):
    ran = []
    loop = "run_heave" if vehicle == "quarter_bus" else "run_body"
    real = getattr(compiled_loop, loop)
    monkeypatch.setattr(compiled_loop, loop, lambda *args: ran.append(1) or real(*args))
    compiled = _batched(vehicle, controller, road, True, path)
    assert ran == [1]  # the compiled loop ran, not the Python one
    _same(compiled, _batched(vehicle, controller, road, False, path))


@pytest.mark.parametrize("vehicle", _VEHICLES)
def test_the_road_tables_have_the_times_the_steps_reach_and_the_roads_values(vehicle):
    if vehicle == "quarter_bus":
        config = _config(duration_s=0.2)
        road = load("iso", {"config": config, "random": 0}).task.road
        model, stations = batched_model(_plants(config.plant, 3), 0.001), [road]
    else:
        base, configs = _bus_configs(vehicle, count=1)
        episodes = _episodes(base, configs, "pid", "iso", vehicle)
        model, stations = episodes.copies.model, episodes.copies.roads_by_group[0].roads
    data = mujoco.MjData(model)
    h = model.opt.timestep
    times, heights, rates, ahead = compiled_loop.road_tables([stations], 0.0, h, 200)
    reached = [data.time]
    for _ in range(200):
        mujoco.mj_step(model, data)
        reached.append(data.time)
    np.testing.assert_array_equal(times, reached)
    for s, station in enumerate(stations):
        np.testing.assert_array_equal(np.stack([heights[:, 0, s], rates[:, 0, s]]),
                                      np.array([station.at(t) for t in times]).T)
        np.testing.assert_array_equal(ahead[:, 0, s], [station.at(t + h)[0] for t in times])
    if vehicle == "quarter_bus":  # warp's one-road table: the same values, and the drive's acceleration
        times_1, height, rate, acceleration = compiled_loop.road_table(road, 0.0, h, 200)
        np.testing.assert_array_equal(times_1, times)
        np.testing.assert_array_equal(height, heights[:-1, 0, 0])
        np.testing.assert_array_equal(acceleration, [2.0 * (road.at(t + h)[0] - w - r * h) / (h * h)
                                                     for t, w, r in zip(times[:-1], height, rate)])


@pytest.mark.parametrize("m1", [80.0, 1.0], ids=["slow-divergence", "fast-divergence"])
def test_diverging_quarter_bus_copies_are_frozen_as_the_python_loop_freezes_them(m1):
    config = _config("configs/paper.yaml", duration_s=0.6)
    plants = [config.plant, dataclasses.replace(config.plant, m1=m1), dataclasses.replace(config.plant, m1=3000.0)]
    compiled = batched.run_batched_episodes(config, plants, "pd", "step", 0, compiled=True)
    python = batched.run_batched_episodes(config, plants, "pd", "step", 0, compiled=False)
    assert not compiled[1].ok
    _same(compiled, python)


def test_two_bus_roads_and_a_sub_stepped_control_period_run_compiled_too():
    base, configs = _bus_configs("full_bus", extra=["simulation.control_period_s=0.002"])
    roads = ["pothole", "kerb", "pothole"]
    runs = [batched.BatchedEpisodes(configs, base, "pid", roads, [0, 0, 1], "full_bus") for _ in range(2)]
    assert runs[0].copies.n_sub_steps == 2
    _same(runs[0].run_batched(compiled=True), runs[1].run_batched(compiled=False))


def test_a_mujoco_warning_in_the_compiled_bus_loop_sends_the_chunk_to_the_runs_alone():
    # The paper-like unlimited force with a derivative gain RK4 at 1 ms cannot hold: MuJoCo warns.
    base, configs = _bus_configs("full_bus", count=2, extra=["controllers.pd.kd=1.0e+9", "actuator.force_limit_n=null"])
    statuses = []
    real = compiled_loop.run_body

    def spy(*args):
        statuses.append(real(*args))
        return statuses[-1]

    episodes = _episodes(base, configs, "pd", "pothole", "full_bus")
    with unittest.mock.patch.object(compiled_loop, "run_body", spy):
        results = episodes.run()
    # The chunk warns, and so does each copy run alone (sim.run's compiled episode, one copy of run_body),
    # whose Python loop then gives the result of record.
    assert statuses == [compiled_loop.WARNING] * 3 and episodes.fell_back
    python = _episodes(base, configs, "pd", "pothole", "full_bus")
    _same(results, python.run(compiled=False))
    assert python.fell_back


def test_the_compiled_trace_tables_are_the_layouts_trace_rows():
    base, configs = _bus_configs("full_bus", count=3)
    layouts = _episodes(base, configs, "pid", "pothole", "full_bus").copies.layouts
    sources = np.random.default_rng(3).normal(size=(150, 3, layouts[0].trace_source_width))  # > 2 blocks
    sources[:, :, -2:] = (0.0, 1.0)
    tables = compiled_loop.trace_tables(layouts, sources)
    for i, layout in enumerate(layouts):
        np.testing.assert_array_equal(tables[:, i, :].T, layout.trace_rows(sources[:, i]))


def test_the_figures_of_every_bus_copy_at_once_are_each_copys_own():
    from sim.batch import metrics as batch_metrics
    from sim.suite.episode import attach_bus_metrics

    base, configs = _bus_configs("full_bus", count=3, duration_s=0.5)
    results = _episodes(base, configs, "skyhook", "iso", "full_bus").run_batched(compiled=False)
    traces = [result.trace for result in results]
    height = _episodes(base, configs, "skyhook", "iso", "full_bus").copies.envs[0].task.road.height_m
    for figures, result, config in zip(batch_metrics.bus_rows(traces, configs, "full_bus", height), results, configs):
        attach_bus_metrics(result, config, height)
        assert list(figures) == list(result.metrics)
        assert figures == result.metrics


class _Doubled(PID):
    def __call__(self, observation):
        return 2.0 * super().__call__(observation)


class _Clipped(Skyhook):
    def clip(self, force):
        return super().clip(0.5 * force)


@pytest.mark.parametrize("kind", [_Doubled, _Clipped])
def test_a_subclass_that_changes_the_law_keeps_the_python_loop(kind):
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
    doubled = batched.run_batched_episodes(config, plants, "doubled_pid_test", "step", 0)
    plain = batched.run_batched_episodes(config, plants, "pid", "step", 0)
    assert all(a.ok for a in doubled)
    assert not np.array_equal(doubled[0].trace.F, plain[0].trace.F)  # its own law ran, not the compiled PID's
