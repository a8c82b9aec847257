"""The semi-active laws in the compiled batched loop (sim.batch.semi_active_law), every vehicle: bit for bit
the controllers' own forces, the Python batched loop and ``sim.run``'s episode loop (the quarter bus's
body acceleration aside, which its batched copies compute from the force: to rounding, docs/batch.md)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from controllers.semi_active import SaSkyhook
from sim.batch import batched, compiled_loop, semi_active_law
from sim.config import load_config
from sim.suite.episode import build_bus_controller, build_controller
from sim.suite.fast_episode import run_fast_bus_episode, run_fast_episode
from sim.suite.layout import OBSERVATIONS
from tests.compiled_support import compiled_and_python
from tests.test_batch_physics import _plants

SEMI_ACTIVE = ["sa_skyhook", "sa_groundhook", "sa_hybrid", "sa_skyhook_onoff", "sa_groundhook_onoff",
               "sa_hybrid_onoff"]
LIMIT_N = 400.0  # reached by every law on every road below (their peaks in these episodes: 0.8-19 kN)


def _sets(vehicle, limit, duration_s):
    return [f"run.vehicle={vehicle}", f"simulation.duration_s={duration_s}",
            f"actuator.force_limit_n={'null' if limit is None else limit}"]


def _bits(values) -> bytes:
    return np.ascontiguousarray(values, dtype=float).tobytes()  # -0.0 and 0.0 told apart


@pytest.mark.parametrize("limit", [LIMIT_N, None], ids=["clipped", "unlimited"])
@pytest.mark.parametrize("controller", SEMI_ACTIVE)
def test_the_law_gives_the_controllers_own_forces_bit_for_bit(controller, limit):
    """Random observations of 7 copies, a third of the velocities exactly 0 (every law's v = 0 and
    Y' = 0 branches), through the controller's __call__ and through the compiled law."""
    python = build_controller(load_config(None, _sets("quarter_bus", limit, 1.0)), controller)
    code, gains = compiled_loop.law_of(python)
    assert code == compiled_loop.SEMI_ACTIVE
    memory = compiled_loop.memory_for((code, gains), 7)
    rng = np.random.default_rng(11)
    force, clipped = np.empty(7), 0
    for _ in range(300):
        observed = rng.normal(size=(6, 7)) * np.array([0.02, 0.3, 3.0, 0.3, 30.0, 0.5])[:, None]
        observed[[1, 3, 5]] *= rng.uniform(size=(3, 7)) > 1 / 3
        expected = np.asarray(python(dict(zip(OBSERVATIONS, observed))), dtype=float)
        compiled_loop.law_for(code)(code, gains, memory, np.nan if limit is None else limit, observed, force)
        assert _bits(force) == _bits(expected)
        clipped += int(np.sum(np.abs(expected) == LIMIT_N))
    assert clipped > 50 if limit is not None else clipped == 0


def test_a_subclass_with_its_own_force_keeps_the_python_loop():
    class Stronger(SaSkyhook):
        def force(self, y1, y2, v):
            return 2.0 * super().force(y1, y2, v)

    base = build_controller(load_config(), "sa_skyhook")
    law, reason = compiled_loop.law_and_reason(Stronger(base.params, base.control_period_s, base.force_limit_n))
    assert law is None and "its law is not compiled" in reason
    assert semi_active_law.parameters_and_reason(build_controller(load_config(), "skyhook")) == (None, "")


def _same(a, b):
    """Trace and metrics of ``a`` are ``b``'s to the last bit (NaN and None alike)."""
    assert (a.status, a.message) == (b.status, b.message)
    assert a.trace.columns == b.trace.columns and _bits(a.trace.to_array()) == _bits(b.trace.to_array())
    assert list(a.metrics) == list(b.metrics)
    for name, value in b.metrics.items():
        assert a.metrics[name] == value or (value != value and a.metrics[name] != a.metrics[name]), name


@pytest.mark.parametrize("road", ["step", "bump", "iso"])
@pytest.mark.parametrize("controller", SEMI_ACTIVE)
def test_the_quarter_bus_compiled_is_the_python_loop_and_each_copy_the_episode_loop(controller, road, monkeypatch):
    config = load_config(None, _sets("quarter_bus", LIMIT_N, 0.4))  # the bump starts at 0.2 s
    plants = _plants(config.plant, 4)
    compiled, python = compiled_and_python(monkeypatch, "quarter_bus", lambda compiled: batched.run_batched_episodes(
        config, plants, controller, road, 0, compiled=compiled))
    for a, b in zip(compiled, python, strict=True):
        _same(a, b)
    assert max(np.abs(r.trace.F).max() for r in compiled) == LIMIT_N  # the clip was reached
    acceleration = compiled[0].trace.columns.index("body_acc")
    for plant, result in zip(plants, compiled):  # sim.run's loop on each copy's plant
        alone = run_fast_episode(config.replace(plant=plant), controller, road, 0, compiled=False)
        a, b = result.trace.to_array(), alone.trace.to_array()
        rest = [k for k in range(a.shape[1]) if k != acceleration]
        assert _bits(a[:, rest]) == _bits(b[:, rest])  # every state, the force, the road, the time
        peak = np.abs(b[:, acceleration]).max()
        assert np.abs(a[:, acceleration] - b[:, acceleration]).max() <= 1e-12 * peak
        assert list(result.metrics) == list(alone.metrics)
        for name, value in alone.metrics.items():
            if value is None or value != value:  # not settled, or no such figure: the same
                assert result.metrics[name] is None if value is None else result.metrics[name] != result.metrics[name]
            else:
                assert result.metrics[name] == pytest.approx(value, rel=1e-12, abs=1e-300), name


def _bus_configs(vehicle, limit):
    base = load_config(None, _sets(vehicle, limit, 0.35))  # the kerb of the bump starts at 0.333 s
    rng = np.random.default_rng(7)
    configs = []
    for _ in range(3):
        fields = dict(mass_kg=base.bus.mass_kg * rng.uniform(0.8, 1.2), cg_x_m=rng.uniform(-0.5, 0.5))
        if vehicle == "full_bus":
            fields["cg_y_m"] = rng.uniform(-0.2, 0.2)
        configs.append(base.replace(bus=dataclasses.replace(base.bus, **fields)))
    return base, configs


@pytest.mark.parametrize("vehicle,road,limit", [("full_bus", "step", LIMIT_N), ("full_bus", "iso", LIMIT_N),
                                                ("half_bus", "bump", LIMIT_N), ("full_bus", "bump", None)])
@pytest.mark.parametrize("controller", SEMI_ACTIVE)
def test_the_bus_compiled_is_the_python_loop_and_the_episode_loop_bit_for_bit(controller, vehicle, road, limit,
                                                                              monkeypatch):
    """Three perturbed buses (mass, centre of mass): the bus's Python batched loop is the episode loop
    bit for bit (tests/test_bus_batched.py), and so is the compiled one."""
    base, configs = _bus_configs(vehicle, limit)
    compiled, python = compiled_and_python(monkeypatch, vehicle, lambda compiled: batched.BatchedEpisodes(
        configs, base, controller, [road] * 3, [0] * 3, vehicle).run_batched(compiled=compiled))
    for a, b in zip(compiled, python, strict=True):
        _same(a, b)
    if limit is not None:  # the clip was reached
        forces = [k for k, name in enumerate(compiled[0].trace.columns) if name.startswith("F_")]
        assert max(np.abs(r.trace.to_array()[:, forces]).max() for r in compiled) == limit
    for config, result in zip(configs, compiled):
        _same(result, run_fast_bus_episode(config, build_bus_controller(base, controller, vehicle), road, 0,
                                           vehicle, compiled=False))
