"""``mpc``'s QP solved exactly: the dual active-set method of Goldfarb and Idnani (Math. Prog. 27, 1983), in numba.

The QP is ``controllers.mpc_qp``'s, the variables reordered slacks first, z = (s~_1..s~_M, v~_0..v~_(H-1)):

    minimise 1/2 z' D z + c' z  subject to  lower <= A z <= upper  (a row's infinite side absent),

D diagonal (the slacks' weight, then 2: the pre-stabilised Hessian, ``mpc_qp``'s module text), c = (the slacks'
linear term, q_v). Each two-sided row is two one-sided constraints n' z >= b. The method keeps a dual-feasible
active set (multipliers >= 0) whose equality-constrained optimum is the iterate, and adds the most violated
constraint each iteration (dropping those whose multiplier would turn negative), so the iterate stays the
optimum of a growing relaxation: it ends at the exact optimum (to rounding) in finitely many iterations, or
proves the constraints infeasible (a violated constraint whose normal is spanned by the active ones with no
multiplier able to give way). Its factors are J = L^-T Q and R (J' N = [R; 0], N the active normals), updated
by Givens rotations. It starts from the optimum with every slack at its bound s~ >= 0 (dual feasible: their
linear term is positive), which is the unconstrained optimum of ``mpc``'s module text (v = -q_v / 2, s = 0).

A constraint counts as met within ``_FEASIBLE`` (1e-12 of 1 + |b|, in the scaled units: F_ref and s_ref);
an iteration is one constraint added or dropped; the budget is ``max_iterations`` of them (``MPCParams``):
past it the solve fails (``ITERATIONS``), as does an infeasible one (``INFEASIBLE``), and the controller runs
its fallback (``controllers.mpc``). Deterministic: the same data give the same bits, in the Python loop and in
the compiled episode alike (both call ``solve``). Tests: tests/test_mpc_active_set.py (KKT, OSQP's optimum).
"""

from __future__ import annotations

import numpy as np

from controllers.numba_cache import cached_njit

SOLVED, INFEASIBLE, ITERATIONS = 0, 1, 2
STATUS_NAMES = {INFEASIBLE: "infeasible", ITERATIONS: "iteration limit reached"}
_FEASIBLE = 1e-12  # a constraint n'z >= b counts as met when n'z - b >= -_FEASIBLE (1 + |b|)
_SPANNED = 1e-12  # a new normal counts as spanned by the active ones when |d2| <= _SPANNED |d|


@cached_njit
def _row_dot(a, spans, i, z):  # pragma: no cover - compiled
    """Row i of A times z, over the row's nonzero span (``spans``: first and one-past-last column)."""
    row = a[i]
    total = 0.0
    for j in range(int(spans[i, 0]), int(spans[i, 1])):
        total += row[j] * z[j]
    return total


@cached_njit
def _rotate(jmat, i, k, c, s):  # pragma: no cover - compiled
    """Columns i, k of J by the rotation (c, s): J_i <- c J_i + s J_k, J_k <- c J_k - s J_i."""
    for row in range(jmat.shape[0]):
        x, y = jmat[row, i], jmat[row, k]
        jmat[row, i] = c * x + s * y
        jmat[row, k] = c * y - s * x


@cached_njit
def solve(d, c, a, spans, lower, upper, slacks, max_iterations, z, work_j, work_r, active, u, d_vec, z_step, r_vec,
          values):
    """The optimum z of the module text's QP into ``z``; (SOLVED, INFEASIBLE or ITERATIONS; iterations; whether
    the start, the unconstrained optimum, broke a bound by more than 1e-9 of 1 + |value|: ``mpc``'s count).

    ``d`` the diagonal of D, ``c``, ``a`` (rows x n; ``spans`` each row's nonzero columns, first and one past
    the last: only they are summed), ``lower`` / ``upper`` (infinite: no side), ``slacks`` M:
    the first M variables' bounds z_j >= 0 are rows ``rows - M + j``, lower 0, active at the start (c_j > 0).
    The rest are work arrays (n x n, n x n, n, n, n, n, n, rows)."""  # pragma: no cover - compiled
    n, rows = z.shape[0], a.shape[0]
    for j in range(n):
        z[j] = 0.0 if j < slacks else -c[j] / d[j]
    q = slacks  # J' e_j = e_j / sqrt(d_j): R diagonal; the multipliers c_j (stationarity); set up when needed
    for j in range(slacks):
        active[j] = 2 * (rows - slacks + j)
        u[j] = c[j]
    iterations = 0
    broke = False
    first = True
    while True:
        # The most violated constraint (relative to 1 + |b|).
        for i in range(rows):
            values[i] = _row_dot(a, spans, i, z)
        if first:
            for i in range(rows):
                slack = 1e-9 * (1.0 + abs(values[i]))
                if values[i] < lower[i] - slack or values[i] > upper[i] + slack:
                    broke = True
            first = False
        worst, p = 0.0, -1
        for i in range(rows):
            if np.isfinite(lower[i]):
                gap = (values[i] - lower[i]) / (1.0 + abs(lower[i]))
                if gap < -_FEASIBLE and gap < worst:
                    worst, p = gap, 2 * i
            if np.isfinite(upper[i]):
                gap = (upper[i] - values[i]) / (1.0 + abs(upper[i]))
                if gap < -_FEASIBLE and gap < worst:
                    worst, p = gap, 2 * i + 1
        if p < 0:
            return SOLVED, iterations, broke
        if iterations == 0:  # the factors of the start (above)
            work_j[:, :] = 0.0
            work_r[:, :] = 0.0
            for j in range(n):
                work_j[j, j] = 1.0 / np.sqrt(d[j])
            for j in range(slacks):
                work_r[j, j] = 1.0 / np.sqrt(d[j])
        sign = 1.0 if p % 2 == 0 else -1.0
        violation = sign * values[p // 2] - (lower[p // 2] if p % 2 == 0 else -upper[p // 2])  # < 0
        u_p = 0.0
        while True:  # steps towards meeting constraint p: drops, then its addition
            if iterations >= max_iterations:
                return ITERATIONS, iterations, broke
            iterations += 1
            row, first_j, end_j = a[p // 2], int(spans[p // 2, 0]), int(spans[p // 2, 1])
            norm = 0.0
            for k in range(n):  # d = J' n_p
                total = 0.0
                for j in range(first_j, end_j):
                    total += work_j[j, k] * row[j]
                d_vec[k] = sign * total
                norm += d_vec[k] * d_vec[k]
            outside = 0.0
            for k in range(q, n):
                outside += d_vec[k] * d_vec[k]
            for j in range(n):  # z_step = J2 d2
                total = 0.0
                for k in range(q, n):
                    total += work_j[j, k] * d_vec[k]
                z_step[j] = total
            for k in range(q - 1, -1, -1):  # r = R^-1 d1
                total = d_vec[k]
                for j in range(k + 1, q):
                    total -= work_r[k, j] * r_vec[j]
                r_vec[k] = total / work_r[k, k]
            partial, drop = np.inf, -1
            for k in range(q):
                if r_vec[k] > 0.0 and u[k] / r_vec[k] < partial:
                    partial, drop = u[k] / r_vec[k], k
            spanned = not outside > (_SPANNED * _SPANNED) * norm
            full = np.inf if spanned else -violation / outside  # z_step' n_p = |d2|^2
            step = min(partial, full)
            if step == np.inf:
                return INFEASIBLE, iterations, broke
            if not spanned:
                for j in range(n):
                    z[j] += step * z_step[j]
                violation += step * outside
            for k in range(q):
                u[k] -= step * r_vec[k]
            u_p += step
            if full <= partial:  # add p: rotate d2 into d_q, R's new column d_1..d_q
                for k in range(n - 1, q, -1):
                    h = np.hypot(d_vec[k - 1], d_vec[k])
                    if h == 0.0:
                        continue
                    cos, sin = d_vec[k - 1] / h, d_vec[k] / h
                    d_vec[k - 1], d_vec[k] = h, 0.0
                    _rotate(work_j, k - 1, k, cos, sin)
                for k in range(q + 1):
                    work_r[k, q] = d_vec[k]
                active[q], u[q] = p, u_p
                q += 1
                break
            # drop the active constraint ``drop``: R loses its column, made triangular again by rotations
            for k in range(drop, q - 1):
                active[k], u[k] = active[k + 1], u[k + 1]
                for j in range(q):
                    work_r[j, k] = work_r[j, k + 1]
            for j in range(q):
                work_r[j, q - 1] = 0.0
            for k in range(drop, q - 1):
                h = np.hypot(work_r[k, k], work_r[k + 1, k])
                cos, sin = work_r[k, k] / h, work_r[k + 1, k] / h
                for j in range(k, q - 1):
                    x, y = work_r[k, j], work_r[k + 1, j]
                    work_r[k, j], work_r[k + 1, j] = cos * x + sin * y, cos * y - sin * x
                _rotate(work_j, k, k + 1, cos, sin)
            q -= 1


@cached_njit
def solve_alone(d, c, a, spans, lower, upper, slacks, max_iterations, z):  # pragma: no cover - compiled
    """``solve`` with its work arrays allocated here (one control period's solve: ``mpc_period`` calls it); the same return values."""
    n, rows = z.shape[0], a.shape[0]
    work = np.empty(2 * n * n + 5 * n + rows)
    jmat = work[:n * n].reshape((n, n))
    rmat = work[n * n:2 * n * n].reshape((n, n))
    e = 2 * n * n
    u, d_vec, z_step, r_vec = work[e:e + n], work[e + n:e + 2 * n], work[e + 2 * n:e + 3 * n], work[e + 3 * n:e + 4 * n]
    values = work[e + 4 * n:e + 4 * n + rows]
    active = np.empty(n, dtype=np.int64)
    return solve(d, c, a, spans, lower, upper, slacks, max_iterations, z, jmat, rmat, active, u, d_vec, z_step, r_vec,
                 values)
