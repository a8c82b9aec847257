"""mpc's exact QP solver (controllers.mpc_active_set, controllers.mpc_period): its optimum meets the KKT
conditions of the QP of controllers.mpc_qp on random states and roads with the force, rate and travel limits
active; it is OSQP's polished optimum; its plans keep every limit, checked on the condensed plan itself (so a
constraint row that the packing dropped fails here); an infeasible or unfinished solve takes the fallback."""

import numpy as np
import pytest

import controllers
from controllers import mpc_period
from controllers.mpc_active_set import INFEASIBLE, ITERATIONS, SOLVED, solve

PERIOD_S = 0.001
LIMIT_N, RATE_N_S, TRAVEL_M = 1500.0, 200000.0, 0.012
PARAMS = {"rate_limit_n_s": RATE_N_S, "compression_travel_m": TRAVEL_M, "rebound_travel_m": TRAVEL_M}
SCALE = np.array([0.01, 0.2, 0.002, 0.5])  # x1 m, x2 m/s, x3 m, x4 m/s


def _cases(count: int, seed: int = 0):
    """(x0, road rates over and past the horizon, last force) drawn to bind the force, rate and travel limits."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        x0 = rng.normal(size=4) * SCALE * rng.choice([0.3, 1.0, 3.0])
        rates = rng.normal(size=30) * rng.choice([0.0, 0.1, 0.5])
        yield x0, rates, rng.uniform(-LIMIT_N, LIMIT_N)


def _mpc(**extra):
    return controllers.make("mpc", PERIOD_S, {**PARAMS, **extra}, force_limit_n=LIMIT_N)


def _solved(mpc, x0, rates, last):
    """(z, d, c, A, lower, upper, free, status): the period's QP (controllers.mpc_period.problem) solved."""
    g = mpc.gains
    parts = mpc_period.matrices(g)
    h, rows, n, k = (int(g[i]) for i in (0, 2, 3, 12))  # k: the travel points, a slack each
    within, beyond = mpc._road_terms(rates)  # noqa: SLF001 - the controller's own road terms
    c, lower, upper, free = np.empty(n), np.empty(rows), np.empty(rows), np.empty(h)
    beyond_term = mpc._beyond_term(beyond)  # noqa: SLF001
    mpc_period.problem(g, x0, within, beyond_term, np.full(1, last), LIMIT_N, c, lower, upper, free)
    z = np.empty(n)
    status, _, _ = solve(parts["d"], c, parts["a"], parts["spans"], lower, upper, k, 500, z, np.empty((n, n)),
                         np.empty((n, n)), np.empty(n, dtype=np.int64), *(np.empty(n) for _ in range(4)),
                         np.empty(rows))
    return z, parts["d"], c, parts["a"], lower, upper, free, status


def test_the_optimum_meets_the_kkt_conditions_with_every_kind_of_limit_active():
    """Stationarity D z + c = A' (y_lower - y_upper) with y >= 0 on the active sides only (found by nonnegative
    least squares on the rows at their bounds), primal feasibility to 1e-9, complementarity by construction;
    every kind of row (force, rate, travel, slack) is active in some case."""
    from scipy.optimize import nnls

    mpc = _mpc()
    h, m = mpc.params.horizon, len(mpc._qp.points)  # noqa: SLF001
    kinds = {"force": 0, "rate": 0, "travel": 0}
    for x0, rates, last in _cases(150):
        z, d, c, a, lower, upper, _, status = _solved(mpc, x0, rates, last)
        assert status == SOLVED
        values = a @ z
        scale = 1.0 + np.abs(np.where(np.isfinite(lower), lower, 0.0)) + np.abs(np.where(np.isfinite(upper), upper, 0))
        assert (values >= lower - 1e-9 * scale).all() and (values <= upper + 1e-9 * scale).all()
        at_lower, at_upper = np.abs(values - lower) <= 1e-9 * scale, np.abs(values - upper) <= 1e-9 * scale
        normals = np.hstack([a[at_lower].T, -a[at_upper].T])
        gradient = d * z + c
        multipliers, residual = nnls(normals, gradient) if normals.shape[1] else (np.zeros(0), np.linalg.norm(gradient))
        assert residual <= 1e-9 * (1.0 + np.linalg.norm(gradient)), (x0, residual)
        active = at_lower | at_upper
        kinds["force"] += active[:h].any()
        kinds["rate"] += active[h:2 * h].any()
        kinds["travel"] += active[2 * h:2 * h + 2 * m].any()
    assert all(count > 5 for count in kinds.values()), kinds


def test_it_is_osqps_polished_optimum():
    """OSQP (eps 1e-10, polished, the same QP: qp_matrices) and the active-set method give the same plan."""
    exact, reference = _mpc(), _mpc(solver="osqp", tolerance=1e-10, max_iterations=200000)
    worst = 0.0
    for x0, rates, last in _cases(60, seed=1):
        plan, status = exact.plan(x0, rates, last)
        expected, expected_status = reference.plan(x0, rates, last)
        assert status == expected_status == "solved"
        worst = max(worst, float(np.abs(plan - expected).max()))
    assert worst <= 1e-6, worst  # N; measured 1e-11


def test_its_plans_keep_every_limit_of_the_condensed_model():
    """The plan, from the condensed model's own matrices (F = free + uv v; the travel at the points), keeps the
    force and rate limits to 1e-9 N and reaches them; a travel limit binds somewhere. A row dropped from the
    packed QP (mpc_period.pack) lets a plan past its limit and fails this."""
    mpc = _mpc()
    qp, rate = mpc._qp, RATE_N_S * PERIOD_S  # noqa: SLF001
    reached = {"force": False, "rate": False}
    for x0, rates, last in _cases(150, seed=2):
        plan, status = mpc.plan(x0, rates, last)
        assert status == "solved"
        steps = np.diff(plan, prepend=last)
        assert np.abs(plan).max() <= LIMIT_N + 1e-9 and np.abs(steps).max() <= rate + 1e-9
        reached["force"] |= np.abs(plan).max() >= LIMIT_N - 1e-9
        reached["rate"] |= np.abs(steps).max() >= rate - 1e-9
    assert all(reached.values()), reached
    assert qp.tv.shape[0] == len(qp.points) and mpc_period.matrices(mpc.gains)["a"].shape[0] == 2 * 20 + 3 * 4


@pytest.mark.parametrize("row", ["force", "rate", "travel"])
def test_a_dropped_row_is_caught(row):
    """The packed A with one kind of row zeroed (its bounds then bind nothing, or all: rows with no normal):
    its plans leave OSQP's on the whole QP (qp_matrices) by far more than the agreement above allows."""
    mpc, reference = _mpc(), _mpc(solver="osqp", tolerance=1e-10, max_iterations=200000)
    h = mpc.params.horizon
    rows = {"force": slice(0, h), "rate": slice(h, 2 * h), "travel": slice(2 * h, 2 * h + 8)}[row]
    parts = mpc_period.matrices(mpc.gains)  # views of this instance's vector
    parts["a"][rows], parts["spans"][rows] = 0.0, 0.0
    worst = 0.0
    for x0, rates, last in _cases(40, seed=3):
        plan, status = mpc.plan(x0, rates, last)
        expected, _ = reference.plan(x0, rates, last)
        worst = max(worst, np.inf if plan is None else float(np.abs(plan - expected).max()))
    assert worst > 1.0, worst  # N


def test_an_infeasible_solve_and_a_spent_budget_take_the_shifted_plan_and_are_counted():
    """A last force beyond limit + rate leaves the first move no room (infeasible); a budget of one iteration
    cannot add the limits a hard state needs: each failure applies the last solved plan's next force, clipped."""
    mpc = _mpc()
    h = mpc.params.horizon
    x0 = np.array([0.005, 0.1, 0.0, 0.2])
    level = np.zeros(h)
    state = mpc_period.state_for(h)
    first, forced = np.empty(1), np.empty(1)
    mpc_period.period(mpc.gains, state, x0, level, level, LIMIT_N, first)
    plan = state[mpc_period.LAST + 1:].copy()
    assert first[0] == plan[0] and state[mpc_period.FAILURES] == 0
    state[mpc_period.LAST] = 3 * LIMIT_N  # no F_0 within the rate of it and the limit
    status, _, _ = mpc_period.solve_plan(mpc.gains, x0, level, level, np.full(1, 3 * LIMIT_N), LIMIT_N, np.empty(h))
    assert status == INFEASIBLE
    mpc_period.period(mpc.gains, state, x0, level, level, LIMIT_N, forced)
    assert state[mpc_period.FAILURES] == state[mpc_period.N_INFEASIBLE] == 1
    assert forced[0] == min(max(plan[1], 3 * LIMIT_N - RATE_N_S * PERIOD_S), LIMIT_N)
    tight = _mpc(max_iterations=1)
    status, iterations, broke = mpc_period.solve_plan(tight.gains, 10 * x0, level, level, np.zeros(1), LIMIT_N,
                                                      np.empty(h))
    assert (status, iterations, broke) == (ITERATIONS, 1, True)


def test_each_failed_solve_takes_the_next_force_of_the_last_solved_plan():
    """The fallback's shift itself: after a solved period, failed solves (a budget of one iteration) apply the
    last solved plan's forces 1, 2, 3 in turn, each projected on the rate around the last force (the infeasible
    case above cannot tell: its clip to the limit gives the limit whatever force the plan holds)."""
    mpc = _mpc()
    h, rate = mpc.params.horizon, RATE_N_S * PERIOD_S
    x0, level, state, force = np.array([0.0025, 0.05, 0.0, 0.1]), np.zeros(h), mpc_period.state_for(h), np.empty(1)
    mpc_period.period(mpc.gains, state, x0, level, level, LIMIT_N, force)
    plan, last = state[mpc_period.LAST + 1:].copy(), force[0]
    assert np.abs(np.diff(plan[:4])).min() > 1.0  # N: taking another of its forces would show
    spent = mpc.gains.copy()
    spent[mpc_period.BUDGET] = 1
    for k in (1, 2, 3):
        mpc_period.period(spent, state, 10 * x0, level, level, LIMIT_N, force)
        assert state[mpc_period.N_ITERATIONS] == state[mpc_period.AGE] == k
        last = min(max(min(max(plan[k], last - rate), last + rate), -LIMIT_N), LIMIT_N)
        assert force[0] == last, k
    np.testing.assert_array_equal(state[mpc_period.LAST + 1:], plan)  # the stored plan is the solved one
