"""sim.batch.compiled_episode: one episode of the lean loop compiled whole gives the Python lean loop's result.

Bit for bit for passive, the PID and skyhook families, the semi-active laws and the nn (its learnt networks
handed back too); the linear state-space laws within 1e-12 of each trace column's peak and 1e-12 relative in
every metric (their products sum in another order, as in tests/test_batch_linear_law.py). The Python loop is
``compiled=False``, which tests/test_fast_episode.py holds to dm_control's episode."""

import json

import numpy as np
import pytest

from sim.config import load_config
from sim.suite.episode import build_bus_controller, build_controller
from sim.suite.fast_episode import LOOP_COMPILED, LOOP_PYTHON, run_fast_episode

_TOLERANCE = 1e-12
_QUARTER_EXACT = ["passive", "pid", "p", "skyhook", "groundhook", "hybrid", "sa_skyhook", "sa_hybrid_onoff", "nn"]
_QUARTER_LINEAR = ["lqr", "preview_lqr", "hinf", "h2", "modal_skyhook", "full_lqr"]
_BUS_EXACT = [("full_bus", "pid"), ("full_bus", "nn"), ("half_bus", "skyhook"), ("full_bus", "sa_hybrid")]
_BUS_LINEAR = [("full_bus", "lqr"), ("full_bus", "full_lqr"), ("half_bus", "modal_skyhook"),
               ("full_bus", "roll_skyhook")]


def _pair(name: str, vehicle: str = "quarter_bus", road: str = "bump", overrides=()):
    config = load_config(None, ["simulation.duration_s=0.5", f"run.vehicle={vehicle}", *overrides])
    runs = []
    for compiled in (True, False):
        controller = (build_controller(config, name) if vehicle == "quarter_bus"
                      else build_bus_controller(config, name, vehicle))
        runs.append((run_fast_episode(config, controller, road, 1, vehicle=vehicle, compiled=compiled), controller))
    return runs


def _assert_exact(fast, slow):
    assert fast.status == slow.status == "ok", (fast.message, slow.message)
    assert (fast.loop, slow.loop) == (LOOP_COMPILED, LOOP_PYTHON)
    assert fast.trace.columns == slow.trace.columns
    assert fast.trace.to_array().tobytes() == slow.trace.to_array().tobytes()  # -0.0 and NaN payloads too
    assert fast.metrics == slow.metrics


def _assert_close(fast, slow):
    assert fast.status == slow.status == "ok" and fast.loop == LOOP_COMPILED
    a, b = fast.trace.to_array(), slow.trace.to_array()
    assert a.shape == b.shape
    peak = np.maximum(np.abs(b).max(axis=0), 1e-300)
    assert (np.abs(a - b).max(axis=0) <= _TOLERANCE * peak).all()
    assert fast.metrics.keys() == slow.metrics.keys()
    for key, value in slow.metrics.items():
        if value is None or value != value:  # a figure the run does not have (None), or NaN
            assert fast.metrics[key] is None if value is None else fast.metrics[key] != fast.metrics[key], key
        else:
            assert fast.metrics[key] == pytest.approx(value, rel=_TOLERANCE, abs=1e-300), key


@pytest.mark.parametrize("name", _QUARTER_EXACT)
def test_the_quarter_bus_compiled_episode_is_the_lean_loop_bit_for_bit(name):
    (fast, _), (slow, _) = _pair(name)
    _assert_exact(fast, slow)


@pytest.mark.parametrize("name", _QUARTER_LINEAR)
def test_the_quarter_bus_linear_laws_agree_to_rounding(name):
    (fast, _), (slow, _) = _pair(name, road="iso")
    _assert_close(fast, slow)


@pytest.mark.parametrize("vehicle, name", _BUS_EXACT, ids=["-".join(c) for c in _BUS_EXACT])
def test_the_bus_compiled_episode_is_the_lean_loop_bit_for_bit(vehicle, name):
    (fast, _), (slow, _) = _pair(name, vehicle, "pothole")
    _assert_exact(fast, slow)


@pytest.mark.parametrize("vehicle, name", _BUS_LINEAR, ids=["-".join(c) for c in _BUS_LINEAR])
def test_the_bus_linear_laws_agree_to_rounding(vehicle, name):
    (fast, _), (slow, _) = _pair(name, vehicle, "pothole")
    _assert_close(fast, slow)


def test_other_integrators_and_sub_steps_on_the_quarter_bus():
    for overrides in (["simulation.integrator=Euler"], ["simulation.control_period_s=0.004"]):
        (fast, _), (slow, _) = _pair("pid", overrides=overrides)
        _assert_exact(fast, slow)


def test_the_nn_hands_back_the_networks_it_learnt():
    """The weights, momentum, sensitivities and hidden state: what training carries to the next episode."""
    (_, fast), (_, slow) = _pair("nn")
    for name in ("theta", "velocity", "h", "S", "q"):
        np.testing.assert_array_equal(getattr(fast.kernel, name), getattr(slow.kernel, name))
    assert fast.kernel.y == slow.kernel.y and fast.batch is slow.batch is None
    assert not np.array_equal(fast.kernel.theta, build_controller(load_config(), "nn").kernel.theta)  # it learnt
    (_, fast), (_, slow) = _pair("nn", "full_bus", "pothole")  # a network per corner
    for name in ("theta", "velocity", "h", "S", "q", "y"):
        np.testing.assert_array_equal(getattr(fast.controllers[0].batch, name),
                                      getattr(slow.controllers[0].batch, name))


def test_a_run_the_compiled_loop_cannot_finish_is_the_python_loops():
    """The paper's nn diverges on the step: the compiled call stops, and the Python loop's failure is the record."""
    config = load_config("configs/paper.yaml", ["simulation.duration_s=0.5"])
    fast, slow = (run_fast_episode(config, "nn", "step", 0, compiled=c) for c in (True, False))
    assert fast.status == slow.status == "failed" and fast.message == slow.message
    assert fast.loop.startswith(f"{LOOP_PYTHON} (the compiled loop stopped: ")
    np.testing.assert_array_equal(fast.trace.to_array(), slow.trace.to_array())


@pytest.mark.parametrize("name, overrides, reason", [
    ("mpc", ["controllers.mpc.solver=osqp"], "mpc: solver osqp"),
    ("pid", ["actuator.bandwidth_hz=10.0"], "realism"),
    ("pid", ["nonlinear.bump_stops=true"], "nonlinear"),
])
def test_a_run_that_does_not_qualify_says_why(name, overrides, reason):
    config = load_config(None, ["simulation.duration_s=0.05", *overrides])
    result = run_fast_episode(config, name, "step", 0)
    assert result.loop.startswith(f"{LOOP_PYTHON} (") and reason in result.loop, result.loop


def test_a_wrapped_controller_keeps_the_python_loop():
    """A user's recorder around a library controller calls it itself: the compiled law would skip the calls."""
    class Recording:
        def __init__(self, inner):
            self.inner, self.calls = inner, 0

        def reset(self):
            self.inner.reset()

        def __call__(self, observation):
            self.calls += 1
            return self.inner(observation)

    config = load_config(None, ["simulation.duration_s=0.05"])
    recorder = Recording(build_controller(config, "lqr"))
    result = run_fast_episode(config, recorder, "step", 0)
    assert result.loop == f"{LOOP_PYTHON} (Recording: not a controllers.base.Controller)" and recorder.calls == 50


def test_sim_run_writes_the_loop_into_metrics_json(tmp_path):
    from sim import run

    assert run.main(["--ctrl", "pid", "--duration", "0.05", "--out", str(tmp_path / "out")]) == 0
    assert json.loads((tmp_path / "out" / "metrics.json").read_text())["loop"] == LOOP_COMPILED
