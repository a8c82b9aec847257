"""nn_coupled in the compiled bus loop (sim.batch.nn_coupled_law): a network per copy, against each copy's own
controller and against ``sim.run``'s episode loop, bit for bit (the same operations on the same operands)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sim.batch import batched, compiled_loop, nn_coupled_law
from sim.batch.eligibility import COMPILED, TAKEN, batch_reason
from sim.config import load_config
from sim.suite.episode import build_bus_controller
from sim.suite.fast_episode import run_fast_bus_episode
from sim.suite.layout import OBSERVATIONS

_STATE = ("theta", "velocity", "h", "y", "S", "Q")
_VARIANTS = {  # config overrides of controllers.nn_coupled: each a branch of the law
    "default": [],
    "all-plain": ["controllers.nn_coupled.output_feedback=all", "controllers.nn_coupled.weights=null",
                  "controllers.nn_coupled.update=plain", "controllers.nn_coupled.learning_rate=1.0e-4"],
    "none-unbounded": ["controllers.nn_coupled.coupling=none", "controllers.nn_coupled.recurrence_bound=null",
                       "controllers.nn_coupled.weights=null"],
    "frozen": ["controllers.nn_coupled.learn_online=false"],
}


def _config(vehicle, limit, extra=(), duration_s=0.3):
    return load_config(None, [f"run.vehicle={vehicle}", f"simulation.duration_s={duration_s}",
                              f"actuator.force_limit_n={'null' if limit is None else limit}", *extra])


def _assert_same_network(kernel, other):
    for name in _STATE:
        np.testing.assert_array_equal(getattr(kernel, name), getattr(other, name), err_msg=name)


@pytest.mark.parametrize("variant", list(_VARIANTS))
@pytest.mark.parametrize("vehicle, limit", [("full_bus", 400.0), ("half_bus", None)])
def test_the_law_gives_each_copys_own_controllers_forces_and_networks(vehicle, limit, variant):
    """Random observations of 2 copies (Y1 - Y2 at the P gain's scale, so that F_P is of the clip's size)
    through each copy's own ``NeuralCoupled.__call__`` and through the compiled law, 60 steps: every force
    and, handed back, every weight, momentum, state and sensitivity bit for bit; one copy's hand-back sets
    the controller's own kernel and components."""
    config = _config(vehicle, limit, _VARIANTS[variant])
    copies = 2
    pythons = [build_bus_controller(config, "nn_coupled", vehicle) for _ in range(copies)]
    (code, gains), reason = compiled_loop.law_and_reason(pythons[0])
    assert code == compiled_loop.NN_COUPLED and reason.startswith("law nn_coupled (")
    p = len(pythons[0].corners)
    memory = compiled_loop.memory_for((code, gains), copies, p)
    rng = np.random.default_rng(5)
    scales = np.array([0.004, 0.05, 2.0, 0.05, 20.0, 0.5])[:, None]
    expected, got, force = [], [], np.empty(copies * p)
    for _ in range(60):
        observed = rng.normal(size=(6, copies * p)) * scales
        expected.append(np.concatenate([np.asarray(python({key: observed[k, i * p:(i + 1) * p]
                                                           for k, key in enumerate(OBSERVATIONS)}), dtype=float)
                                        for i, python in enumerate(pythons)]))
        compiled_loop.law_with_body_for(code)(code, gains, memory, np.nan if limit is None else limit, observed,
                                    np.zeros((0, copies)), force)
        got.append(force.copy())
    np.testing.assert_array_equal(np.array(got), np.array(expected))
    if limit is not None:
        assert (np.abs(np.array(expected)) == limit).any()  # the clip was reached
    kernels = nn_coupled_law.hand_back(build_bus_controller(config, "nn_coupled", vehicle), gains, memory)
    for kernel, python in zip(kernels, pythons, strict=True):
        _assert_same_network(kernel, python.kernel)
    learnt = variant != "frozen"
    assert (not np.array_equal(pythons[0].kernel.theta, gains[-len(pythons[0].kernel.theta):])) == learnt
    single = build_bus_controller(config, "nn_coupled", vehicle)
    assert nn_coupled_law.hand_back(single, gains, memory[1:]) == [single.kernel]
    _assert_same_network(single.kernel, pythons[1].kernel)
    for mine, theirs in zip(single.components, pythons[1].components, strict=True):
        np.testing.assert_array_equal(mine, theirs)


@pytest.mark.parametrize("vehicle, road", [("full_bus", "pothole"), ("half_bus", "iso")])
def test_the_compiled_bus_loop_gives_nn_coupleds_episode_loop(vehicle, road, monkeypatch):
    """Two copies of different mass against ``sim.run``'s episode loop (the controller built on the design bus,
    as each run alone): every trace column and metric bit for bit, and each copy's learnt network."""
    base = _config(vehicle, 500.0)
    configs = [base.replace(bus=dataclasses.replace(base.bus, mass_kg=base.bus.mass_kg * f)) for f in (0.9, 1.15)]
    ran = []
    real = compiled_loop.run_body
    monkeypatch.setattr(compiled_loop, "run_body", lambda *args: ran.append(1) or real(*args))
    TAKEN.clear()
    episodes = batched.BatchedEpisodes(configs, base, "nn_coupled", [road] * 2, [0] * 2, vehicle)
    results = episodes.run_batched()
    assert ran == [1] and TAKEN == {("nn_coupled", COMPILED): 2}  # the compiled loop ran, no copy alone
    for i, config in enumerate(configs):
        controller = build_bus_controller(base, "nn_coupled", vehicle)
        alone = run_fast_bus_episode(config, controller, road, 0, vehicle, compiled=False)  # not the same law
        assert (results[i].status, results[i].message) == (alone.status, alone.message) and alone.ok
        assert results[i].trace.columns == alone.trace.columns
        np.testing.assert_array_equal(results[i].trace.to_array(), alone.trace.to_array())
        assert list(results[i].metrics) == list(alone.metrics)
        for name, value in alone.metrics.items():
            got = results[i].metrics[name]
            assert got == value or (value != value and got != got), name
        _assert_same_network(episodes.copies.learnt_networks[i], controller.kernel)


def test_the_quarter_bus_runs_its_one_station_in_the_compiled_loop(monkeypatch):
    """Three plants (m1 +-15 %) on the bump, 0.3 s, against each run alone through ``sim.run``'s episode loop:
    every trace column bit for bit but ``body_acc`` (the batch computes Y1'' from the suspension's force for
    every controller: to 1e-12 of its peak), every metric bit for bit or, where it reads Y1'', to 1e-12
    relative; one copy's controller is handed back as its episode leaves it."""
    from controllers.one_station import OneStation
    from sim.suite.episode import build_controller
    from sim.suite.fast_episode import run_fast_episode
    from sim.suite.trace import COLUMNS

    config = load_config(None, ["simulation.duration_s=0.3"])
    assert batch_reason(config, "nn_coupled") is None
    (code, gains), reason = compiled_loop.law_and_reason(build_controller(config, "nn_coupled"))
    assert code == compiled_loop.NN_COUPLED and reason.startswith("law nn_coupled (1 x 4 inputs, 6 + 6 hidden")
    assert compiled_loop.needs_accelerations((code, gains))  # body_acceleration is one of its inputs
    plants = [dataclasses.replace(config.plant, m1=config.plant.m1 * f) for f in (0.85, 1.0, 1.15)]
    ran = []
    real = compiled_loop.run_heave
    monkeypatch.setattr(compiled_loop, "run_heave", lambda *args: ran.append(1) or real(*args))
    compiled = batched.run_batched_episodes(config, plants, "nn_coupled", "bump", 0)
    assert ran == [1]
    acc = COLUMNS.index("body_acc")
    for plant, result in zip(plants, compiled, strict=True):
        alone = run_fast_episode(config.replace(plant=plant), "nn_coupled", "bump", 0, compiled=False)
        assert alone.ok and result.ok
        a, b = result.trace.to_array(), alone.trace.to_array()
        np.testing.assert_array_equal(np.delete(a, acc, axis=1), np.delete(b, acc, axis=1))
        assert np.abs(a[:, acc] - b[:, acc]).max() <= 1e-12 * np.abs(b[:, acc]).max()
        assert list(result.metrics) == list(alone.metrics)
        for name, value in alone.metrics.items():
            got = result.metrics[name]
            if value is None or value != value:
                assert got is None if value is None else got != got, name
            else:
                assert got == pytest.approx(value, rel=1e-12, abs=1e-300), name
    one = build_controller(config, "nn_coupled")
    assert isinstance(one, OneStation)
    memory = compiled_loop.memory_for((code, gains), 1)
    python = build_controller(config, "nn_coupled")
    force = np.empty(1)
    rng = np.random.default_rng(2)
    for _ in range(30):
        observed = rng.normal(size=(6, 1)) * np.array([0.004, 0.05, 2.0, 0.05, 20.0, 0.5])[:, None]
        expected = python({key: observed[k, 0] for k, key in enumerate(OBSERVATIONS)})
        compiled_loop.law_for(code)(code, gains, memory, np.nan, observed, force)
        assert force[0] == expected
    nn_coupled_law.hand_back(one, gains, memory)
    _assert_same_network(one.coupled.kernel, python.coupled.kernel)
    assert one.components == python.components


def test_a_changed_controller_keeps_the_episode_loop():
    assert batch_reason(_config("full_bus", None), "nn_coupled") is None
    from controllers.nn_coupled import NeuralCoupled

    class Louder(NeuralCoupled):
        def __call__(self, observation):
            return 2.0 * super().__call__(observation)

    config = _config("half_bus", None)
    built = build_bus_controller(config, "nn_coupled", "half_bus")
    louder = Louder(built.params, config.simulation.control_period_s, None, built.vehicle)
    law, reason = compiled_loop.law_and_reason(louder)
    assert law is None and reason == "Louder: its own __call__, which the compiled loop does not run"
