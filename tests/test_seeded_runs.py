"""sim.suite.seeded_runs: a bus's seeds batched give the lean loop's results to the last bit, and only the laws
that the compiled loop runs bit for bit batch."""

from __future__ import annotations

import numpy as np
import pytest

from sim.config import load_config
from sim.suite.fast_episode import run_fast_bus_episode
from sim.suite.seeded_runs import batches_bit_for_bit, run_bus_seeds


def _configs(vehicle: str, *changes: str, seeds=(0, 1, 2)) -> list:
    return [load_config(None, [f"run.vehicle={vehicle}", "simulation.duration_s=0.6", "roads.iso.speed_m_s=30.0",
                               f"run.seed={seed}", *changes]) for seed in seeds]


@pytest.mark.slow  # ~3 s of CPU, most of it numba's cached loop loaded (more on a loaded machine)
@pytest.mark.parametrize("vehicle, controller, changes", [
    ("full_bus", "pid", ("controllers.pid.ki=40000.0",)), ("full_bus", "skyhook", ()),
    ("half_bus", "passive", ("bus.corners.rl.k1=90000.0",)), ("full_bus", "nn", ())])
def test_batched_seeds_are_the_lean_loop_s_results_bit_for_bit(vehicle, controller, changes):
    configs = _configs(vehicle, *changes)
    assert batches_bit_for_bit(configs, controller)
    batched = run_bus_seeds(configs, controller, "iso", [0, 1, 2])
    alone = [run_fast_bus_episode(config, controller, "iso", seed, compiled=False) for seed, config in enumerate(configs)]
    assert [r.metrics for r in batched] == [r.metrics for r in alone]
    for a, b in zip(batched, alone):
        assert a.trace.columns == b.trace.columns
        for name in a.trace.columns:
            assert np.array_equal(a.trace[name], b.trace[name]), name
    assert alone[0].metrics != alone[1].metrics  # the seeds are other roads: a shuffle of them would show


def test_only_the_bit_for_bit_laws_on_the_bus_batch():
    assert not batches_bit_for_bit(_configs("full_bus"), "lqr")  # a linear law: compiled to rounding
    assert not batches_bit_for_bit(_configs("full_bus"), "full_lqr")  # a whole-vehicle law: the same
    assert not batches_bit_for_bit(_configs("quarter_bus"), "skyhook")  # its copies are other models
    assert not batches_bit_for_bit(_configs("full_bus", "nonlinear.bump_stops=true"), "skyhook")
    mixed = _configs("full_bus", seeds=(0,)) + _configs("full_bus", "controllers.skyhook.c_sky=1000.0", seeds=(1,))
    assert not batches_bit_for_bit(mixed, "skyhook")  # more than the seed differs


def test_what_does_not_batch_runs_seed_by_seed_as_before():
    configs = _configs("full_bus", seeds=(0, 1))
    runs = run_bus_seeds(configs, "lqr", "iso", [0, 1])
    assert [r.metrics for r in runs] == [run_fast_bus_episode(c, "lqr", "iso", s).metrics
                                         for s, c in enumerate(configs)]


@pytest.mark.slow  # ~3 s of CPU: three 0.6-s full-bus runs batched, then alone (more when numba loads its loop)
def test_copies_on_other_iso_roads_batch_bit_for_bit():
    """Configs that differ in their ISO road's class and speed batch (sim.design.nn_roads: nine roads at once),
    each copy on its own road, the lean loop's results to the last bit."""
    roads = (("roads.iso.road_class=B", "roads.iso.speed_m_s=10.0"), ("roads.iso.road_class=D", "roads.iso.speed_m_s=30.0"),
             ("roads.iso.road_class=C", "roads.iso.speed_m_s=20.0"))
    configs = [_configs("full_bus", *road, seeds=(seed,))[0] for seed, road in enumerate(roads)]
    assert batches_bit_for_bit(configs, "nn")
    batched = run_bus_seeds(configs, "nn", "iso", [0, 1, 2])
    alone = [run_fast_bus_episode(config, "nn", "iso", seed, compiled=False) for seed, config in enumerate(configs)]
    assert [r.metrics for r in batched] == [r.metrics for r in alone]
    from sim.design.verify import bus_worst

    force = [bus_worst(r.metrics, c)["rms_force_n"] for r, c in zip(alone, configs)]
    assert force[0] < force[2] < force[1]  # B 10, C 20 and D 30: each copy on its own road
