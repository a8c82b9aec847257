"""One control period of ``full_mpc`` with the exact QP solver (``controllers.mpc_active_set``), in numba.

``full_mpc``'s QP (``controllers.mpc_coupled``) has a block diagonal Hessian: v~' (2 kron(I_H, Hb)) v~, Hb the
scaled (m, m) block Rd + Bd'P Bd of a period's m forces, not diagonal as the active-set solver wants. With
Hb = L L' (Cholesky) and v~ = kron(I_H, L^-T) y (``whitening``) the cost is y' y: the same QP in y, its
Hessian 2 I, the plan's and the travel's rows times the block diagonal factor (F = ux x0 + uw w + uv~ y,
uv~ = uv kron(I, L^-T), still block lower triangular: F_k depends on y_0 .. y_k), the linear term
kron(I, L^-1) q_v. The optimum in F is the QP's, whatever the variables (tests/test_mpc_coupled_active_set.py:
OSQP's polished optimum on the original QP).

``pack`` lays the transformed QP (``mpc_qp.qp_matrices`` of uv~, tv~ and Hb = I, the slacks first) and the
limits in one float64 vector; ``period`` is ``FullMPC.__call__`` after the state estimate: the bounds, the
solve, the plan's first m forces (or the fallback: the last solved plan shifted, counted), the rate's projection
and the clip per corner, its state (``controllers.mpc_period``'s counts, the last forces, the plan) in one
float64 vector: the same arithmetic in the Python loop and in a compiled episode.
"""

from __future__ import annotations

import numpy as np

from controllers.mpc_active_set import INFEASIBLE, SOLVED, solve_alone
from controllers.mpc_period import (AGE, CONSTRAINED, FAILURES, ITERATIONS_MAX, N_INFEASIBLE, N_ITERATIONS, SOLVES,
                                    row_dot)
from controllers.numba_cache import cached_njit

LAST = 10  # the state vector: mpc_period's counts (its entries 0-7), then the m last forces, then the plan (H m)
BUDGET = 10  # the parameter vector's entry of max_iterations (``pack``)
_HEADER = 16


def whitening(hessian: np.ndarray, horizon: int) -> np.ndarray:
    """kron(I_H, L^-T), L the Cholesky factor of ``hessian`` (the module text's change of variables)."""
    factor = np.linalg.cholesky(np.asarray(hessian, dtype=float))
    return np.kron(np.eye(horizon), np.linalg.inv(factor).T)


def state_for(horizon: int, forces: int) -> np.ndarray:
    """A zeroed state (an episode's start): no plan (zeros), last forces zero."""
    return np.zeros(LAST + forces + horizon * forces)


def pack(ux, uw, uv, tx, tw, matrix_a, diagonal, slack_linear, travel, rate, force_ref_n, travel_ref_m,
         max_iterations, forces: int) -> np.ndarray:
    """The parameter vector of ``period``: the plan's and travel's rows (``uv``, and the A of ``matrix_a``, in
    the transformed variables), OSQP's A, P's diagonal and q's slack part (``qp_matrices``, variables (y, s)),
    ``travel`` (compression, rebound) m, ``rate`` N a period or None, ``forces`` m."""
    hm, k, nx = uv.shape[0], tx.shape[0], ux.shape[1]
    a = np.asarray(matrix_a.toarray(), dtype=float)
    order = np.r_[hm:hm + k, 0:hm]  # slacks first
    if not (np.asarray(slack_linear) > 0).all():  # the solver's start (mpc_active_set's module text)
        raise ArithmeticError("full_mpc: the slacks' linear term must be > 0")
    header = np.zeros(_HEADER)
    header[:14] = (hm // forces, forces, a.shape[0], hm + k, rate is not None, 0.0 if rate is None else rate,
                   travel[0], travel[1], force_ref_n, travel_ref_m, max_iterations, nx, k, 0.0)
    ordered = a[:, order]
    spans = np.zeros((a.shape[0], 2))
    for i, row in enumerate(ordered):
        nonzero = np.flatnonzero(row)
        spans[i] = (nonzero[0], nonzero[-1] + 1) if len(nonzero) else (0, 0)
    parts = [header, np.asarray(diagonal, dtype=float)[order], np.asarray(slack_linear, dtype=float),
             ordered.ravel(), ux.ravel(), uw.ravel(), uv.ravel(), tx.ravel(), tw.ravel(), spans.ravel()]
    return np.ascontiguousarray(np.concatenate([np.asarray(part, dtype=float) for part in parts]))


@cached_njit
def _matrices(gains):  # pragma: no cover - compiled
    """Views of ``pack``'s vector: (D's diagonal, c's slack part, A, spans, ux, uw, uv, tx, tw)."""
    h, m, rows, n, nx, k = int(gains[0]), int(gains[1]), int(gains[2]), int(gains[3]), int(gains[11]), int(gains[12])
    hm = h * m
    o = _HEADER
    d, c_slack = gains[o:o + n], gains[o + n:o + n + k]
    o += n + k
    a = gains[o:o + rows * n].reshape((rows, n))
    o += rows * n
    ux = gains[o:o + hm * nx].reshape((hm, nx))
    o += hm * nx
    uw = gains[o:o + hm * hm].reshape((hm, hm))
    o += hm * hm
    uv = gains[o:o + hm * hm].reshape((hm, hm))
    o += hm * hm
    tx = gains[o:o + k * nx].reshape((k, nx))
    o += k * nx
    tw = gains[o:o + k * hm].reshape((k, hm))
    o += k * hm
    spans = gains[o:o + 2 * rows].reshape((rows, 2))
    return d, c_slack, a, spans, ux, uw, uv, tx, tw


def matrices(gains: np.ndarray) -> dict:
    """``pack``'s vector by name (views): d, c_slack, a, spans, ux, uw, uv, tx, tw (tests)."""
    names = ("d", "c_slack", "a", "spans", "ux", "uw", "uv", "tx", "tw")
    return dict(zip(names, _matrices(gains), strict=True))


@cached_njit
def problem(gains, x0, w, q_moves, last, limit, c, lower, upper, free):  # pragma: no cover - compiled
    """The period's QP (``mpc_active_set``'s module text) into ``c``, ``lower`` and ``upper`` and the plan at
    y = 0 (N, time-major) into ``free``, from state x0, the road rates ``w`` (H m, time-major), ``q_moves``
    (H m: the moves' linear term, transformed), the last forces (m) and the force limit (NaN: none)."""
    h, m, k = int(gains[0]), int(gains[1]), int(gains[12])
    hm = h * m
    rated, rate, compression, rebound = gains[4] != 0.0, gains[5], gains[6], gains[7]
    fref, sref = gains[8], gains[9]
    _, c_slack, _, _, ux, uw, _, tx, tw = _matrices(gains)
    bound = np.inf if np.isnan(limit) else limit
    road = False  # a level road adds exact zeros: skipped (the same in both loops)
    for i in range(hm):
        road = road or w[i] != 0.0
    for j in range(k):
        c[j] = c_slack[j]
    for i in range(hm):
        c[k + i] = q_moves[i]
        free[i] = row_dot(ux, i, x0) + row_dot(uw, i, w) if road else row_dot(ux, i, x0)
        lower[i], upper[i] = (-bound - free[i]) / fref, (bound - free[i]) / fref
    row = hm
    if rated:
        for i in range(hm):
            step = free[i] - (last[i] if i < m else free[i - m])
            lower[row + i], upper[row + i] = (-rate - step) / fref, (rate - step) / fref
        row += hm
    for j in range(k):
        travel = row_dot(tx, j, x0) + row_dot(tw, j, w) if road else row_dot(tx, j, x0)
        lower[row + j], upper[row + j] = (-compression - travel) / sref, np.inf
        lower[row + k + j], upper[row + k + j] = -np.inf, (rebound - travel) / sref
        lower[row + 2 * k + j], upper[row + 2 * k + j] = 0.0, np.inf


@cached_njit
def solve_plan(gains, x0, w, q_moves, last, limit, plan):  # pragma: no cover - compiled
    """The optimal force plan (N, H m time-major) into ``plan`` (``problem``'s arguments); (status, iterations,
    whether the unconstrained optimum broke a bound)."""
    h, m, rows, n, k = int(gains[0]), int(gains[1]), int(gains[2]), int(gains[3]), int(gains[12])
    d, _, a, spans, _, _, uv, _, _ = _matrices(gains)
    z, c, lower, upper = np.empty(n), np.empty(n), np.empty(rows), np.empty(rows)
    problem(gains, x0, w, q_moves, last, limit, c, lower, upper, plan)
    status, iterations, broke = solve_alone(d, c, a, spans, lower, upper, k, int(gains[BUDGET]), z)
    if status == SOLVED:
        for i in range(h * m):  # uv~ is block lower triangular (module text): its exact zeros skipped
            total = 0.0
            for j in range((i // m + 1) * m):
                total += uv[i, j] * z[k + j]
            plan[i] += total
    return status, iterations, broke


@cached_njit
def period(gains, state, x0, w, q_moves, limit, force):  # pragma: no cover - compiled
    """``FullMPC.__call__``'s forces (m) into ``force`` from the state estimate x0 (module text), ``state``
    advanced; NaN limit: none."""
    h, m = int(gains[0]), int(gains[1])
    plan = np.empty(h * m)
    last = state[LAST:LAST + m].copy()
    status, iterations, broke = solve_plan(gains, x0, w, q_moves, last, limit, plan)
    state[SOLVES] += 1.0
    state[CONSTRAINED] += 1.0 if broke else 0.0
    state[ITERATIONS_MAX] = max(state[ITERATIONS_MAX], float(iterations))
    stored = state[LAST + m:]
    if status == SOLVED:
        for i in range(h * m):
            stored[i] = plan[i]
        state[AGE] = 0.0
        first = 0
    else:  # the last solved plan, shifted (its last forces held)
        state[FAILURES] += 1.0
        state[N_INFEASIBLE if status == INFEASIBLE else N_ITERATIONS] += 1.0
        state[AGE] += 1.0
        first = min(int(state[AGE]), h - 1) * m
    for c in range(m):
        value = stored[first + c]
        if gains[4] != 0.0:  # onto the rate's interval around the last force (which met the limit), then clipped
            value = min(max(value, last[c] - gains[5]), last[c] + gains[5])
        if value < -limit:
            value = -limit
        if value > limit:
            value = limit
        force[c] = value
        state[LAST + c] = value
