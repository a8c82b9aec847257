"""sim.batch.compiled_episode with nn_coupled (every vehicle) and the compiled episode's bookkeeping: the trace,
metrics and learnt network of the Python lean loop bit for bit (``sim.batch.nn_coupled_law`` runs the operations
of ``NeuralCoupled.__call__`` on the same operands), no trace kept when not recording, the first try's time in a
stopped run's, and the learnt networks of the quarter bus's batched copies kept as the bus's."""

import dataclasses
import json
import time
import types

import numpy as np
import pytest

from sim.batch import batched, compiled_episode, compiled_loop
from sim.config import load_config
from sim.suite.episode import build_bus_controller, build_controller
from sim.suite.fast_episode import LOOP_COMPILED, LOOP_PYTHON, EpisodeLoop, run_fast_episode
from sim.suite.tasks import load

_STATE = ("theta", "velocity", "h", "y", "S", "Q")
_VEHICLES = [("quarter_bus", "bump"), ("half_bus", "iso"), ("full_bus", "pothole")]


def _config(vehicle, overrides=(), duration_s=0.5):
    return load_config(None, [f"simulation.duration_s={duration_s}", f"run.vehicle={vehicle}", *overrides])


def _controller(config, name, vehicle):
    return build_controller(config, name) if vehicle == "quarter_bus" else build_bus_controller(config, name, vehicle)


def _network(controller):
    return getattr(controller, "coupled", controller)  # the quarter bus's NeuralCoupled behind OneStation


def _assert_same_network(kernel, other):
    for name in _STATE:
        np.testing.assert_array_equal(getattr(kernel, name), getattr(other, name), err_msg=name)


@pytest.mark.parametrize("vehicle, road", _VEHICLES, ids=[v for v, _ in _VEHICLES])
def test_nn_coupled_compiled_episode_is_the_python_loops_bit_for_bit(vehicle, road):
    """Every trace column (bytes: -0.0 too), every metric, the learnt network (weights, momentum, state,
    sensitivities) and the controller's components, at a force limit the force reaches."""
    config = _config(vehicle, ["actuator.force_limit_n=500.0"])
    (fast, fast_controller), (slow, slow_controller) = (
        (run_fast_episode(config, c, road, 1, vehicle=vehicle, compiled=compiled), c)
        for compiled, c in ((True, _controller(config, "nn_coupled", vehicle)),
                            (False, _controller(config, "nn_coupled", vehicle))))
    assert fast.status == slow.status == "ok", (fast.message, slow.message)
    assert (fast.loop, slow.loop) == (LOOP_COMPILED, LOOP_PYTHON)
    assert fast.trace.columns == slow.trace.columns
    assert fast.trace.to_array().tobytes() == slow.trace.to_array().tobytes()
    assert fast.metrics == slow.metrics
    force = fast.trace.to_array()[:, [i for i, c in enumerate(fast.trace.columns) if c.startswith("F")]]
    assert np.abs(force).max() == 500.0  # the clip was reached
    fast_net, slow_net = _network(fast_controller), _network(slow_controller)
    _assert_same_network(fast_net.kernel, slow_net.kernel)
    for mine, theirs in zip(fast_net.components, slow_net.components, strict=True):
        np.testing.assert_array_equal(mine, theirs)
    initial = _network(_controller(config, "nn_coupled", vehicle)).kernel.theta
    assert not np.array_equal(fast_net.kernel.theta, initial)  # it learnt


def test_frozen_nn_coupled_is_compiled_and_keeps_its_weights():
    config = _config("full_bus", ["controllers.nn_coupled.learn_online=false"], 0.3)
    controllers = [build_bus_controller(config, "nn_coupled", "full_bus") for _ in range(2)]
    fast, slow = (run_fast_episode(config, c, "pothole", 0, vehicle="full_bus", compiled=k)
                  for c, k in zip(controllers, (True, False)))
    assert fast.loop == LOOP_COMPILED and fast.trace.to_array().tobytes() == slow.trace.to_array().tobytes()
    _assert_same_network(controllers[0].kernel, controllers[1].kernel)
    np.testing.assert_array_equal(controllers[0].kernel.theta,
                                  build_bus_controller(config, "nn_coupled", "full_bus").kernel.theta)


def test_sim_run_says_nn_coupled_ran_compiled(tmp_path):
    from sim import run

    for vehicle in ("quarter_bus", "full_bus"):
        out = tmp_path / vehicle
        assert run.main(["--ctrl", "nn_coupled", "--vehicle", vehicle, "--duration", "0.05", "--out", str(out)]) == 0
        assert json.loads((out / "metrics.json").read_text())["loop"] == LOOP_COMPILED


@pytest.mark.parametrize("vehicle, road", [("quarter_bus", "step"), ("full_bus", "iso")])
def test_a_run_without_its_record_keeps_one_trace_row(vehicle, road, monkeypatch):
    """record=False: the compiled call writes each step's trace sources into one row (not a row per step),
    and the episode ends as the Python loop's (status, the controller's learnt network)."""
    shapes = []
    if vehicle == "quarter_bus":
        real = compiled_episode.for_law  # the quarter bus's kernel (of the law's family) spied on: its sources

        def spy_for_law(kernel, code):
            kernel = real(kernel, code)

            def spy(*args):
                shapes.append(args[-1].shape)
                return kernel(*args)
            return spy
        monkeypatch.setattr(compiled_episode, "for_law", spy_for_law)
    else:
        real = compiled_loop.run_body

        def spy(*args, **kwargs):
            shapes.append(args[5].shape)
            return real(*args, **kwargs)
        monkeypatch.setattr(compiled_loop, "run_body", spy)
    config = _config(vehicle, duration_s=0.2)
    steps = round(0.2 / config.simulation.control_period_s)
    controllers = [_controller(config, "nn_coupled", vehicle) for _ in range(3)]
    lean, kept = (run_fast_episode(config, c, road, 0, record=r, vehicle=vehicle) for c, r in
                  zip(controllers, (False, True)))
    python = run_fast_episode(config, controllers[2], road, 0, record=False, vehicle=vehicle, compiled=False)
    assert shapes[0][0] == 1 and shapes[1][0] == steps, shapes
    assert lean.loop == kept.loop == LOOP_COMPILED and lean.ok and python.ok and len(lean.trace.to_array()) == 0
    for controller in controllers[1:]:
        _assert_same_network(_network(controllers[0]).kernel, _network(controller).kernel)


def test_a_stopped_compiled_runs_times_include_its_first_try(monkeypatch):
    """A compiled call that stops is run again in Python: the result's wall and CPU times are both tries'."""
    spent = 0.3

    def stopping(*_):
        start = time.process_time()
        while time.process_time() - start < spent:  # CPU time, so that both clocks advance
            pass
        return "a test's stop"
    monkeypatch.setattr(compiled_episode, "run", stopping)
    config = _config("full_bus", duration_s=0.02)
    result = run_fast_episode(config, build_bus_controller(config, "pid", "full_bus"), "iso", 0,
                              vehicle="full_bus")
    assert result.ok and result.loop == f"{LOOP_PYTHON} (the compiled loop stopped: a test's stop)"
    assert result.wall_time_s >= spent and result.cpu_time_s >= spent
    quarter = run_fast_episode(_config("quarter_bus", duration_s=0.02), "pid", "step", 0)
    assert quarter.loop.endswith("a test's stop)") and quarter.wall_time_s >= spent


def test_a_model_with_more_positions_than_velocities_keeps_the_python_loop():
    """The compiled loops read qvel at qpos's addresses: a model with nq != nv (a ball or free joint) is
    refused by the plan with its reason, and by the vector env with a ValueError."""
    from sim.envs.compiled_period import check_dofs

    config = _config("quarter_bus", duration_s=0.05)
    env = load("quarter_bus", "step", {"config": config, "random": 0, "record": True})
    env.reset()
    loop = EpisodeLoop(env, True, 10)
    controller = build_controller(config, "nn_coupled")
    assert compiled_episode.plan(config, "nn_coupled", controller, loop)[0] is not None
    model = loop.model
    loop.model = types.SimpleNamespace(nq=model.nq + 1, nv=model.nv)
    found, why = compiled_episode.plan(config, "nn_coupled", controller, loop)
    assert found is None and why.startswith(f"nq {model.nq + 1} != nv {model.nv}"), why
    check_dofs(model)
    with pytest.raises(ValueError, match="nq .* != nv"):
        check_dofs(loop.model)


def test_the_quarter_bus_batch_keeps_each_copys_learnt_network(monkeypatch):
    """As the bus's ``learnt_networks``: each copy's network (m1 +-15 %) is its run alone's bit for bit."""
    config = load_config(None, ["simulation.duration_s=0.3"])
    plants = [dataclasses.replace(config.plant, m1=config.plant.m1 * f) for f in (0.85, 1.15)]
    configs = [config.replace(plant=batched.PlantConfig(**dataclasses.asdict(p))) for p in plants]
    episodes = batched.BatchedEpisodes(configs, config, "nn_coupled", ["bump"] * 2, [0] * 2)
    assert episodes.learnt_networks is None
    results = episodes.run_batched()
    assert all(r.ok for r in results) and len(episodes.learnt_networks) == 2
    for one, network in zip(configs, episodes.learnt_networks, strict=True):
        alone = build_controller(one, "nn_coupled")
        assert run_fast_episode(one, alone, "bump", 0, compiled=False).ok  # the Python loop: not the same law
        _assert_same_network(network, alone.coupled.kernel)
    assert not np.array_equal(episodes.learnt_networks[0].theta, episodes.learnt_networks[1].theta)
