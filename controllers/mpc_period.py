"""One control period of ``mpc`` with its exact QP solver (``controllers.mpc_active_set``), in numba.

``pack`` lays the controller's condensed QP (``controllers.mpc_qp``, the variables reordered slacks first) and
its limits in one float64 vector; ``period`` is ``MPC.__call__`` after the state estimate: q, the bounds, the
solve, the plan's first force (or the fallback: the last solved plan shifted, counted), the rate's projection
and the clip, its state (``STATE`` and the plan) in one float64 vector. ``MPC.__call__`` and the compiled
episode's law (``sim.batch.mpc_law``) both call ``period``: the same bits in both loops.
"""

from __future__ import annotations

import numpy as np

from controllers.mpc_active_set import INFEASIBLE, SOLVED, solve_alone
from controllers.numba_cache import cached_njit

# The state vector: these entries, then the last solved plan (H forces, N).
LAST_FORCE, AGE, SOLVES, FAILURES, ITERATIONS_MAX, CONSTRAINED, N_INFEASIBLE, N_ITERATIONS = range(8)
TYRE_FORCE, TYRE_ESTIMATE = 8, 9  # the estimator's (sim.batch.mpc_law; NaN tyre force: no call yet)
PLAN = 10
BUDGET = 10  # the parameter vector's entry of max_iterations (``pack``)
_HEADER = 16


def state_for(horizon: int) -> np.ndarray:
    """A zeroed state (an episode's start): no plan (zeros), no estimator call yet."""
    state = np.zeros(PLAN + horizon)
    state[TYRE_FORCE] = np.nan
    return state


def pack(qp, matrix_a, diagonal, slack_linear, travel, rate, force_ref_n, travel_ref_m, max_iterations,
         estimator=(np.nan, np.nan, np.nan, np.nan)) -> np.ndarray:
    """The parameter vector of ``period``: ``qp`` a ``Condensed``, ``matrix_a`` / ``diagonal`` / ``slack_linear``
    OSQP's A, P's diagonal and q's slack part (``qp_matrices``, variables (v, s)), ``travel`` (compression,
    rebound) m, ``rate`` N a period or None, ``estimator`` (m1, m2, k2, decay) of the compiled law's estimate."""
    h, m = qp.horizon, len(qp.points)
    a = np.asarray(matrix_a.toarray(), dtype=float)
    order = np.r_[h:h + m, 0:h]  # slacks first
    header = np.zeros(_HEADER)
    header[:15] = (h, m, a.shape[0], h + m, rate is not None, 0.0 if rate is None else rate, travel[0], travel[1],
                   force_ref_n, travel_ref_m, max_iterations, *estimator)
    parts = [header, np.asarray(diagonal, dtype=float)[order], np.asarray(slack_linear, dtype=float),
             a[:, order].ravel(), qp.ux.ravel(), qp.uw.ravel(), qp.uv.ravel(), qp.tx.ravel(), qp.tw.ravel(),
             qp.qx.ravel(), qp.qw.ravel(), _spans(a[:, order]).ravel()]
    if not (np.asarray(slack_linear) > 0).all():  # the solver's start (mpc_active_set's module text)
        raise ArithmeticError("mpc: the slacks' linear term must be > 0")
    return np.ascontiguousarray(np.concatenate(parts))


def _spans(a: np.ndarray) -> np.ndarray:
    """Each row's first and one-past-last nonzero column (``mpc_active_set.solve`` skips the exact zeros)."""
    spans = np.zeros((a.shape[0], 2))
    for i, row in enumerate(a):
        nonzero = np.flatnonzero(row)
        spans[i] = (nonzero[0], nonzero[-1] + 1) if len(nonzero) else (0, 0)
    return spans


@cached_njit
def row_dot(matrix, row, x):  # pragma: no cover - compiled
    """matrix[row] . x, summed in index order (both period modules' matrix-vector rows)."""
    total = 0.0
    for j in range(x.shape[0]):
        total += matrix[row, j] * x[j]
    return total


@cached_njit
def _matrices(gains):  # pragma: no cover - compiled
    """Views of ``pack``'s vector: (D's diagonal, c's slack part, A, spans, ux, uw, uv, tx, tw, qx, qw)."""
    h, m, rows, n = int(gains[0]), int(gains[1]), int(gains[2]), int(gains[3])
    o = _HEADER
    d, c_slack = gains[o:o + n], gains[o + n:o + n + m]
    o += n + m
    a = gains[o:o + rows * n].reshape((rows, n))
    o += rows * n
    ux = gains[o:o + 4 * h].reshape((h, 4))
    uw = gains[o + 4 * h:o + 4 * h + h * h].reshape((h, h))
    uv = gains[o + 4 * h + h * h:o + 4 * h + 2 * h * h].reshape((h, h))
    o += 4 * h + 2 * h * h
    tx = gains[o:o + 4 * m].reshape((m, 4))
    tw = gains[o + 4 * m:o + 4 * m + m * h].reshape((m, h))
    o += 4 * m + m * h
    qx = gains[o:o + 4 * h].reshape((h, 4))
    qw = gains[o + 4 * h:o + 4 * h + h * h].reshape((h, h))
    o += 4 * h + h * h
    spans = gains[o:o + 2 * rows].reshape((rows, 2))
    return d, c_slack, a, spans, ux, uw, uv, tx, tw, qx, qw


@cached_njit
def problem(gains, x0, w, q_extra, last_force, limit, c, lower, upper, free):  # pragma: no cover - compiled
    """The period's QP (``mpc_active_set``'s module text) into ``c``, ``lower`` and ``upper`` and the plan at
    v = 0 (N) into ``free``, from state x0, the road rates ``w`` (H), ``q_extra`` (H, the linear term of the
    road beyond the horizon), the last force and the force limit (NaN: none)."""
    h, m = int(gains[0]), int(gains[1])
    rated, rate, compression, rebound = gains[4] != 0.0, gains[5], gains[6], gains[7]
    fref, sref = gains[8], gains[9]
    _, c_slack, _, _, ux, uw, _, tx, tw, qx, qw = _matrices(gains)
    bound = np.inf if np.isnan(limit) else limit
    road = False  # a level road (w = 0, nothing beyond) adds exact zeros: skipped (the same in both loops)
    for k in range(h):
        road = road or w[k] != 0.0 or q_extra[k] != 0.0
    for j in range(m):
        c[j] = c_slack[j]
    for k in range(h):
        free[k] = row_dot(ux, k, x0)
        c[m + k] = row_dot(qx, k, x0)
        if road:
            free[k] += row_dot(uw, k, w)
            c[m + k] += row_dot(qw, k, w) + q_extra[k]
        lower[k], upper[k] = (-bound - free[k]) / fref, (bound - free[k]) / fref
    row = h
    if rated:
        for k in range(h):
            step = free[k] - (last_force if k == 0 else free[k - 1])
            lower[row + k], upper[row + k] = (-rate - step) / fref, (rate - step) / fref
        row += h
    for j in range(m):
        travel = row_dot(tx, j, x0) + row_dot(tw, j, w) if road else row_dot(tx, j, x0)
        lower[row + j], upper[row + j] = (-compression - travel) / sref, np.inf
        lower[row + m + j], upper[row + m + j] = -np.inf, (rebound - travel) / sref
        lower[row + 2 * m + j], upper[row + 2 * m + j] = 0.0, np.inf


@cached_njit
def solve_plan(gains, x0, w, q_extra, last_force, limit, plan):  # pragma: no cover - compiled
    """The optimal force plan (N) into ``plan`` (``problem``'s arguments); (status, iterations, whether the
    unconstrained optimum broke a bound)."""
    h, m, rows, n = int(gains[0]), int(gains[1]), int(gains[2]), int(gains[3])
    d, _, a, spans, _, _, uv, _, _, _, _ = _matrices(gains)
    z, c, lower, upper = np.empty(n), np.empty(n), np.empty(rows), np.empty(rows)
    problem(gains, x0, w, q_extra, last_force, limit, c, lower, upper, plan)
    status, iterations, broke = solve_alone(d, c, a, spans, lower, upper, m, int(gains[BUDGET]), z)
    if status == SOLVED:
        for k in range(h):  # uv is lower triangular (F_k depends on v_0 .. v_k): its exact zeros skipped
            total = 0.0
            for j in range(k + 1):
                total += uv[k, j] * z[m + j]
            plan[k] += total
    return status, iterations, broke


def matrices(gains: np.ndarray) -> dict:
    """``pack``'s vector by name (views): d, c_slack, a, spans, ux, uw, uv, tx, tw, qx, qw (tests)."""
    names = ("d", "c_slack", "a", "spans", "ux", "uw", "uv", "tx", "tw", "qx", "qw")
    return dict(zip(names, _matrices(gains), strict=True))


@cached_njit
def period(gains, state, x0, w, q_extra, limit):  # pragma: no cover - compiled
    """``MPC.__call__``'s force from the state estimate x0 (module text), ``state`` advanced; NaN limit: none."""
    h = int(gains[0])
    plan = np.empty(h)
    last = state[LAST_FORCE]
    status, iterations, broke = solve_plan(gains, x0, w, q_extra, last, limit, plan)
    state[SOLVES] += 1.0
    state[CONSTRAINED] += 1.0 if broke else 0.0
    state[ITERATIONS_MAX] = max(state[ITERATIONS_MAX], float(iterations))
    if status == SOLVED:
        for k in range(h):
            state[PLAN + k] = plan[k]
        state[AGE] = 0.0
        force = plan[0]
    else:  # the last solved plan, shifted (its last force held)
        state[FAILURES] += 1.0
        state[N_INFEASIBLE if status == INFEASIBLE else N_ITERATIONS] += 1.0
        state[AGE] += 1.0
        force = state[PLAN + min(int(state[AGE]), h - 1)]
    if gains[4] != 0.0:  # onto the rate's interval around the last force (which met the limit), then clipped
        force = min(max(force, last - gains[5]), last + gains[5])
    if force < -limit:
        force = -limit
    if force > limit:
        force = limit
    state[LAST_FORCE] = force
    return force
