"""The batched bus episode compiled whole (sim.batch.compiled_loop.run_body) is the Python loop, bit for bit."""

import dataclasses

import mujoco
import numpy as np
import pytest

from sim.batch import bus_batched, compiled_loop
from sim.config import load_config

_LAWS = ["passive", "p", "pi", "pd", "pid", "skyhook", "groundhook", "hybrid"]


def _configs(vehicle, count=3, duration_s=0.35, extra=()):  # the kerb starts at 0.333 s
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
    return bus_batched.BatchedBusEpisodes(configs, base, controller, [road] * len(configs), [0] * len(configs),
                                          vehicle)


def _same(compiled, python):
    for a, b in zip(compiled, python, strict=True):
        assert (a.status, a.message) == (b.status, b.message)
        np.testing.assert_array_equal(a.trace.to_array(), b.trace.to_array())
        assert list(a.metrics) == list(b.metrics)  # the same figures, in the same order
        for name, value in a.metrics.items():
            assert value == b.metrics[name] or (value != value and b.metrics[name] != b.metrics[name]), name


def test_the_compiled_loop_finds_every_mujoco_function_it_calls():
    assert compiled_loop.mujoco_functions() is not None


@pytest.mark.parametrize("road", ["pothole", "iso"])
@pytest.mark.parametrize("vehicle", ["full_bus", "half_bus"])
@pytest.mark.parametrize("controller", _LAWS)
def test_the_compiled_bus_loop_gives_the_python_loops_results_bit_for_bit(controller, vehicle, road, monkeypatch):
    base, configs = _configs(vehicle)
    ran = []
    real = compiled_loop.run_body
    monkeypatch.setattr(compiled_loop, "run_body", lambda *args: ran.append(1) or real(*args))
    compiled = _episodes(base, configs, controller, road, vehicle).run_batched(compiled=True)
    assert ran == [1]  # the compiled loop ran, not the Python one
    python = _episodes(base, configs, controller, road, vehicle).run_batched(compiled=False)
    _same(compiled, python)


def test_two_roads_and_a_sub_stepped_control_period_run_compiled_too():
    base, configs = _configs("full_bus", extra=["simulation.control_period_s=0.002"])
    roads = ["pothole", "kerb", "pothole"]
    runs = [bus_batched.BatchedBusEpisodes(configs, base, "pid", roads, [0, 0, 1], "full_bus") for _ in range(2)]
    assert runs[0].n_sub_steps == 2
    _same(runs[0].run_batched(compiled=True), runs[1].run_batched(compiled=False))


def test_a_mujoco_warning_in_the_compiled_loop_sends_the_chunk_to_the_runs_alone():
    # The paper-like unlimited force with a derivative gain RK4 at 1 ms cannot hold: MuJoCo warns.
    base, configs = _configs("full_bus", count=2, extra=["controllers.pd.kd=1.0e+9", "actuator.force_limit_n=null"])
    statuses = []
    real = compiled_loop.run_body

    def spy(*args):
        statuses.append(real(*args))
        return statuses[-1]

    episodes = _episodes(base, configs, "pd", "pothole", "full_bus")
    import unittest.mock

    with unittest.mock.patch.object(compiled_loop, "run_body", spy):
        results = episodes.run()
    assert statuses == [compiled_loop.WARNING] and episodes.fell_back
    python = _episodes(base, configs, "pd", "pothole", "full_bus")
    _same(results, python.run(compiled=False))
    assert python.fell_back


def test_the_compiled_trace_tables_are_the_layouts_trace_rows():
    base, configs = _configs("full_bus", count=3)
    layouts = _episodes(base, configs, "pid", "pothole", "full_bus").layouts
    sources = np.random.default_rng(3).normal(size=(50, 3, layouts[0].trace_source_width))
    sources[:, :, -2:] = (0.0, 1.0)
    tables = compiled_loop.trace_tables(layouts, sources)
    for i, layout in enumerate(layouts):
        np.testing.assert_array_equal(tables[:, i, :].T, layout.trace_rows(sources[:, i]))


def test_the_figures_of_every_copy_at_once_are_each_copys_own():
    from sim.batch import metrics as batch_metrics
    from sim.suite.episode import attach_bus_metrics

    base, configs = _configs("full_bus", count=3, duration_s=0.5)
    results = _episodes(base, configs, "skyhook", "iso", "full_bus").run_batched(compiled=False)
    traces = [result.trace for result in results]
    height = _episodes(base, configs, "skyhook", "iso", "full_bus").envs[0].task.road.height_m
    for figures, result, config in zip(batch_metrics.bus_rows(traces, configs, "full_bus", height), results, configs):
        attach_bus_metrics(result, config, height)
        assert list(figures) == list(result.metrics)
        assert figures == result.metrics


def test_the_road_tables_have_the_times_the_steps_reach():
    base, configs = _configs("full_bus", count=1)
    episodes = _episodes(base, configs, "pid", "iso", "full_bus")
    model, data = episodes.model, mujoco.MjData(episodes.model)
    times, heights, rates, ahead = compiled_loop.road_tables([road.roads for road in episodes.roads_by_group], 0.0, model.opt.timestep, 100)
    reached = [data.time]
    for _ in range(100):
        mujoco.mj_step(model, data)
        reached.append(data.time)
    np.testing.assert_array_equal(times, reached)
    road = episodes.roads_by_group[0]
    np.testing.assert_array_equal(heights[7, 0], road.values(times[7])[0])
    np.testing.assert_array_equal(ahead[7, 0], road.values(times[7] + model.opt.timestep)[0])
