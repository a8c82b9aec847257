"""sim.batch.compiled_episode with mpc (sim.batch.mpc_law): the compiled episode is the Python lean loop bit for
bit (trace, metrics, message), with no limit active, with the force limit binding and with solves failing (the
fallback), on the quarter bus and on the full bus's one mpc per corner; the controllers are handed back as the
Python loop leaves them (their counts, last plan and estimate)."""

import numpy as np
import pytest

from sim.config import load_config
from sim.suite.episode import build_bus_controller, build_controller
from sim.suite.fast_episode import LOOP_COMPILED, LOOP_PYTHON, run_fast_episode

_CASES = [("quarter_bus", "bump", []), ("quarter_bus", "bump", ["actuator.force_limit_n=1500"]),
          ("quarter_bus", "bump", ["actuator.force_limit_n=1500", "controllers.mpc.max_iterations=2"]),
          ("full_bus", "pothole", []), ("full_bus", "pothole", ["actuator.force_limit_n=1500"])]


def _pair(vehicle, road, overrides):
    config = load_config(None, ["simulation.duration_s=0.5", f"run.vehicle={vehicle}", *overrides])
    runs = []
    for compiled in (True, False):
        controller = (build_controller(config, "mpc") if vehicle == "quarter_bus"
                      else build_bus_controller(config, "mpc", vehicle))
        runs.append((run_fast_episode(config, controller, road, 1, vehicle=vehicle, compiled=compiled), controller))
    return runs


def _stations(controller):
    return getattr(controller, "controllers", [controller])


@pytest.mark.parametrize("vehicle, road, overrides", _CASES, ids=[f"{c[0]}-{len(c[2])}" for c in _CASES])
def test_the_compiled_mpc_episode_is_the_lean_loop_bit_for_bit(vehicle, road, overrides):
    (fast, fast_controller), (slow, slow_controller) = _pair(vehicle, road, overrides)
    assert fast.status == slow.status == "ok" and (fast.loop, slow.loop) == (LOOP_COMPILED, LOOP_PYTHON)
    assert fast.trace.to_array().tobytes() == slow.trace.to_array().tobytes()
    assert fast.metrics == slow.metrics and fast.message == slow.message
    if overrides:  # the limit binds (and, with the budget of 2, solves fail: the fallback ran)
        assert fast.metrics["mpc_constrained_periods"] > 0
        assert (fast.metrics["mpc_failed_solves"] > 0) == ("controllers.mpc.max_iterations=2" in overrides)
    for a, b in zip(_stations(fast_controller), _stations(slow_controller), strict=True):
        np.testing.assert_array_equal(a.period_state, b.period_state)
        assert (a._force, a._tyre_force, a.tyre_deflection_estimate) == \
            (b._force, b._tyre_force, b.tyre_deflection_estimate)  # noqa: SLF001 - what the next call reads


def test_corner_mpcs_of_different_laws_keep_the_python_loop():
    """The bus's corners run as one compiled law only when their designs are one (here one corner's differs)."""
    config = load_config(None, ["simulation.duration_s=0.3", "run.vehicle=full_bus"])
    controller = build_bus_controller(config, "mpc", "full_bus")
    controller.controllers[1] = build_controller(load_config(None, ["controllers.mpc.horizon=10"]), "mpc")
    result = run_fast_episode(config, controller, "pothole", 0, vehicle="full_bus")
    assert result.loop == f"{LOOP_PYTHON} (mpc: one controller per corner (not vectorised))", result.loop
