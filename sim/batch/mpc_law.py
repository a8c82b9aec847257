"""``mpc`` (``controllers.mpc``, its exact active-set solver) as the compiled episode runs it.

The law is ``controllers.mpc_period.period``, the very function ``MPC.__call__`` calls, after ``lqr``'s
state estimate (``LQR._estimate_floats``: the tyre force m1 Y1'' + m2 Y2'', the x3 estimator's step,
``controllers.lqr.tyre_deflection_step``) written with the same IEEE operations in the same order, so the
compiled episode gives the Python loop's forces, counts and metrics bit for bit. Without a road-preview
sensor (the compiled episode has none) the road ahead is level: w = 0, no term beyond the horizon, as
``MPC.__call__`` passes them then. A column of ``memory`` per station: ``controllers.mpc_period``'s state.
Only ``solver: active_set`` (the default) is here; ``solver: osqp`` keeps the Python loop.
"""

from __future__ import annotations

import numpy as np

from controllers import mpc_period
from controllers.numba_cache import cached_njit


def parameters_and_reason(controller) -> tuple[np.ndarray | None, str]:
    """(the parameter vector, "law mpc") of an ``mpc`` in its library form with the active-set solver; (None,
    why) for another mpc; (None, "") for any other controller."""
    from controllers.lqr import LQR
    from controllers.mpc import MPC

    if not isinstance(controller, MPC):
        return None, ""
    kind = type(controller)
    if any(getattr(kind, key) is not getattr(MPC, key) for key in ("__call__", "reset", "_road_rates", "_road_terms",
                                                                     "_beyond_term")) or \
            kind.state_estimate is not LQR.state_estimate or kind._estimate_floats is not LQR._estimate_floats:  # noqa: SLF001
        return None, f"{kind.__name__}: its own __call__, reset, road terms or state estimate"
    if controller.params.solver != "active_set":
        return None, f"mpc: solver {controller.params.solver} (the compiled law is the active-set solver's)"
    return controller.gains, "law mpc (the active-set QP, controllers.mpc_period)"


def memory_for(gains: np.ndarray, stations: int) -> np.ndarray:
    """A column of ``controllers.mpc_period``'s zeroed state per station."""
    return np.repeat(mpc_period.state_for(int(gains[0]))[:, None], stations, axis=1)


def hand_back(controller, column: np.ndarray) -> None:
    """The controller as the Python loop leaves it, from its column of ``memory``: its period state, last force
    and x3 estimator."""
    state = np.array(column, dtype=float)
    controller._force = float(state[mpc_period.LAST])  # noqa: SLF001 - the controller's own state
    if state[mpc_period.TYRE_FORCE] == state[mpc_period.TYRE_FORCE]:  # one call made (not NaN)
        controller._tyre_force = float(state[mpc_period.TYRE_FORCE])  # noqa: SLF001 - as _estimate_floats keeps it
        controller.tyre_deflection_estimate = float(state[mpc_period.TYRE_ESTIMATE])
    # the estimator is the controller's own attributes in the Python loop: its entries as they are left there
    state[mpc_period.TYRE_FORCE], state[mpc_period.TYRE_ESTIMATE] = np.nan, 0.0
    controller.period_state = state


@cached_njit
def step(gains, memory, limit, observed, force):  # pragma: no cover - compiled
    """Each station's force into ``force`` (module text); its state in its column of ``memory``."""
    h = int(gains[0])
    e = mpc_period.ESTIMATOR  # the parameter vector's (m1, m2, k2, decay): mpc_period.pack
    m1, m2, k2, decay = gains[e], gains[e + 1], gains[e + 2], gains[e + 3]
    level = np.zeros(h)  # w and the term beyond the horizon: no scan
    x0, out = np.empty(4), np.empty(1)
    for i in range(force.shape[0]):
        state = memory[:, i]
        tyre_force = m1 * observed[2, i] + m2 * observed[4, i]
        previous = state[mpc_period.TYRE_FORCE]
        if np.isnan(previous):
            estimate = -tyre_force / k2
        else:
            mean_force = 0.5 * (previous + tyre_force)
            estimate = decay * state[mpc_period.TYRE_ESTIMATE] - (1.0 - decay) * mean_force / k2
        state[mpc_period.TYRE_FORCE], state[mpc_period.TYRE_ESTIMATE] = tyre_force, estimate
        x0[0], x0[1], x0[2], x0[3] = observed[0, i], observed[3, i], estimate, observed[5, i]
        mpc_period.period(gains, state, x0, level, level, limit, out)
        force[i] = out[0]
