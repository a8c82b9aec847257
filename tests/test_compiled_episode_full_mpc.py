"""sim.batch.compiled_episode with full_mpc (sim.batch.full_mpc_law): the compiled episode is the Python lean loop
bit for bit (trace, metrics, message), with no limit active, with the force limit binding and with solves failing
(the fallback), on the quarter, half and full bus (and phi from the gyro); the controller is handed back as the
Python loop leaves it (its counts, last plan, last forces and estimators)."""

import numpy as np
import pytest

from sim.config import load_config
from sim.suite.episode import build_bus_controller, build_controller
from sim.suite.fast_episode import LOOP_COMPILED, LOOP_PYTHON, run_fast_episode

_LIMIT = "actuator.force_limit_n=1500"
_FAIL = "controllers.full_mpc.max_iterations=2"
_CASES = [("quarter_bus", "bump", []), ("quarter_bus", "bump", [_LIMIT, _FAIL]),
          ("half_bus", "pothole", [_LIMIT]), ("full_bus", "pothole", []), ("full_bus", "pothole", [_LIMIT, _FAIL]),
          ("full_bus", "pothole", ["controllers.full_mpc.roll_angle=gyro"])]


def _pair(vehicle, road, overrides):
    config = load_config(None, ["simulation.duration_s=0.5", f"run.vehicle={vehicle}", *overrides])
    runs = []
    for compiled in (True, False):
        controller = (build_controller(config, "full_mpc") if vehicle == "quarter_bus"
                      else build_bus_controller(config, "full_mpc", vehicle))
        runs.append((run_fast_episode(config, controller, road, 1, vehicle=vehicle, compiled=compiled), controller))
    return runs


@pytest.mark.parametrize("vehicle, road, overrides", _CASES, ids=[f"{c[0]}-{'-'.join(c[2]) or 'none'}" for c in _CASES])
def test_the_compiled_full_mpc_episode_is_the_lean_loop_bit_for_bit(vehicle, road, overrides):
    (fast, fast_controller), (slow, slow_controller) = _pair(vehicle, road, overrides)
    assert fast.status == slow.status == "ok" and (fast.loop, slow.loop) == (LOOP_COMPILED, LOOP_PYTHON), fast.loop
    assert fast.trace.to_array().tobytes() == slow.trace.to_array().tobytes()
    assert fast.metrics == slow.metrics and fast.message == slow.message
    if _LIMIT in overrides:  # the limit binds (and, with the budget of 2, solves fail: the fallback ran)
        assert fast.metrics["mpc_constrained_periods"] > 0
        assert (fast.metrics["mpc_failed_solves"] > 0) == (_FAIL in overrides)
    a, b = (getattr(c, "coupled", c) for c in (fast_controller, slow_controller))
    for key in ("period_state", "estimator_state", "_force", "_tyre_force", "tyre_deflection_estimate"):
        assert getattr(a, key).tobytes() == getattr(b, key).tobytes(), key
    assert (a.solves, a.failures, a.constrained) == (b.solves, b.failures, b.constrained)


def test_full_mpc_with_osqp_keeps_the_python_loop():
    config = load_config(None, ["simulation.duration_s=0.3", "run.vehicle=full_bus", "controllers.full_mpc.solver=osqp"])
    result = run_fast_episode(config, build_bus_controller(config, "full_mpc", "full_bus"), "pothole", 0,
                              vehicle="full_bus")
    assert result.loop.startswith(LOOP_PYTHON) and "solver osqp" in result.loop, result.loop
