"""full_mpc's exact QP (controllers.mpc_period, the active-set solver of controllers.mpc_active_set on the
QP whitened to a diagonal Hessian): its optimum meets the KKT conditions of the whitened QP with the force, rate
and travel limits active (half and full bus); its plans are no worse than OSQP's polished optimum of the original
QP (qp_matrices of the unwhitened rows) and agree with it where OSQP's polish found the active set; its plans
keep every limit, checked on the condensed plan itself (a dropped row fails here); an infeasible or unfinished
solve takes the fallback, counted."""

import functools

import numpy as np
import pytest

from controllers import mpc_period as period_module
from controllers.mpc_period import FAILURES, N_INFEASIBLE
from controllers.mpc_active_set import INFEASIBLE, ITERATIONS, SOLVED, solve
from sim.config import load_config
from sim.suite.episode import build_bus_controller

LIMIT_N, RATE_N_S, TRAVEL_M, PERIOD_S = 1500.0, 50000.0, 0.012, 0.001


@functools.lru_cache(maxsize=8)
def _controller(vehicle: str, *extra: str):
    config = load_config(None, [f"run.vehicle={vehicle}", f"actuator.force_limit_n={LIMIT_N}",
                                f"actuator.rate_limit_n_s={RATE_N_S}",
                                f"controllers.full_mpc.compression_travel_m={TRAVEL_M}",
                                f"controllers.full_mpc.rebound_travel_m={TRAVEL_M}", *extra])
    return build_bus_controller(config, "full_mpc")


def _osqp(vehicle):
    return _controller(vehicle, "controllers.full_mpc.solver=osqp", "controllers.full_mpc.tolerance=1.0e-10",
                       "controllers.full_mpc.max_iterations=200000")


def _cases(controller, count: int, seed: int = 0):
    """(x0, road rates (corners, 30) or None, last forces) drawn to bind the force, rate and travel limits."""
    rng = np.random.default_rng(seed)
    size, m = controller.gain.shape[1], len(controller.corners)
    scale = np.r_[2e-2 * np.ones(size // 2), 5e-1 * np.ones(size // 2)]
    for i in range(count):
        x0 = rng.standard_normal(size) * scale * rng.choice([0.1, 0.3, 1.0, 3.0])
        rates = rng.normal(size=(m, 30)) * rng.choice([0.1, 0.5])
        yield x0, (rates if i % 2 else None), rng.uniform(-LIMIT_N, LIMIT_N, m)


def _problem(controller, x0, rates, last):
    """(d, c, A, lower, upper, slacks, free): the period's whitened QP (mpc_period.problem)."""
    g = controller.gains
    parts = period_module.matrices(g)
    h, m, rows, n, k = (int(g[i]) for i in (0, 1, 2, 3, 12))
    within, beyond = controller._split(rates) if rates is not None else (np.zeros(h * m), np.zeros(0))  # noqa: SLF001
    moves = controller._moves_term(within, beyond) if rates is not None else np.zeros(h * m)  # noqa: SLF001
    c, lower, upper, free = np.empty(n), np.empty(rows), np.empty(rows), np.empty(h * m)
    period_module.problem(g, x0, within, moves, last, LIMIT_N, c, lower, upper, free)
    return parts["d"], c, parts["a"], lower, upper, k, free


def _solve(d, c, a, spans, lower, upper, k, budget=5000):
    n, rows = len(d), len(lower)
    z = np.empty(n)
    status, iterations, _ = solve(d, c, a, spans, lower, upper, k, budget, z, np.empty((n, n)), np.empty((n, n)),
                                  np.empty(n, dtype=np.int64), *(np.empty(n) for _ in range(4)), np.empty(rows))
    return z, status, iterations


@pytest.mark.parametrize("vehicle", ["half_bus", "full_bus"])
def test_the_optimum_meets_the_kkt_conditions_with_every_kind_of_limit_active(vehicle):
    """Stationarity D z + c = A' (y_lower - y_upper), y >= 0 on the active sides only (nonnegative least squares
    on the rows at their bounds), primal feasibility to 1e-9; force, rate and travel rows each active somewhere."""
    from scipy.optimize import nnls

    controller = _controller(vehicle)
    h, m, k = controller.params.horizon, len(controller.corners), int(controller.gains[12])
    spans = period_module.matrices(controller.gains)["spans"]
    kinds = {"force": 0, "rate": 0, "travel": 0}
    for x0, rates, last in _cases(controller, 40):
        d, c, a, lower, upper, k, _ = _problem(controller, x0, rates, last)
        z, status, _ = _solve(d, c, a, spans, lower, upper, k)
        assert status == SOLVED
        values = a @ z
        scale = 1.0 + np.abs(np.where(np.isfinite(lower), lower, 0.0)) + np.abs(np.where(np.isfinite(upper), upper, 0))
        assert (values >= lower - 1e-9 * scale).all() and (values <= upper + 1e-9 * scale).all()
        at_lower, at_upper = np.abs(values - lower) <= 1e-9 * scale, np.abs(values - upper) <= 1e-9 * scale
        normals = np.hstack([a[at_lower].T, -a[at_upper].T])
        gradient = d * z + c
        _, residual = nnls(normals, gradient, maxiter=50 * normals.shape[1]) if normals.shape[1] else \
            (None, np.linalg.norm(gradient))
        assert residual <= 1e-9 * (1.0 + np.linalg.norm(gradient)), (x0, residual)
        active = at_lower | at_upper
        kinds["force"] += active[:h * m].any()
        kinds["rate"] += active[h * m:2 * h * m].any()
        kinds["travel"] += active[2 * h * m:2 * h * m + 2 * k].any()
    assert all(count > 3 for count in kinds.values()), kinds


def _objective(controller, plan, x0, rates, last):
    """The original QP's cost (qp_matrices' unwhitened P and q) at the plan, and its worst force and rate."""
    c, p = controller._qp, controller.params  # noqa: SLF001
    h, m = p.horizon, len(controller.corners)
    within, beyond = controller._split(rates) if rates is not None else (np.zeros(h * m), np.zeros(0))  # noqa: SLF001
    road = controller._road  # noqa: SLF001
    free = c.ux @ x0 + road.uw @ within
    v = np.linalg.solve(c.uv, plan.ravel() - free)
    q = road.qw @ within + (road.extension(len(beyond) // m) @ beyond if len(beyond) else 0.0)
    travel = c.tx @ x0 + road.tw @ within + c.tv @ v
    s = np.maximum(0.0, np.maximum(-TRAVEL_M - travel, travel - TRAVEL_M)) / p.travel_ref_m  # the optimal slack
    slack = 2.0 * p.travel_slack_weight * PERIOD_S / c.scale
    cost = v @ np.kron(np.eye(h), c.hessian) @ v + q @ v + 0.5 * slack * (s @ s + s.sum())
    steps = np.diff(np.vstack([last[None], plan.reshape(h, m)]), axis=0)
    return cost, max(np.abs(plan).max() - LIMIT_N, np.abs(steps).max() - RATE_N_S * PERIOD_S)


@pytest.mark.parametrize("vehicle", ["half_bus", "full_bus"])
def test_it_is_no_worse_than_osqps_polished_optimum_and_mostly_agrees(vehicle):
    """Both keep the hard limits (to 1e-9 N and 1e-6 N); the exact plan's cost never exceeds OSQP's (eps 1e-10,
    polished) by more than rounding; the plans agree to 1e-6 N in most cases. Where they do not, OSQP's is the
    costlier (its polish settled on another active set, its ADMM stalled short of 1e-10: measured up to 6e-6 of
    the cost higher, up to 14 N apart on the half bus): the QP is strictly convex, so only one plan is its optimum."""
    exact, reference = _controller(vehicle), _osqp(vehicle)
    agree, count = 0, 0
    for x0, rates, last in _cases(exact, 30, seed=1):
        plan, status = exact.plan(x0, last, rates)
        expected, expected_status = reference.plan(x0, last, rates)
        assert status == expected_status == "solved"
        cost, excess = _objective(exact, plan, x0, rates, last)
        expected_cost, expected_excess = _objective(exact, expected, x0, rates, last)
        assert excess <= 1e-9 and expected_excess <= 1e-6
        assert cost <= expected_cost + 1e-9 * (1.0 + abs(expected_cost)), (cost, expected_cost)
        agree += float(np.abs(plan - expected).max()) <= 1e-6
        count += 1
    assert agree >= 0.7 * count, (agree, count)


def test_its_plans_keep_every_limit_of_the_condensed_model():
    """The plan keeps the force and rate limits to 1e-9 N and reaches both. A row dropped from the packed QP
    (force, rate or travel) lets a plan past its limit or changes the optimum by far more: caught."""
    controller = _controller("full_bus")
    h, m = controller.params.horizon, len(controller.corners)
    rate = RATE_N_S * PERIOD_S
    reached = {"force": False, "rate": False}
    for x0, rates, last in _cases(controller, 30, seed=2):
        plan, status = controller.plan(x0, last, rates)
        assert status == "solved"
        steps = np.diff(np.vstack([last[None], plan]), axis=0)
        assert np.abs(plan).max() <= LIMIT_N + 1e-9 and np.abs(steps).max() <= rate + 1e-9
        reached["force"] |= np.abs(plan).max() >= LIMIT_N - 1e-9
        reached["rate"] |= np.abs(steps).max() >= rate - 1e-9
    assert all(reached.values()), reached
    k = int(controller.gains[12])
    assert period_module.matrices(controller.gains)["a"].shape[0] == 2 * h * m + 3 * k and k == 4 * m


@pytest.mark.parametrize("row", ["force", "rate", "travel"])
def test_a_dropped_row_is_caught(row):
    """The packed A with one kind of row zeroed: its plans leave OSQP's on the whole QP by far more than 1 N."""
    base = _controller("half_bus")
    controller = type(base).__new__(type(base))
    controller.__dict__.update(base.__dict__)
    controller.gains = base.gains.copy()
    controller.period_state = base.period_state.copy()
    reference = _osqp("half_bus")
    h, m, k = controller.params.horizon, len(controller.corners), int(controller.gains[12])
    rows = {"force": slice(0, h * m), "rate": slice(h * m, 2 * h * m),
            "travel": slice(2 * h * m, 2 * h * m + 2 * k)}[row]
    parts = period_module.matrices(controller.gains)
    parts["a"][rows], parts["spans"][rows] = 0.0, 0.0
    worst = 0.0
    for x0, rates, last in _cases(controller, 16, seed=3):
        plan, _ = controller.plan(x0, last, rates)
        expected, _ = reference.plan(x0, last, rates)
        worst = max(worst, np.inf if plan is None else float(np.abs(plan - expected).max()))
    assert worst > 1.0, worst  # N


def test_an_infeasible_solve_and_a_spent_budget_take_the_shifted_plan_and_are_counted():
    """Last forces beyond limit + rate leave the first move no room (infeasible); a budget of one iteration
    cannot add the limits a hard state needs: each failure applies the last solved plan's next forces, clipped."""
    controller = _controller("full_bus")
    g, h, m = controller.gains, controller.params.horizon, len(controller.corners)
    size = controller.gain.shape[1]
    x0 = np.r_[0.005 * np.ones(size // 2), 0.1 * np.ones(size // 2)]
    level = np.zeros(h * m)
    state = period_module.state_for(h, m, estimator=False)
    first = np.empty(m)
    period_module.period(g, state, x0, level, level, LIMIT_N, first)
    plan = state[period_module.LAST + m:].reshape(h, m).copy()
    rate = RATE_N_S * PERIOD_S  # from rest: the first forces are the plan's, projected on +-rate
    assert (first == np.minimum(np.maximum(plan[0], -rate), rate)).all() and state[FAILURES] == 0
    state[period_module.LAST:period_module.LAST + m] = 3 * LIMIT_N
    status, _, _ = period_module.solve_plan(g, x0, level, level, 3 * LIMIT_N * np.ones(m), LIMIT_N, np.empty(h * m))
    assert status == INFEASIBLE
    forced = np.empty(m)
    period_module.period(g, state, x0, level, level, LIMIT_N, forced)
    assert state[FAILURES] == state[N_INFEASIBLE] == 1
    assert (forced == np.minimum(np.maximum(plan[1], 3 * LIMIT_N - rate), LIMIT_N)).all()
    tight = _controller("full_bus", "controllers.full_mpc.max_iterations=1")
    status, iterations, broke = period_module.solve_plan(tight.gains, 10 * x0, level, level, np.zeros(m), LIMIT_N,
                                                         np.empty(h * m))
    assert (status, iterations, broke) == (ITERATIONS, 1, True)


def test_osqps_level_road_plan_does_not_keep_a_preview_calls_road_term():
    """OSQP keeps the last q it was given: a level-road solve after a preview one must set the level q again
    (session 38's review: the reference of the comparison above solved the previous call's QP, 239 N off)."""
    config = load_config(None, ["run.vehicle=full_bus", "controllers.full_mpc.solver=osqp",
                                "controllers.full_mpc.tolerance=1.0e-10", "controllers.full_mpc.max_iterations=200000"])
    reference = build_bus_controller(config, "full_mpc")
    rng = np.random.default_rng(0)
    x0 = rng.standard_normal(reference.gain.shape[1]) * 0.01
    before, _ = reference.plan(x0)
    ahead, _ = reference.plan(x0, None, rng.normal(size=(4, 30)) * 0.5)
    after, _ = reference.plan(x0)
    assert np.abs(ahead - before).max() > 10.0  # the road ahead moves the plan
    assert np.abs(after - before).max() < 1e-6


def test_each_failed_solve_takes_the_next_forces_of_the_last_solved_plan():
    """The fallback's shift itself (full bus): after a solved period, failed solves (a budget of one iteration)
    apply the last solved plan's forces of steps 1, 2, 3 in turn, each corner's projected on the rate around its
    last force (the infeasible case above cannot tell: its clip gives the limit whatever the plan holds)."""
    controller = _controller("full_bus")
    g, h, m = controller.gains, controller.params.horizon, len(controller.corners)
    size, rate = controller.gain.shape[1], RATE_N_S * PERIOD_S
    x0 = np.r_[0.0025 * np.ones(size // 2), 0.05 * np.ones(size // 2)]
    level, state, force = np.zeros(h * m), period_module.state_for(h, m, estimator=False), np.empty(m)
    period_module.period(g, state, x0, level, level, LIMIT_N, force)
    plan, last = state[period_module.LAST + m:].reshape(h, m).copy(), force.copy()
    assert np.abs(np.diff(plan[:4], axis=0)).min() > 1.0  # N: taking another step's forces would show
    spent = g.copy()
    spent[period_module.BUDGET] = 1
    for k in (1, 2, 3):
        period_module.period(spent, state, 10 * x0, level, level, LIMIT_N, force)
        assert state[FAILURES] == state[period_module.AGE] == k and state[N_INFEASIBLE] == 0
        last = np.clip(np.minimum(np.maximum(plan[k], last - rate), last + rate), -LIMIT_N, LIMIT_N)
        np.testing.assert_array_equal(force, last, err_msg=str(k))
    np.testing.assert_array_equal(state[period_module.LAST + m:].reshape(h, m), plan)


def test_a_fresh_state_is_zeros_and_two_compare_equal():
    """full_mpc's period state at an episode's start holds no NaN (mpc's no-estimate-yet mark is mpc's own), so
    that two fresh states, or a reset controller's and a new one's, compare equal."""
    controller = _controller("full_bus")
    controller.reset()
    fresh = period_module.state_for(controller.params.horizon, 4, estimator=False)
    assert not fresh.any() and np.array_equal(controller.period_state, fresh)
