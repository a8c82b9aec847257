"""``mpc``: constrained linear MPC of the sampled quarter bus, with road preview, one exact QP solve each period.

Each control period it minimises ``controllers.lqr``'s cost (its references, sampled as ``preview_lqr`` does)
over ``horizon`` periods, with the DARE terminal cost, subject to

- hard: |F_k| <= the actuator's force limit; |F_k - F_(k-1)| <= rate T when there is a rate limit
  (``rate_limit_n_s``; null: the config's ``actuator.rate_limit_n_s``, none when that is null too);
- soft: the rattle space, -compression <= Y1 - Y2 <= rebound at every ``travel_stride``-th predicted step
  (null travels: the config's ``nonlinear.compression_travel_m`` and ``rebound_travel_m``, the bump stops'),
  a slack s >= 0 costing ``travel_slack_weight`` T ((s / travel_ref_m)^2 + s / travel_ref_m);

and applies the plan's first force. The QP is ``controllers.mpc_qp``'s (the moves pre-stabilised by the LQR
gain: a diagonal Hessian), built once (and cached per design); each period only q and the bounds change (the
state estimate, the road ahead, the last force).

Solver (``solver``): ``active_set`` (the default), ``controllers.mpc_active_set``'s dual active-set method in
numba, exact to rounding, through ``controllers.mpc_period.period`` (the period's whole arithmetic after the
state estimate, which the compiled episode's law, ``sim.batch.mpc_law``, calls too: the two loops agree bit for
bit); or ``osqp``, OSQP's ADMM (``tolerance``, ``polish``, ``time_limit_s`` are its keys), warm-started from the
last solution, which polished returns the same optimum (tests/test_mpc_active_set.py: to 1e-6 N, measured 1e-11; on harder states OSQP's own accuracy, ~1e-4 N).

Road: the preview sensor's scan (``sim.suite.preview``; re-registered by its age as ``preview_lqr`` does),
its rates within the horizon in the dynamics and those beyond in the terminal cost; without a sensor the road
ahead is taken level (w = 0). The state estimate is ``lqr.py``'s (the tyre deflection from the accelerometers).

Solve budget: at most ``max_iterations`` iterations (active set: constraints added or dropped; osqp: ADMM
iterations), deterministic: the same episode gives the same forces (osqp's ``time_limit_s`` > 0 adds a
wall-clock limit, which makes runs depend on the machine's load). A solve that ends other than "solved"
(budget spent, infeasible; osqp: inaccurate too) is a failure: the controller then applies the last solved plan
shifted by the periods since (its last force held beyond its end), which kept every hard constraint, and
counts it; ``episode_metrics`` (metrics.json's ``mpc_*``) reports the counts, and an episode with failures says
so in its message. With no constraint active the first move is the discrete LQR's, and with a scan the preview
LQR's (tests/test_mpc.py, to 1e-6). ``mpc_constrained_periods`` counts the periods whose unconstrained optimum
(v = -P_vv^-1 q_v, no slack) breaks a bound: in a run where it is 0 the controller was its unconstrained linear
law throughout, and only then do the linear law's exact values (``sim.benchmark``'s exact tables) describe it.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from controllers.base import Controller
from controllers.lqr import LQR, LQRParams, checked_design
from controllers import mpc_period
from controllers.mpc_active_set import SOLVED, STATUS_NAMES
from controllers.mpc_qp import condense, qp_matrices
from controllers.preview_lqr import sampled_gain_and_loop, scan_rates
from sim.errors import ConfigError

_LQR_KEYS = tuple(f.name for f in dataclasses.fields(LQRParams))
# The rattle space when the controller is built without a config (a null travel, controllers.make alone):
# the default config's bump stops, nonlinear.compression_travel_m and rebound_travel_m.
DEFAULT_TRAVEL_M = 0.08
OSQP_RHO = 0.1  # OSQP's initial ADMM step size (its default), set again at each reset
SOLVERS = ("active_set", "osqp")  # MPCParams.solver: controllers.mpc_active_set's exact method, or OSQP's ADMM


@dataclasses.dataclass(frozen=True)
class ConstraintKeys:
    """The keys ``mpc`` and ``full_mpc`` share (``MPCParams``'s attributes; full_mpc's own budget default)."""

    horizon: int = 20
    compression_travel_m: float | None = None
    rebound_travel_m: float | None = None
    travel_slack_weight: float = 1000.0
    travel_stride: int = 5
    rate_limit_n_s: float | None = None
    max_iterations: int = 1000  # the active set needs ~H on a binding limit, up to ~8 H on hard states (docs/robust.md)
    tolerance: float = 1e-4
    polish: bool = True

    def check_counts(self, max_horizon: int) -> None:
        """The whole-number keys >= 1, the horizon at most ``max_horizon`` periods."""
        for name in ("horizon", "travel_stride", "max_iterations"):
            if not getattr(self, name) >= 1:
                raise ValueError(f"{name}: {getattr(self, name)!r} must be an integer >= 1")
        if self.horizon > max_horizon:
            raise ValueError(f"horizon: {self.horizon!r} periods; allowed: 1 to {max_horizon} (the QP is dense in it)")


@dataclasses.dataclass(frozen=True)
class MPCParams(ConstraintKeys, LQRParams):
    """``LQRParams`` (the cost's references and the design model) and the MPC's own keys.

    Attributes:
        horizon: H, control periods predicted (>= 1).
        compression_travel_m, rebound_travel_m: the rattle space from rest, m (null: the config's bump stops').
        travel_slack_weight: the soft travel limit's weight, against the travel term of the cost (> 0).
        travel_stride: the travel limit is imposed every this many predicted steps, and at the last (>= 1).
        rate_limit_n_s: |dF/dt| bound, N/s (null: the config's actuator.rate_limit_n_s; none if that is null).
        max_iterations: the solve budget, iterations (>= 1; active set: constraints added or dropped, osqp: ADMM).
        tolerance: OSQP's eps_abs and eps_rel (> 0; osqp only).
        polish: OSQP's solution polishing (the exact optimum on the active set found; osqp only).
        time_limit_s: OSQP's wall-clock limit per solve, s; 0: none (module text; osqp only).
        solver: active_set (exact, compiled: the default) or osqp (module text).
    """

    time_limit_s: float = 0.0
    solver: str = "active_set"

    def __post_init__(self):
        for name in _LQR_KEYS:
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: {getattr(self, name)!r} must be > 0")
        self.check_counts(500)
        for name in ("compression_travel_m", "rebound_travel_m", "rate_limit_n_s"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ValueError(f"{name}: {value!r} must be > 0 (or null: the config's)")
        for name in ("travel_slack_weight", "tolerance"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: {getattr(self, name)!r} must be > 0")
        if not self.time_limit_s >= 0:
            raise ValueError(f"time_limit_s: {self.time_limit_s!r} must be >= 0 (0: none)")
        if self.solver not in SOLVERS:
            raise ValueError(f"solver: {self.solver!r}; allowed: {', '.join(SOLVERS)}")


class SolveCounts:
    """What ``mpc`` and ``full_mpc`` share: OSQP's solve each period, the fallback to the last solved plan, the
    counts of metrics.json and the message (module text). Set ``_solver``, ``_q``, ``_solved`` first."""

    @staticmethod
    def defaults_from_config(config) -> dict:
        """The keys a null takes from the config (``sim.suite.episode``, both controllers)."""
        return {"compression_travel_m": config.nonlinear.compression_travel_m,
                "rebound_travel_m": config.nonlinear.rebound_travel_m,
                "rate_limit_n_s": config.actuator.rate_limit_n_s}

    def start_osqp(self, matrix_p, matrix_a, rows_s: int, **settings) -> None:
        """OSQP set up on the QP (P, ``self._q``, A), the bounds open but s >= 0 (its last ``rows_s`` rows)."""
        import osqp

        p = self.params
        self._lower, self._upper = np.full(matrix_a.shape[0], -np.inf), np.full(matrix_a.shape[0], np.inf)
        self._lower[-rows_s:] = 0.0  # s >= 0
        self._solver = osqp.OSQP()
        self._solver.setup(matrix_p, self._q, matrix_a, self._lower, self._upper, verbose=False,
                           polishing=p.polish, eps_abs=p.tolerance, eps_rel=p.tolerance, max_iter=p.max_iterations,
                           check_termination=min(5, p.max_iterations), rho=OSQP_RHO, **settings)
        self._solved = osqp.SolverStatus.OSQP_SOLVED

    def check_start(self, name: str, rest, force_limit_n, time_limit_s=None) -> None:
        """The start: at ``rest`` on the level road, with the budget lifted (the budget is not what is checked),
        else a ConfigError; then reset. ``time_limit_s``: OSQP's per solve (mpc's), or None."""
        p = self.params
        self.reset()
        self._set_budget(max(p.max_iterations, 4000), None if time_limit_s is None else 1e10)
        plan, status = self.plan(rest)
        self._set_budget(p.max_iterations, time_limit_s)
        if plan is None:
            what = "are infeasible at the start" if "infeasible" in status else "leave the QP at rest unsolved"
            raise ConfigError(f"controllers.{name}: the constraints (force limit {force_limit_n} N, rate "
                              f"{p.rate_limit_n_s} N/s, travel {self._travel} m) {what} ({p.solver}: {status}); "
                              "allowed: limits > 0, which the rest state meets")
        self.reset()

    def _set_budget(self, iterations: int, seconds=None) -> None:
        if self._solver is None:
            self.gains[mpc_period.BUDGET] = iterations
        else:
            self._solver.update_settings(max_iter=iterations, **({} if seconds is None else {"time_limit": seconds}))

    def reset_solver(self, solver, plan_shape) -> None:
        """An episode starts from the same solver state whatever ran before it; no plan yet (zeros)."""
        if solver is not None:
            solver.update_settings(rho=OSQP_RHO)  # undo the step size adapted in the last episode
            solver.warm_start(x=np.zeros(len(self._q)), y=np.zeros(len(self._lower)))
        self._plan = np.zeros(plan_shape) if plan_shape else None  # the last solved plan, N
        self._age = 0  # periods since it was solved
        self.solves = self.failures = self.iterations_max = self.constrained = 0
        self.failure_statuses = {}

    def keep_unconstrained(self, matrix_a, hessian, v_size: int) -> None:
        """Keeps what ``solve_counted`` needs to tell whether a bound acted: OSQP's A, the (m, m) block of its
        P for v repeated each period (``qp_matrices``: P_vv = kron(I, 2 hessian)) and the count of v."""
        self._a_matrix, self._v_size = matrix_a, v_size
        self._inverse_hessian = np.linalg.inv(2.0 * np.asarray(hessian, dtype=float))

    def _unconstrained_breaks_a_bound(self, lower, upper, q) -> bool:
        """Whether the optimum without constraints, (v*, 0) with v* = -P_vv^-1 q_v, leaves [lower, upper]. When
        it does not, it is the QP's optimum (it minimises over s >= 0 alone, a larger set): no bound acted."""
        size, m = self._v_size, self._inverse_hessian.shape[0]
        x = np.zeros(self._a_matrix.shape[1])
        x[:size] = -(q[:size].reshape(-1, m) @ self._inverse_hessian.T).ravel()
        values = self._a_matrix @ x
        slack = 1e-9 * (1.0 + np.abs(values))
        return bool(np.any(values < lower - slack) or np.any(values > upper + slack))

    def solve_counted(self, lower, upper, make_plan, q=None):
        """Updates OSQP's bounds (and q), solves; (``make_plan(x)`` of the solution, or None; its status)."""
        if self._unconstrained_breaks_a_bound(lower, upper, self._q if q is None else q):
            self.constrained += 1
        if q is None:
            self._solver.update(l=lower, u=upper)
        else:
            self._solver.update(q=q, l=lower, u=upper)
        result = self._solver.solve(raise_error=False)
        self.iterations_max = max(self.iterations_max, int(result.info.iter))
        if result.info.status_val != self._solved:
            return None, str(result.info.status)
        return make_plan(result.x), "solved"

    def solve_bounded(self, free, travel, last, make_plan, q=None):
        """``solve_counted`` with the bounds of the module text: the force limit and the rate (around the
        ``last`` forces, m) from the plan at v = 0 (``free``, N, H m time-major), the travel limits from the
        travels there (``travel``, m, a point a row)."""
        p, lower, upper = self.params, self._lower, self._upper
        fref, sref, hm, k = p.force_ref_n, p.travel_ref_m, len(free), len(travel)
        limit = np.inf if self.force_limit_n is None else self.force_limit_n
        lower[:hm], upper[:hm] = (-limit - free) / fref, (limit - free) / fref
        row = hm
        if self._rate is not None:
            step = np.diff(free.reshape(-1, len(last)), axis=0, prepend=last[None]).ravel()
            lower[row:row + hm], upper[row:row + hm] = (-self._rate - step) / fref, (self._rate - step) / fref
            row += hm
        lower[row:row + k] = (-self._travel[0] - travel) / sref
        upper[row + k:row + 2 * k] = (self._travel[1] - travel) / sref
        return self.solve_counted(lower, upper, make_plan, q)

    def solve_period_plan(self, x0, w, q, last):
        """The active-set path's plan (N, H m time-major; ``mpc_period.solve_plan``'s arguments), its counts kept;
        None when the solve fails. Also (its status)."""
        plan = np.empty(len(w))
        status, iterations, broke = mpc_period.solve_plan(self.gains, x0, w, q, last, self._limit, plan)
        self.period_state[mpc_period.CONSTRAINED] += bool(broke)
        self.period_state[mpc_period.ITERATIONS_MAX] = max(self.period_state[mpc_period.ITERATIONS_MAX], iterations)
        self.sync_counts()
        return (plan, "solved") if status == SOLVED else (None, STATUS_NAMES[status])

    def next_force(self, plan, status):
        """The plan's first force, or (a failed solve, counted) the last solved plan's next one."""
        self.solves += 1
        if plan is None:  # the fallback of the module text: the last solved plan, shifted
            self.failures += 1
            self.failure_statuses[status] = self.failure_statuses.get(status, 0) + 1
            self._age += 1
            return self._plan[min(self._age, len(self._plan) - 1)]
        self._plan, self._age = plan, 0
        return plan[0]

    def sync_counts(self) -> None:
        """The active-set path's counts (kept in ``period_state`` by ``controllers.mpc_period``, mpc's and
        full_mpc's) as ``SolveCounts``' attributes."""
        if self._solver is not None:
            return
        s = self.period_state
        self.solves, self.failures = int(s[mpc_period.SOLVES]), int(s[mpc_period.FAILURES])
        self.iterations_max, self.constrained = int(s[mpc_period.ITERATIONS_MAX]), int(s[mpc_period.CONSTRAINED])
        self.failure_statuses = {name: int(s[index]) for name, index in
                                 (("infeasible", mpc_period.N_INFEASIBLE),
                                  ("iteration limit reached", mpc_period.N_ITERATIONS)) if s[index]}

    def episode_metrics(self) -> dict:
        """metrics.json's ``mpc_*`` of the episode so far: solves, failures, the most iterations a solve took."""
        self.sync_counts()
        return {"mpc_solves": self.solves, "mpc_failed_solves": self.failures,
                "mpc_max_iterations": self.iterations_max, "mpc_constrained_periods": self.constrained}

    def episode_message(self) -> str:
        """Empty, or the failures in one line (``sim.suite.episode.attach_controller_metrics``)."""
        self.sync_counts()
        if not self.failures:
            return ""
        statuses = ", ".join(f"{status} {count}" for status, count in sorted(self.failure_statuses.items()))
        return (f"mpc: {self.failures} of {self.solves} QP solves failed ({statuses}); the last solved plan, "
                "shifted, ran instead")


@functools.lru_cache(maxsize=32)
def _built(p: MPCParams, period: float, decay: float):
    """(Condensed, the rate a period or None, the travels, OSQP's P, A and q, ``mpc_period.pack``'s vector) of
    the design: a sweep or a bus builds the same mpc many times (its expm's dominate). Read-only: copied where
    an instance changes them."""
    qp = condense(p, period, p.horizon, p.travel_stride, p.force_ref_n)
    rate = None if p.rate_limit_n_s is None else p.rate_limit_n_s * period
    travel = tuple(DEFAULT_TRAVEL_M if value is None else value
                   for value in (p.compression_travel_m, p.rebound_travel_m))
    matrix_p, matrix_a, q = qp_matrices(qp.uv, qp.tv, np.ones((1, 1)), qp.hessian_scale, p.travel_slack_weight, period,
                                        p.travel_ref_m, p.force_ref_n, rate is not None)
    gains = mpc_period.pack(qp.ux, qp.uw, qp.uv, qp.tx, qp.tw, matrix_a, matrix_p.diagonal(), q[p.horizon:], travel,
                            rate, p.force_ref_n, p.travel_ref_m, p.max_iterations, state_terms=(qp.qx, qp.qw),
                            estimator=(p.m1, p.m2, p.k2, decay))
    return qp, rate, travel, matrix_p, matrix_a, q, gains


class MPC(SolveCounts, LQR):
    """The constrained MPC of the module text (one quarter bus; a bus runs one per corner)."""

    Params = MPCParams
    vectorised = False  # one QP per instance
    design_name = "mpc"
    uses_preview = True
    without_preview = "the road ahead taken level (w = 0), the constraints kept"  # sim.suite.preview's warning

    def __init__(self, params, control_period_s, force_limit_n=None):
        super().__init__(params, control_period_s, force_limit_n)
        p, period = params, self.control_period_s
        # The unconstrained law: the discrete LQR of lqr.py's cost (the first move when nothing is active).
        self.gain = checked_design(self.design_name, params, lambda: sampled_gain_and_loop(p, period), discrete=True)
        self._qp, self._rate, self._travel, matrix_p, matrix_a, q, gains = _built(p, period, float(self._decay))
        self._q = q.copy()
        self.keep_unconstrained(matrix_a, np.ones((1, 1)), p.horizon)
        self._extension = {}  # beyond-horizon preview rates -> qe
        self._limit = np.nan if force_limit_n is None else float(force_limit_n)
        self._solver = None
        if p.solver == "active_set":
            self.gains = gains.copy()  # (its budget entry is set for the start check below)
        else:
            self.start_osqp(matrix_p, matrix_a, len(self._qp.points), time_limit=p.time_limit_s or 1e10)
        self.check_start("mpc", np.zeros(4), force_limit_n, p.time_limit_s or 1e10)

    def reset(self) -> None:
        super().reset()
        self.reset_solver(getattr(self, "_solver", None), self.params.horizon)  # (LQR.__init__ resets first)
        self._force = 0.0  # F_(k-1), N
        self.period_state = mpc_period.state_for(self.params.horizon)  # the active-set path's (controllers.mpc_period)

    def _road_rates(self, observation) -> np.ndarray:
        """The scan's road rates w_0 .. w_(N-1), m/s, re-registered by its age (empty without a sensor)."""
        scan = observation.get("road_preview")
        if scan is None or np.size(scan) < 2:
            return np.zeros(0)
        return scan_rates(np.ravel(scan), observation.get("road_preview_age_s", 0.0), self.control_period_s)[0]

    def _road_terms(self, rates):
        """(w, the H rates within the horizon, zero beyond the scan; the rates beyond it)."""
        h = self.params.horizon
        rates = np.asarray(rates, dtype=float).ravel()
        within = np.zeros(h)
        within[:min(h, len(rates))] = rates[:h]
        return within, rates[h:]

    def _beyond_term(self, beyond) -> np.ndarray:
        """The linear term of the road beyond the horizon (H,): qe @ beyond (``Condensed.extension``)."""
        if not len(beyond):
            return np.zeros(self.params.horizon)
        if len(beyond) not in self._extension:
            self._extension[len(beyond)] = self._qp.extension(len(beyond))
        return self._extension[len(beyond)] @ beyond

    def plan(self, x0, rates=(), last_force: float = 0.0):
        """The optimal force plan, N (shape (H,)), from state x0 = (x1, x2, x3, x4) with the road rates ahead
        (m/s; zero beyond them) and the last force; None when the solve fails. Also (its solver status)."""
        within, beyond = self._road_terms(rates)
        x0 = np.asarray(x0, dtype=float)
        if self._solver is not None:
            return self._solve(x0, within, beyond, float(last_force))
        return self.solve_period_plan(x0, within, self._beyond_term(beyond), np.full(1, float(last_force)))

    def _solve(self, x0, w, beyond, last_force):
        """OSQP: sets q, l, u for this state and road, solves; (the force plan, N, or None; OSQP's status)."""
        c, h = self._qp, self._qp.horizon
        q = c.qx @ x0 + c.qw @ w
        if len(beyond):
            q = q + self._beyond_term(beyond)
        self._q[:h] = q
        free = c.ux @ x0 + c.uw @ w  # the plan at v = 0, N
        return self.solve_bounded(free, c.tx @ x0 + c.tw @ w, np.full(1, last_force), lambda x: free + c.uv @ x[:h],
                                  self._q)

    def __call__(self, observation):
        x0 = np.array(self.state_estimate(observation), dtype=float)
        if self._solver is None:  # controllers.mpc_period: the compiled episode's law calls the same function
            within, beyond = self._road_terms(self._road_rates(observation))
            force = np.empty(1)
            mpc_period.period(self.gains, self.period_state, x0, within, self._beyond_term(beyond), self._limit, force)
            self._force = float(force[0])
            if type(self).clip is not Controller.clip:  # a subclass's own clip, after the period's (the library's)
                self._force = self.period_state[mpc_period.LAST] = self.clip(self._force)
            return self._force
        plan, status = self.plan(x0, self._road_rates(observation), self._force)
        force = float(self.next_force(plan, status))
        # The plan meets the hard limits to the solver's tolerance (eps x F_ref, ~0.5 N); the force applied meets
        # them exactly: projected on the rate's interval around the last force (which met the limit), then clipped.
        if self._rate is not None:
            force = min(max(force, self._force - self._rate), self._force + self._rate)
        self._force = self.clip(force)
        return self._force
