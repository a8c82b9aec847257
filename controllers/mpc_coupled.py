"""``full_mpc``: the whole-vehicle constrained MPC, ``full_lqr``'s design model and cost under the corners' limits.

Design model and cost: ``controllers.full_lqr``'s (the reference's 7-DOF, half bus 4-DOF, quarter bus 2-DOF
model, road held level; its Bryson references), sampled at the control period with the forces held (ZOH) and
the cost integrated exactly over each period (Van Loan, as ``preview_lqr`` samples lqr's), over ``horizon``
periods with the DARE terminal cost. The state estimate is full_lqr's (``FullLQR.measured``, q from the
suspension deflections and the estimated tyre deflections). Constraints, as ``controllers.mpc``'s per corner:
|F_c| within the actuator's force limit and |F_c,k - F_c,k-1| within rate T (hard), each corner's suspension
travel within the rattle space at every ``travel_stride``-th predicted step (soft, one slack per corner and
point).

Road preview (``controllers.mpc_coupled_preview``): with a scan in the observation (``sim.suite.preview``, one per
corner), the model is written in the estimate's road-relative coordinates, the road rates within the horizon
enter the plan and those beyond it the terminal cost, as ``controllers.mpc``'s; with no constraint active the
first move is then the whole-vehicle preview LQR's (tests/test_mpc_coupled_preview.py). Each corner's scan is
used as delivered: the rear wheels' share of the front wheels' road a wheelbase later is the sensor's
(``preview.rear: wheelbase`` or ``both``), not re-derived here. Without a scan the QP is the level-road one,
unchanged.

The moves are pre-stabilised by the discrete LQR gain K, F_k = -K x_k + v_k: by the DARE the cost is
x_0' P x_0 + sum_k v_k' (Rd + Bd'P Bd) v_k, the Hessian block diagonal (4 x 4 blocks on the full bus; checked
when built), and the linear term zero: with no constraint active the optimum is v = 0, the first move the
discrete full-state LQR's -K x (tests/test_mpc_coupled.py). Solve budget, fallback (the last solved plan
shifted), counts in metrics.json and the message: ``controllers.mpc``'s, the same keys.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
from scipy import linalg

from controllers.base import Controller
from controllers.full_lqr import FullLQR, FullLQRParams, design
from controllers.lqr import checked_design
from controllers.mpc import DEFAULT_TRAVEL_M, SOLVERS, ConstraintKeys, SolveCounts
from controllers.mpc_coupled_estimate import estimate
from controllers.mpc_coupled_estimate import pack as pack_estimator
from controllers.mpc_coupled_estimate import state_for as estimator_state
from controllers.mpc_coupled_preview import design_model, road_terms, sampled_road
from controllers.mpc_period import LAST, pack, period, state_for, whitening
from controllers.mpc_qp import qp_matrices
from controllers.preview_lqr import sampled, scan_rates

_SENSORS = ("suspension_deflection", "suspension_velocity", "wheel_acceleration", "wheel_velocity")


@dataclasses.dataclass(frozen=True)
class FullMPCParams(ConstraintKeys, FullLQRParams):
    """``FullLQRParams`` (the cost) and the keys of ``controllers.mpc.MPCParams`` that apply (module text)."""

    max_iterations: int = 1000  # osqp: mpc's 200 is too few here with a rate limit: 475 on the pothole (tests)
    solver: str = "active_set"  # or osqp (controllers.mpc's MPCParams.solver)

    def __post_init__(self):
        self.check_counts(200)
        if self.solver not in SOLVERS:
            raise ValueError(f"solver: {self.solver!r}; allowed: {', '.join(SOLVERS)}")
        super().__post_init__()  # every other number > 0 (or null), roll_angle


class FullMPC(SolveCounts, FullLQR):
    """The constrained whole-vehicle MPC of the module text."""

    Params = FullMPCParams
    name = "full_mpc"
    uses_preview = True
    without_preview = "the road ahead taken level, the constraints kept"  # sim.suite.preview's warning

    def __init__(self, params, control_period_s, force_limit_n=None, bus=None):
        super().__init__(params, control_period_s, force_limit_n, bus)
        p, period = params, self.control_period_s
        a, b, g, ad, bd, qd, rd, nd, riccati, gain, road_input, self.warp_share, ed = _sampled_design(
            self.name, self.vehicle, p, period, self.position_map.tobytes(), self.position_map.shape)
        n, m = g.shape[1], len(self.corners)
        self.gain = gain.copy()  # the unconstrained law: the discrete full-state LQR (sim.frequency's form)
        self.position_gain, self.velocity_gain = gain[:, :n] @ self.position_map, gain[:, n:]
        travel_rows = np.hstack([g[:m], np.zeros((m, n))])
        self._qp = c = _condense(ad, bd, qd, rd, nd, riccati, gain, travel_rows, p.horizon, p.travel_stride,
                                 p.force_ref_n)
        self._rate = None if p.rate_limit_n_s is None else p.rate_limit_n_s * period
        self._travel = tuple(DEFAULT_TRAVEL_M if value is None else value
                             for value in (p.compression_travel_m, p.rebound_travel_m))
        self._road = road_terms(ad, bd, ed, qd, rd, nd, riccati, gain, travel_rows, p.horizon, c.points,
                                p.force_ref_n, c.scale)
        self._extension = {}  # periods of rates beyond the horizon -> qe (the active set's: transformed)
        self._limit = np.nan if force_limit_n is None else float(force_limit_n)
        self._solver = None
        if p.solver == "active_set":  # controllers.mpc_period: y = whitening^-1 v~, Hessian 2 I
            self._whitening = white = whitening(c.hessian, p.horizon)
            uv, tv, hessian = c.uv @ white, c.tv @ white, np.eye(m)
        else:
            uv, tv, hessian = c.uv, c.tv, c.hessian
        matrix_p, matrix_a, self._q = qp_matrices(uv, tv, hessian, c.scale, p.travel_slack_weight, period,
                                                  p.travel_ref_m, p.force_ref_n, self._rate is not None)
        self.keep_unconstrained(matrix_a, hessian, p.horizon * m)
        if p.solver == "active_set":
            self.gains = pack(c.ux, self._road.uw, uv, c.tx, self._road.tw, matrix_a, matrix_p.diagonal(),
                              self._q[p.horizon * m:], self._travel, self._rate, p.force_ref_n, p.travel_ref_m,
                              p.max_iterations, forces=m)
        else:
            self.start_osqp(matrix_p, matrix_a, len(c.tx))
        self._q_road = self._q.copy()  # q with the road's linear term (self._q: the level road's)
        self.estimator = pack_estimator(self._m2, self._k1, self._c1, self._k2, self._decay, self.position_map,
                                        len(self.body_dofs))  # controllers.mpc_coupled_estimate
        self.check_start(self.name, np.zeros(2 * n), force_limit_n)

    def reset(self) -> None:
        super().reset()
        h, m = self.params.horizon, len(self.corners)
        self.reset_solver(getattr(self, "_solver", None), (h, m))
        self.period_state = state_for(h, m, estimator=False)  # the active-set path's (controllers.mpc_period)
        self.estimator_state = estimator_state(m)  # its estimator's (controllers.mpc_coupled_estimate)

    def _moves_term(self, within, beyond) -> np.ndarray:
        """The moves' linear term q_v of the road (scaled; the active set's: transformed, module text there)."""
        m = len(self.corners)
        if len(beyond) and len(beyond) not in self._extension:
            extension = self._road.extension(len(beyond) // m)
            self._extension[len(beyond)] = extension if self._solver is not None else self._whitening.T @ extension
        if self._solver is not None:
            return self._road.qw @ within + (self._extension[len(beyond)] @ beyond if len(beyond) else 0.0)
        if not hasattr(self, "_qw_white"):
            self._qw_white = self._whitening.T @ self._road.qw
        term = self._qw_white @ within
        return term + self._extension[len(beyond)] @ beyond if len(beyond) else term

    def plan(self, x0, last_force=None, rates=None):
        """The force plan (H, corners), N, from x0 = (q, q') and the last forces; None when the solve fails.
        Also (the solver's status). ``rates``: the road rates ahead, (corners, N) m/s, zero beyond them; None:
        the level road's QP (no preview)."""
        c, p = self._qp, self.params
        h, m = p.horizon, len(self.corners)
        last = np.zeros(m) if last_force is None else np.asarray(last_force, dtype=float)
        x0 = np.asarray(x0, dtype=float)
        within, beyond = self._split(rates) if rates is not None else (np.zeros(h * m), np.zeros(0))
        moves = self._moves_term(within, beyond) if rates is not None else np.zeros(h * m)
        if self._solver is None:
            plan, status = self.solve_period_plan(x0, within, moves, last)
            return (None if plan is None else plan.reshape(h, m)), status
        free, travel = c.ux @ x0, c.tx @ x0  # the plan at v = 0, N, (H m,)
        q = self._q  # the level road's: OSQP keeps the last q it was given, maybe a preview call's
        if rates is not None:
            free, travel = free + self._road.uw @ within, travel + self._road.tw @ within
            q = self._q_road
            q[:h * m] = moves
        return self.solve_bounded(free, travel, last, lambda x: (free + c.uv @ x[:h * m]).reshape(h, m), q)

    def _split(self, rates):
        """(w within the horizon, H c; w beyond it), time-major, from rates (corners, N)."""
        h = self.params.horizon
        rates = np.asarray(rates, dtype=float).reshape(len(self.corners), -1)
        within = np.zeros((h, len(self.corners)))
        within[:min(h, rates.shape[1])] = rates[:, :h].T
        return within.ravel(), rates[:, h:].T.ravel()

    def __call__(self, observation):
        if self._solver is None:  # the estimate in numba (controllers.mpc_coupled_estimate), as a compiled episode's
            m, state = len(self.corners), self.estimator_state
            x0 = np.empty(self.position_map.shape[0] + len(self.body_dofs) + m)
            estimate(self.estimator, state, self.period_state[LAST:LAST + m],
                     *(np.asarray(observation[key], dtype=float) for key in _SENSORS),
                     np.array(self.body_rates(observation)), float(observation["roll"]) if self.roll_from_gyro else 0.0,
                     x0)
            self._tyre_force, self.tyre_deflection_estimate = state[1:1 + m].copy(), state[1 + m:].copy()
        else:
            positions, velocities = self.measured(observation)
            x0 = np.concatenate([self.position_map @ positions, velocities])
        scan = observation.get("road_preview")
        rates = None if scan is None or np.shape(scan)[-1] < 2 else scan_rates(
            scan, observation.get("road_preview_age_s", 0.0), self.control_period_s)
        if self._solver is None:  # controllers.mpc_period: a compiled episode's law calls the same function
            h, m = self.params.horizon, len(self.corners)
            within, beyond = self._split(rates) if rates is not None else (np.zeros(h * m), np.zeros(0))
            moves = self._moves_term(within, beyond) if rates is not None else within
            force = np.empty(m)
            period(self.gains, self.period_state, x0, within, moves, self._limit, force)
            if type(self).clip is not Controller.clip:  # a subclass's own clip, after the period's (the library's)
                force = self.period_state[LAST:LAST + m] = np.asarray(self.clip(force), dtype=float)
            self._force = force
            return force
        plan, status = self.plan(x0, self._force, rates)
        force = self.next_force(plan, status)
        if self._rate is not None:  # exactly within the hard limits (controllers.mpc)
            force = np.minimum(np.maximum(force, self._force - self._rate), self._force + self._rate)
        self._force = np.asarray(self.clip(force), dtype=float)
        return self._force


@functools.lru_cache(maxsize=16)
def _sampled_design(name, vehicle, params, period, position_map, shape) -> tuple:
    """(A, B, G, the sampled Ad, Bd, Qd, Rd, Nd, the DARE's P, its gain K, the road's E, warp share, Ed) of
    ``FullMPC``: the exponentials and the Riccati solve, once per vehicle, parameters, period and position map
    (its bytes and shape) in a process (~40 ms on a busy machine, a third of a quarter-bus episode); read-only.
    A refused design raises each time."""
    a, b, q, r, cross, g = design(vehicle, params)
    ad, bd, qd, rd, nd = sampled(a, b, q, r, cross, period)
    solution = {}

    def solve():
        solution["riccati"] = riccati = linalg.solve_discrete_are(ad, bd, qd, rd, s=nd)
        gain = np.linalg.solve(rd + bd.T @ riccati @ bd, bd.T @ riccati @ ad + nd.T)
        return gain, ad - bd @ gain

    gain = checked_design(name, params, solve, discrete=True)
    road_input, warp_share = design_model(vehicle, np.frombuffer(position_map).reshape(shape))
    ed = sampled_road(a, b, road_input, period)
    matrices = (a, b, g, ad, bd, qd, rd, nd, solution["riccati"], gain, road_input)
    for matrix in matrices:
        matrix.flags.writeable = False
    ed.flags.writeable = False
    return (*matrices, warp_share, ed)


@dataclasses.dataclass
class _Condensed:
    ux: np.ndarray  # (H m, 2n): the plan at v = 0 per unit state, F = ux x0 + uv v~
    uv: np.ndarray  # (H m, H m), N per v~
    points: np.ndarray  # the travel points' step indices (x_(k+1) for k in points)
    tx: np.ndarray  # (M c, 2n): the travel at the points, m, t = tx x0 + tv v~
    tv: np.ndarray
    hessian: np.ndarray  # (m, m): Rd + Bd'P Bd, F_ref^2 times, divided by its mean diagonal (the cost's unit)
    scale: float  # that mean diagonal, F_ref^2 (Rd + Bd'P Bd)


def _condense(ad, bd, qd, rd, nd, riccati, gain, travel_rows, horizon, stride, force_ref) -> _Condensed:
    n, m = bd.shape
    h = horizon
    size = h * m + n  # z = (v, x0)
    ac = ad - bd @ gain
    states = np.zeros((h + 1, n, size))
    states[0, :, h * m:] = np.eye(n)
    for k in range(h):
        states[k + 1] = ac @ states[k]
        states[k + 1, :, k * m:(k + 1) * m] += bd
    forces = -np.einsum("ij,kjz->kiz", gain, states[:h])
    for k in range(h):
        forces[k, :, k * m:(k + 1) * m] += np.eye(m)
    hessian = rd + bd.T @ riccati @ bd
    cost = np.zeros((h * m, h * m))  # the v-block of J (the DARE identity: kron(I, hessian))
    for k in range(h):
        x, f = states[k][:, :h * m], forces[k][:, :h * m]
        cross = x.T @ nd @ f
        cost += x.T @ qd @ x + cross + cross.T + f.T @ rd @ f
    cost += states[h][:, :h * m].T @ riccati @ states[h][:, :h * m]
    deviation = np.abs(cost - np.kron(np.eye(h), hessian)).max() / np.abs(hessian).max()
    if not deviation < 1e-8:
        raise ArithmeticError(f"the pre-stabilised Hessian is not block diagonal (deviation {deviation:.1e})")
    points = np.arange(min(stride, h) - 1, h, stride)
    if points[-1] != h - 1:
        points = np.append(points, h - 1)
    travel = np.einsum("ci,kiz->kcz", travel_rows, states[points + 1]).reshape(-1, size)
    flat = forces.reshape(h * m, size)
    scale = float(np.mean(np.diag(hessian))) * force_ref ** 2
    return _Condensed(ux=flat[:, h * m:], uv=flat[:, :h * m] * force_ref, points=points, tx=travel[:, h * m:],
                      tv=travel[:, :h * m] * force_ref, hessian=hessian * force_ref ** 2 / scale, scale=scale)

