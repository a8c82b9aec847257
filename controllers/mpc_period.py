"""One control period of ``mpc`` and ``full_mpc`` with the exact QP solver (``controllers.mpc_active_set``), in numba.

One implementation for both: ``mpc`` is the case of m = 1 force a period (its state x0 the quarter bus's four
entries), ``full_mpc`` that of m corners (time-major: the plan's entry k m + c is corner c's force at step k).
``pack`` lays the condensed QP (the variables reordered slacks first) and its limits in one float64 vector;
``period`` is ``MPC.__call__`` and ``FullMPC.__call__`` after the state estimate: the bounds, the solve, the
plan's first m forces (or the fallback: the last solved plan shifted, counted), the rate's projection and the
clip per force, its state (the counts, the last forces, the plan) in one float64 vector. The controllers and
the compiled episodes' laws (``sim.batch.mpc_law``, ``sim.batch.full_mpc_law``) all call ``period``: the same
bits in both loops.

The QP's moves' linear term: ``mpc``'s is qx x0 + qw w + q_extra (its rows ``state_terms`` of ``pack``, the road
beyond the horizon q_extra); ``full_mpc``'s is zero but for the road's, passed whole as ``q``. mpc's Hessian is
diagonal (2 I); full_mpc's is block diagonal, 2 kron(I_H, Hb), Hb the scaled (m, m) block Rd + Bd'P Bd of a period's
m forces, not diagonal as the active-set solver wants: with Hb = L L' (Cholesky) and v~ = kron(I_H, L^-T) y
(``whitening``) the cost is y' y, the same QP in y, its Hessian 2 I, the plan's and the travel's rows times the
block diagonal factor (F = ux x0 + uw w + uv~ y, uv~ = uv kron(I, L^-T), still block lower triangular: F_k depends
on y_0 .. y_k), the linear term kron(I, L^-1) q_v. The optimum in F is the QP's, whatever the variables
(tests/test_mpc_coupled_active_set.py: OSQP's polished optimum on the original QP).
"""

from __future__ import annotations

import numpy as np

from controllers.mpc_active_set import INFEASIBLE, SOLVED, solve_alone
from controllers.numba_cache import cached_njit

# The state vector: these entries, then the m last forces (from LAST), then the last solved plan (H m forces, N).
AGE, SOLVES, FAILURES, ITERATIONS_MAX, CONSTRAINED, N_INFEASIBLE, N_ITERATIONS = range(7)
TYRE_FORCE, TYRE_ESTIMATE = 7, 8  # mpc's estimator (sim.batch.mpc_law; NaN tyre force: no call yet)
LAST = 9
# The parameter vector: a header (h, m, rows, n, rated, rate, travels, references, BUDGET: max_iterations, nx,
# the travel points k, whether qx and qw are there, ESTIMATOR: mpc's (m1, m2, k2, decay)), then ``_matrices``.
BUDGET, ESTIMATOR = 10, 14
_HEADER = 18


def whitening(hessian: np.ndarray, horizon: int) -> np.ndarray:
    """kron(I_H, L^-T), L the Cholesky factor of ``hessian`` (the module text's change of variables)."""
    factor = np.linalg.cholesky(np.asarray(hessian, dtype=float))
    return np.kron(np.eye(horizon), np.linalg.inv(factor).T)


def state_for(horizon: int, forces: int = 1, estimator: bool = True) -> np.ndarray:
    """A zeroed state (an episode's start): no plan (zeros), last forces zero; with ``estimator`` (mpc's
    compiled law) no estimator call yet (a NaN tyre force), else (full_mpc, which estimates apart) zeros only,
    so that two fresh states compare equal."""
    state = np.zeros(LAST + forces + horizon * forces)
    if estimator:
        state[TYRE_FORCE] = np.nan
    return state


def pack(ux, uw, uv, tx, tw, matrix_a, diagonal, slack_linear, travel, rate, force_ref_n, travel_ref_m,
         max_iterations, forces: int = 1, state_terms=None, estimator=(0.0, 0.0, 0.0, 0.0)) -> np.ndarray:
    """The parameter vector of ``period``: the plan's and travel's rows (``uv``, and the A of ``matrix_a``, in
    the solver's variables), OSQP's A, P's diagonal and q's slack part (``qp_matrices``, variables (v or y, s)),
    ``travel`` (compression, rebound) m, ``rate`` N a period or None, ``forces`` m, ``state_terms`` (qx, qw) of
    the moves' linear term or None (module text), ``estimator`` (m1, m2, k2, decay) of mpc's compiled law
    (zeros: none, full_mpc's)."""
    hm, k, nx = uv.shape[0], tx.shape[0], ux.shape[1]
    a = np.asarray(matrix_a.toarray(), dtype=float)
    order = np.r_[hm:hm + k, 0:hm]  # slacks first
    if not (np.asarray(slack_linear) > 0).all():  # the solver's start (mpc_active_set's module text)
        raise ArithmeticError("mpc, full_mpc: the slacks' linear term must be > 0")
    header = np.array((hm // forces, forces, a.shape[0], hm + k, rate is not None, 0.0 if rate is None else rate,
                       travel[0], travel[1], force_ref_n, travel_ref_m, max_iterations, nx, k,
                       state_terms is not None, *estimator), dtype=float)  # _HEADER entries
    ordered = a[:, order]
    spans = np.zeros((a.shape[0], 2))  # each row's first and one-past-last nonzero column (the solver skips zeros)
    for i, row in enumerate(ordered):
        nonzero = np.flatnonzero(row)
        spans[i] = (nonzero[0], nonzero[-1] + 1) if len(nonzero) else (0, 0)
    parts = [header, np.asarray(diagonal, dtype=float)[order], np.asarray(slack_linear, dtype=float),
             ordered.ravel(), ux.ravel(), uw.ravel(), uv.ravel(), tx.ravel(), tw.ravel(), spans.ravel(),
             *(() if state_terms is None else (term.ravel() for term in state_terms))]
    return np.ascontiguousarray(np.concatenate([np.asarray(part, dtype=float) for part in parts]))


@cached_njit
def row_dot(matrix, row, x):  # pragma: no cover - compiled
    """matrix[row] . x, summed in index order (the period's matrix-vector rows)."""
    total = 0.0
    for j in range(x.shape[0]):
        total += matrix[row, j] * x[j]
    return total


@cached_njit
def _matrices(gains):  # pragma: no cover - compiled
    """Views of ``pack``'s vector: (D's diagonal, c's slack part, A, spans, ux, uw, uv, tx, tw, qx, qw)."""
    h, m, rows, n, nx, k = int(gains[0]), int(gains[1]), int(gains[2]), int(gains[3]), int(gains[11]), int(gains[12])
    hm = h * m
    stated = hm if gains[13] != 0.0 else 0  # qx's and qw's rows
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
    o += 2 * rows
    qx = gains[o:o + stated * nx].reshape((stated, nx))
    o += stated * nx
    qw = gains[o:o + stated * hm].reshape((stated, hm))
    return d, c_slack, a, spans, ux, uw, uv, tx, tw, qx, qw


def matrices(gains: np.ndarray) -> dict:
    """``pack``'s vector by name (views): d, c_slack, a, spans, ux, uw, uv, tx, tw, qx, qw (tests)."""
    names = ("d", "c_slack", "a", "spans", "ux", "uw", "uv", "tx", "tw", "qx", "qw")
    return dict(zip(names, _matrices(gains), strict=True))


@cached_njit
def problem(gains, x0, w, q, last, limit, c, lower, upper, free):  # pragma: no cover - compiled
    """The period's QP (``mpc_active_set``'s module text) into ``c``, ``lower`` and ``upper`` and the plan at
    v = 0 (N, time-major) into ``free``, from state x0, the road rates ``w`` (H m, time-major), ``q`` (H m: the
    moves' linear term, or with ``state_terms`` the road's beyond the horizon; module text), the last forces (m)
    and the force limit (NaN: none)."""
    h, m, k = int(gains[0]), int(gains[1]), int(gains[12])
    hm = h * m
    rated, rate, compression, rebound = gains[4] != 0.0, gains[5], gains[6], gains[7]
    fref, sref, stated = gains[8], gains[9], gains[13] != 0.0
    _, c_slack, _, _, ux, uw, _, tx, tw, qx, qw = _matrices(gains)
    bound = np.inf if np.isnan(limit) else limit
    road = False  # a level road (w = 0, nothing beyond) adds exact zeros: skipped (the same in both loops)
    for i in range(hm):
        road = road or w[i] != 0.0 or (stated and q[i] != 0.0)
    for j in range(k):
        c[j] = c_slack[j]
    for i in range(hm):
        free[i] = row_dot(ux, i, x0) + row_dot(uw, i, w) if road else row_dot(ux, i, x0)
        if not stated:
            c[k + i] = q[i]
        else:
            c[k + i] = row_dot(qx, i, x0) + (row_dot(qw, i, w) + q[i]) if road else row_dot(qx, i, x0)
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
def solve_plan(gains, x0, w, q, last, limit, plan):  # pragma: no cover - compiled
    """The optimal force plan (N, H m time-major) into ``plan`` (``problem``'s arguments); (status, iterations,
    whether the unconstrained optimum broke a bound)."""
    h, m, rows, n, k = int(gains[0]), int(gains[1]), int(gains[2]), int(gains[3]), int(gains[12])
    d, _, a, spans, _, _, uv, _, _, _, _ = _matrices(gains)
    z, c, lower, upper = np.empty(n), np.empty(n), np.empty(rows), np.empty(rows)
    problem(gains, x0, w, q, last, limit, c, lower, upper, plan)
    status, iterations, broke = solve_alone(d, c, a, spans, lower, upper, k, int(gains[BUDGET]), z)
    if status == SOLVED:
        for i in range(h * m):  # uv is block lower triangular (module text): its exact zeros skipped
            total = 0.0
            for j in range((i // m + 1) * m):
                total += uv[i, j] * z[k + j]
            plan[i] += total
    return status, iterations, broke


@cached_njit
def period(gains, state, x0, w, q, limit, force):  # pragma: no cover - compiled
    """The controller's forces (m) into ``force`` from the state estimate x0 (module text), ``state`` advanced;
    NaN limit: none."""
    h, m = int(gains[0]), int(gains[1])
    plan = np.empty(h * m)
    last = state[LAST:LAST + m].copy()
    status, iterations, broke = solve_plan(gains, x0, w, q, last, limit, plan)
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
