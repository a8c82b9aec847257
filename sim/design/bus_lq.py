"""The LQ limit on the half bus at 1 kHz, with the wheelbase delay in the design model (issue 22).

The rear wheel meets the front wheel's road m = wheelbase / (v T) periods later, so the road is not a white input
to the bus's states: a controller that has seen the front wheel's road knows the rear's m periods ahead. The
design model here carries that knowledge. Road: white velocity (ISO 8608 waviness 2, no band limits) held at its
mean over each control period T (the sampled road of ``controllers.preview_lqr``): w_k, i.i.d., variance
Phi / T with the two-sided intensity Phi = 2 pi^2 v Gd(n0) n0^2 (``sim.design.exact.road_mean_squares``'s).
Plant: ``sim.analysis.reference``'s half bus in the road-relative coordinates of
``controllers.mpc_coupled_preview`` (x = (q - S W, q'), x' = A x + B F + E W'; two wheels always lie on a
plane, so no warp term), sampled with F, the front rate w_f and the rear rate w_r held over the period, the
cost ``controllers.full_lqr``'s quadratic cost (by default the sum over the corners of the quarter-bus LQ terms)
integrated exactly over it (Van Loan, ``controllers.preview_lqr.sampled``).

Augmented state X_k = (x_k, l_k), l a line of the front's rates: l_i = w_(k+N-1-i), i = 0 .. N+m-1 (N: the
front scan's preview samples; the bound has N = 0, the line then the last m rates). The front's rate of period
k is l_(N-1) (N >= 1) or the new white input (N = 0), the rear's l_(N-1+m); the new rate w_(k+N) enters at
l_0. The discrete LQR on (X, F) (scipy's DARE) gives J*: the least stationary cost, per second, of any causal
controller whose information is the bus's state history (which reveals the front's past rates): full_lqr, the
per-corner laws, the skyhooks. With N > 0 it is the optimum of a controller that also scans N samples ahead of
the front wheel, and falls below J*. ``law_cost`` evaluates any linear law F = -K X by the Lyapunov equation
of the closed loop (an independent route to J*). The compared laws take the states ideally measured (their
estimators left out): full_lqr's gain on x, each corner's lqr gain (or preview LQR's, with its own scan) on
its corner's (d, Y1', t, Y2'), the skyhook's -c_sky Y1'.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import linalg

from controllers.full_lqr import FullLQRParams, design
from controllers.mpc_coupled_preview import design_model
from controllers.preview_lqr import sampled
from sim.design import exact as ex


@dataclasses.dataclass(frozen=True)
class LineModel:
    """The sampled half bus with the front road's line (module text): X_(k+1) = A X + B F + G w."""

    a: np.ndarray  # (n + L) square
    b: np.ndarray  # (n + L, corners)
    g: np.ndarray  # (n + L,)
    q: np.ndarray  # the per-period cost's X-block
    r: np.ndarray  # its F-block
    n: np.ndarray  # its X-F cross block
    constant: float  # the new rate's own per-period cost, E[w^2] times its weight (N = 0; else 0)
    variance: float  # E[w_k^2], (m/s)^2
    period_s: float
    states: int  # n: the bus's states
    delay: int  # m periods
    preview: int  # N samples
    front: int  # the front and rear station indices
    rear: int
    pieces: tuple  # (Ad, [Bd, Ed_f, Ed_r], the per-period cost over (x, F, w_f, w_r)): the bus's own sampled model


def wheelbase_delay(vehicle, speed_m_s: float, period_s: float) -> int:
    """m = wheelbase / (v T) of the half bus ``vehicle`` (``delay_periods``)."""
    xs = [s.x_m for s in vehicle.stations]
    if len(xs) != 2:
        raise ValueError(f"the line model is the half bus's (two stations), not {len(xs)}")
    return delay_periods(max(xs) - min(xs), speed_m_s, period_s)


def delay_periods(wheelbase_m: float, speed_m_s: float, period_s: float) -> int:
    """m = wheelbase / (v T), refused unless an integer to 1e-9 (the line's delay must be whole periods)."""
    periods = wheelbase_m / (speed_m_s * period_s)
    if abs(periods - round(periods)) > 1e-9 * periods or round(periods) < 1:
        raise ValueError(f"wheelbase / (v T) = {periods:.6g} periods at {speed_m_s:g} m/s: not a whole number >= 1; "
                         "allowed: a speed that makes it one (6 m at 20 m/s: 300)")
    return int(round(periods))


def road_variance(road_class: str, speed_m_s: float, period_s: float) -> float:
    """E[w_k^2] of the white velocity's mean over a period: Phi / T, Phi = 2 pi^2 v Gd(n0) n0^2."""
    phi = 2.0 * math.pi**2 * speed_m_s * ex.class_gd_m3(road_class) * ex.N0_CYCLES_M**2
    return phi / period_s


def road_relative(vehicle, params: FullLQRParams):
    """(A, B, E, Q, R, N, G) of full_lqr's model and cost in x = (q - S W, q') (module text)."""
    a, b, q, r, cross, g = design(vehicle, params)
    e, warp = design_model(vehicle, np.linalg.pinv(g))
    if warp > 1e-9:
        raise ValueError(f"the road's warp enters the model ({warp:.3g}): the line model is the half bus's")
    return a, b, e, q, r, cross, g


def line_model(vehicle, params: FullLQRParams, speed_m_s: float, period_s: float, road_class: str = "C",
               preview: int = 0) -> LineModel:
    """The ``LineModel`` of ``vehicle`` (the half bus) at ``speed_m_s`` with an N = ``preview`` front scan."""
    delay = wheelbase_delay(vehicle, speed_m_s, period_s)
    xs = [s.x_m for s in vehicle.stations]
    front, rear = int(np.argmax(xs)), int(np.argmin(xs))
    a, b, e, q, r, cross, _ = road_relative(vehicle, params)
    nx, nf = b.shape
    inputs = np.hstack([b, e[:, [front]], e[:, [rear]]])  # (F, w_f, w_r), each held over the period
    # The rates carry no weight of their own, but the state's response to them within the period does: Van Loan
    # gives the per-period cost over (x, F, w_f, w_r) whole.
    ad, bd_all, qd, rd_all, nd_all = sampled(a, inputs, q, linalg.block_diag(r, np.zeros((2, 2))),
                                             np.hstack([cross, np.zeros((nx, 2))]), period_s)
    size = delay + preview
    big = nx + size
    lf = preview - 1 if preview else None  # the front rate's line index (None: the new input itself)
    lr = preview - 1 + delay  # the rear's

    def select(index):  # the row picking a rate out of the period's variables (X, F, w_new)
        row = np.zeros(big + nf + 1)
        row[nx + index if index is not None else big + nf] = 1.0
        return row

    lift = np.zeros((nx + nf + 2, big + nf + 1))  # (x, F, w_f, w_r) from (X, F, w_new)
    lift[:nx, :nx] = np.eye(nx)
    lift[nx:nx + nf, big:big + nf] = np.eye(nf)
    lift[nx + nf] = select(lf)
    lift[nx + nf + 1] = select(lr)
    full = np.block([[qd, nd_all], [nd_all.T, rd_all]])
    cost = lift.T @ full @ lift
    step = np.zeros((big, big + nf + 1))
    step[:nx, :nx] = ad
    step[:nx] += np.outer(bd_all[:, nf], select(lf)) + np.outer(bd_all[:, nf + 1], select(lr))
    step[:nx, big:big + nf] += bd_all[:, :nf]
    step[nx, big + nf] = 1.0  # l_0 <- the new rate
    step[nx + 1:big, nx:big - 1] += np.eye(size - 1)  # the line shifts
    variance = road_variance(road_class, speed_m_s, period_s)
    return LineModel(a=step[:, :big], b=step[:, big:big + nf], g=step[:, big + nf], q=cost[:big, :big],
                     r=cost[big:big + nf, big:big + nf], n=cost[:big, big:big + nf],
                     constant=float(cost[-1, -1]) * variance, variance=variance, period_s=period_s, states=nx,
                     delay=delay, preview=preview, front=front, rear=rear, pieces=(ad, bd_all, full))


def optimum(model: LineModel) -> tuple[float, np.ndarray]:
    """(J* per second, K of F = -K X): the discrete LQR of the line model (scipy's DARE)."""
    p = linalg.solve_discrete_are(model.a, model.b, model.q, model.r, s=model.n)
    k = np.linalg.solve(model.r + model.b.T @ p @ model.b, model.b.T @ p @ model.a + model.n.T)
    g = model.g.reshape(model.g.shape[0], -1)  # a column per white input (the full bus: a line each)
    return (model.variance * float(np.trace(g.T @ p @ g)) + model.constant) / model.period_s, k


def law_cost(model: LineModel, gain: np.ndarray) -> float:
    """The stationary cost per second of F = -gain X (Lyapunov: Sigma = Ac Sigma Ac' + G G' var); inf if unstable."""
    closed = model.a - model.b @ gain
    if np.max(np.abs(np.linalg.eigvals(closed))) >= 1.0:
        return math.inf
    g = model.g.reshape(model.g.shape[0], -1)
    sigma = linalg.solve_discrete_lyapunov(closed, model.variance * g @ g.T)
    weight = model.q - model.n @ gain - gain.T @ model.n.T + gain.T @ model.r @ gain
    return (float(np.sum(weight * sigma)) + model.constant) / model.period_s


def padded(model: LineModel, vehicle_gain: np.ndarray) -> np.ndarray:
    """A gain on the bus's states x alone, with zeros on the line."""
    gain = np.zeros((vehicle_gain.shape[0], model.a.shape[0]))
    gain[:, :model.states] = vehicle_gain
    return gain


def corner_states(vehicle, params: FullLQRParams, station: int) -> np.ndarray:
    """(4, n): the corner's lqr state (d, Y1', t, Y2') as rows over x = (q - S W, q')."""
    *_, g = road_relative(vehicle, params)
    nq = g.shape[1]
    corners = len(vehicle.stations)
    rows = np.zeros((4, 2 * nq))
    rows[0, :nq] = g[station]  # d_c = G_d x_q
    rows[1, nq:] = g[station]
    rows[1, nq + nq - corners + station] = 0.0  # Y1_c' = body rows of the travel row, on q'
    rows[2, :nq] = g[corners + station]  # t_c = G_t x_q
    rows[3, nq + nq - corners + station] = 1.0  # Y2_c'
    return rows


def corner_law(model: LineModel, vehicle, params: FullLQRParams, corner_gain, feedforward=None) -> np.ndarray:
    """The gain on X of each corner's F_c = -corner_gain . (d, Y1', t, Y2')_c - sum_j Kf_j w_c,(k+j), w_c its own
    road's rates (the front's line read m periods later for the rear); ``feedforward`` Kf (N,) or None."""
    gain = np.zeros((len(vehicle.stations), model.a.shape[0]))
    for station in range(len(vehicle.stations)):
        gain[station, :model.states] = np.asarray(corner_gain) @ corner_states(vehicle, params, station)
        if feedforward is not None:
            lag = 0 if station == model.front else model.delay
            for j, kf in enumerate(feedforward):  # w_(k+j) of the front is l_(N-1-j); the rear's m further
                gain[station, model.states + model.preview - 1 - j + lag] = kf
    return gain


def frequency_cost(model: LineModel, gain: np.ndarray, points: int = 2**15) -> float:
    """``law_cost`` by another route: the bus's own sampled model (no line states) driven by the front's rates
    w(z) and the rear's z^-m w(z), the law's line gains as the delays z^(N-1-i) they stand for, the per-period
    cost sigma^2 / (2 pi) int v(e^jt)^H C v(e^jt) dt, v = (x, F, 1, z^-m) per unit w (the trapezoid rule on
    ``points`` uniform angles: exact to rounding for a loop whose poles lie off the unit circle by >> 2 pi /
    points)."""
    ad, inputs, full = model.pieces
    nx, nf = model.states, model.b.shape[1]
    bd, ef, er = inputs[:, :nf], inputs[:, nf], inputs[:, nf + 1]
    kx, kl = gain[:, :nx], gain[:, nx:]
    theta = 2.0 * np.pi * np.arange(points) / points
    z = np.exp(1j * theta)
    lags = model.preview - 1 - np.arange(kl.shape[1])  # l_i is w z^(N-1-i)
    line = (z[:, None] ** lags[None, :]) @ kl.T  # (points, nf): sum_i K_l,i z^(N-1-i)
    rear = z ** -model.delay
    drive = ef[None, :] + rear[:, None] * er[None, :] - line @ bd.T  # (points, nx)
    closed = ad - bd @ kx
    x = np.linalg.solve(z[:, None, None] * np.eye(nx) - closed, drive[:, :, None])[:, :, 0]
    force = -x @ kx.T - line
    v = np.hstack([x, force, np.ones((points, 1)), rear[:, None]])
    per_period = np.mean(np.real(np.einsum("pi,ij,pj->p", v.conj(), full, v))) * model.variance
    return float(per_period) / model.period_s


def vehicle_law_cost(model: LineModel, vehicle_gain: np.ndarray) -> float:
    """The cost per second of F = -K x, a law on the bus's states alone (N = 0), in closed form on the bus's own
    states: x_k = sum_j h_j w_(k-1-j), h_j = Ac^j Ed_f + [j >= m] Ac^(j-m) Ed_r, so E[x x'] / sigma^2 =
    L(Ef Ef' + Er Er') + Ac^m Y + (Ac^m Y)', Y = Ac Y Ac' + Ef Er' (Stein equations of the bus's size), and
    E[x w_r] = E[x_k w_(k-m)] = sigma^2 Ac^(m-1) Ef; the new rate w_f is independent of x."""
    if model.preview:
        raise ValueError("vehicle_law_cost is the N = 0 model's")
    ad, inputs, full = model.pieces
    nx, nf = model.states, model.b.shape[1]
    bd, ef, er = inputs[:, :nf], inputs[:, nf], inputs[:, nf + 1]
    closed = ad - bd @ vehicle_gain
    if np.max(np.abs(np.linalg.eigvals(closed))) >= 1.0:
        return math.inf
    power = np.linalg.matrix_power(closed, model.delay)
    cross = linalg.solve_discrete_lyapunov(closed, np.outer(ef, er))
    sigma = linalg.solve_discrete_lyapunov(closed, np.outer(ef, ef) + np.outer(er, er)) + power @ cross \
        + (power @ cross).T
    x_rear = np.linalg.matrix_power(closed, model.delay - 1) @ ef
    lift = np.vstack([np.eye(nx), -vehicle_gain])  # (x, F) from x
    xf = lift.T @ full[:nx + nf, :nx + nf] @ lift
    per_unit = (float(np.sum(xf * sigma)) + 2.0 * float(x_rear @ lift.T @ full[:nx + nf, nx + nf + 1])
                + full[nx + nf, nx + nf] + full[nx + nf + 1, nx + nf + 1])
    return per_unit * model.variance / model.period_s


def vehicle_optimum(model: LineModel) -> np.ndarray:
    """K of the discrete full-state LQR of the bus alone (its sampled model and cost, the line left out): the
    optimum were the two wheels' roads independent white rates."""
    ad, inputs, full = model.pieces
    nx, nf = model.states, model.b.shape[1]
    bd, q, r, n = inputs[:, :nf], full[:nx, :nx], full[nx:nx + nf, nx:nx + nf], full[:nx, nx:nx + nf]
    p = linalg.solve_discrete_are(ad, bd, q, r, s=n)
    return np.linalg.solve(r + bd.T @ p @ bd, bd.T @ p @ ad + n.T)
