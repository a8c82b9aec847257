"""``full_mpc`` (``controllers.mpc_coupled``, its exact active-set solver) as the compiled episode runs it.

The law is the controller's own two numba functions, the very ones ``FullMPC.__call__`` calls: the state
estimate (``controllers.mpc_coupled_estimate.estimate``: full_lqr's tyre estimators and q = position_map @
(d, t_hat[, phi]) summed in index order) and the period (``controllers.mpc_period.period``: the QP,
the fallback, the rate and the clip), so the compiled episode gives the Python loop's forces, counts and
metrics bit for bit. Without a road-preview sensor (the compiled episode has none) the road ahead is level:
w = 0, as ``FullMPC.__call__`` passes it then. The half and full bus's controller reads the body's rates (and
phi with ``roll_angle: gyro``) from the body observations; the quarter bus's (behind
``controllers.one_station``) its heave rate from the station's body velocity. A column of ``memory`` per
copy: the period state, then the estimator's. Only ``solver: active_set`` (the default) is here; ``solver:
osqp`` keeps the Python loop.
"""

from __future__ import annotations

import numpy as np

from controllers import mpc_coupled_estimate, mpc_period
from controllers.numba_cache import cached_njit

_HEADER = 8  # len(period gains), len(estimator), body rates, phi's body row (-1: none), the rates' body rows (3)


def _coupled(controller):
    """The ``FullMPC`` of ``controller`` (itself, or behind the quarter bus's ``OneStation``), or None."""
    from controllers.mpc_coupled import FullMPC
    from controllers.one_station import OneStation

    if isinstance(controller, OneStation):
        kind = type(controller)
        if kind.__call__ is not OneStation.__call__ or kind.reset is not OneStation.reset:
            return None
        controller = controller.coupled
    return controller if isinstance(controller, FullMPC) else None


def parameters_and_reason(controller) -> tuple[np.ndarray | None, str]:
    """(the parameter vector, "law full_mpc ...") of a ``full_mpc`` in its library form with the active-set
    solver; (None, why) for another full_mpc; (None, "") for any other controller."""
    from controllers.base import Controller
    from controllers.coupled_base import BODY_RATES
    from controllers.mpc_coupled import FullMPC
    from sim.suite.layout import body_observation_names

    coupled = _coupled(controller)
    if coupled is None:
        return None, ""
    kind = type(coupled)
    if any(getattr(kind, key) is not getattr(FullMPC, key) for key in ("__call__", "reset", "plan")) or \
            kind.clip is not Controller.clip:
        return None, f"{kind.__name__}: its own __call__, reset, plan or clip"
    if coupled.params.solver != "active_set":
        return None, f"full_mpc: solver {coupled.params.solver} (the compiled law is the active-set solver's)"
    if coupled.body_dofs == ("heave",):  # the quarter bus: Z' is the station's body velocity (observed row 3)
        rows, roll = [3], -1
    else:
        names = body_observation_names("full_bus" if coupled.full else "half_bus")
        rows = [names.index(BODY_RATES[dof]) for dof in coupled.body_dofs]
        roll = names.index("roll") if coupled.roll_from_gyro else -1
    header = np.full(_HEADER, -1.0)
    header[:4] = (len(coupled.gains), len(coupled.estimator), len(rows), roll)
    header[4:4 + len(rows)] = rows
    return np.concatenate([header, coupled.gains, coupled.estimator]), \
        "law full_mpc (the active-set QP, controllers.mpc_period)"


def memory_for(parameters: np.ndarray, copies: int) -> np.ndarray:
    """A column per copy: the zeroed period state, then the zeroed estimator state."""
    gains = parameters[_HEADER:_HEADER + int(parameters[0])]
    h, m = int(gains[0]), int(gains[1])
    column = np.concatenate([mpc_period.state_for(h, m, estimator=False), mpc_coupled_estimate.state_for(m)])
    return np.repeat(column[:, None], copies, axis=1)


def body_rows(parameters: np.ndarray, station_law: bool) -> np.ndarray:
    """The body observations' rows the law reads (none for the quarter bus's, which reads the station's)."""
    if station_law:
        return np.zeros(0, dtype=np.int64)
    rows = [int(r) for r in parameters[4:4 + int(parameters[2])]]
    return np.unique(np.array(rows + ([int(parameters[3])] if parameters[3] >= 0 else []), dtype=np.int64))


def hand_back(controller, column: np.ndarray) -> None:
    """The controller (a ``FullMPC``, or the quarter bus's ``OneStation``) as the Python loop leaves it, from
    its column of ``memory``: its period state (counts, last forces, plan) and its estimators."""
    coupled = _coupled(controller)
    size = len(coupled.period_state)
    m = len(coupled.corners)
    coupled.period_state = np.array(column[:size], dtype=float)
    coupled.estimator_state = state = np.array(column[size:], dtype=float)
    last = mpc_period.LAST
    coupled._force = coupled.period_state[last:last + m].copy()  # noqa: SLF001 - the controller's own state
    if state[0] != 0.0:  # one call made: as FullMPC.__call__ leaves them
        coupled._tyre_force, coupled.tyre_deflection_estimate = state[1:1 + m].copy(), state[1 + m:].copy()  # noqa: SLF001
    coupled.sync_counts()


@cached_njit
def step(parameters, memory, limit, observed, body, force):  # pragma: no cover - compiled
    """Each copy's corner forces into ``force`` (copy i's corner c at i m + c; module text): ``observed`` the
    station observations, a column per corner of every copy; ``body`` the body's, a column per copy (the
    quarter bus: ``observed`` again, its row 3 the heave rate)."""
    ng, ne, nb, roll_row = int(parameters[0]), int(parameters[1]), int(parameters[2]), int(parameters[3])
    gains = parameters[_HEADER:_HEADER + ng]
    estimator = parameters[_HEADER + ng:_HEADER + ng + ne]
    h, m, n = int(gains[0]), int(gains[1]), int(estimator[1])
    size = mpc_period.LAST + m + h * m
    level = np.zeros(h * m)  # w and the moves' term: no scan
    x0 = np.empty(n + nb + m)
    rates = np.empty(nb)
    out = np.empty(m)
    for i in range(force.shape[0] // m):
        column = memory[:, i]
        state = column[:size]
        for j in range(nb):
            rates[j] = body[int(parameters[4 + j]), i]
        roll = body[roll_row, i] if roll_row >= 0 else 0.0
        first = i * m
        mpc_coupled_estimate.estimate(estimator, column[size:], state[mpc_period.LAST:mpc_period.LAST + m],
                                      observed[0, first:first + m], observed[1, first:first + m],
                                      observed[4, first:first + m], observed[5, first:first + m], rates, roll, x0)
        mpc_period.period(gains, state, x0, level, level, limit, out)
        for c in range(m):
            force[first + c] = out[c]
