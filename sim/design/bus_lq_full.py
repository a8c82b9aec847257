"""The LQ limit on the full bus at 1 kHz: two tracks, each front wheel's road in its own delay line (issue 22).

``sim.design.bus_lq``'s model with a line per track (left, right; the two front rates independent white, or one
line for both: the coherent road). The full bus has one thing the half bus has not: four wheels need not lie on
a plane, and the road's warp omega = u'W / u'u (u orthogonal to the planes a + b x + c y over the four wheels)
acts on the road-relative states (``controllers.mpc_coupled_preview``'s D W) and on the travels and tyre
deflections the cost weighs. With the rear wheel's height the front's m periods old, u'W = sum over the tracks of
u_front (W_front,k - W_front,k-m) = u_front T (the sum of the track's line), a window sum: stationary, and known
from the lines. It is sampled as a state of its own (omega' = u'w / u'u, held rates) and then written as that
sum. The cost: full_lqr's terms (``controllers.full_lqr.design``'s weights) on the true travels, tyre
deflections and body accelerations, the warp's share included.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

from controllers.full_lqr import FullLQRParams, modal_references
from controllers.preview_lqr import sampled
from sim.analysis import reference
from sim.design.bus_lq import LineModel, delay_periods, road_variance


def tracks(vehicle) -> list[tuple[int, int]]:
    """[(front, rear) station indices per track], left first: stations paired by y, front the larger x."""
    by_side = {}
    for i, s in enumerate(vehicle.stations):
        by_side.setdefault(round(s.y_m, 9), []).append(i)
    pairs = []
    for y in sorted(by_side, reverse=True):
        pair = sorted(by_side[y], key=lambda i: -vehicle.stations[i].x_m)
        if len(pair) != 2:
            raise ValueError(f"the track at y = {y:g} m has {len(pair)} wheels, not 2")
        pairs.append((pair[0], pair[1]))
    return pairs


def outputs(vehicle, params: FullLQRParams):
    """(A_e, B_e, C_e, D_e, weights, u): x_e = (x_rel, omega), inputs (F, w per station); z = C_e x_e + D_e F with
    z = (body accelerations, travels, tyre deflections), J = z' diag(weights) z + F'F / F_r^2; u the warp
    direction over the stations (module text)."""
    if params.roll_ref_rad is not None:
        raise ValueError("roll_ref_rad: the line model has full_lqr's default terms only (null roll_ref_rad)")
    a, b_w, b_wd, b_f = reference.state_matrices(vehicle)
    eq = reference.equations(vehicle)
    n, nb, nc = len(eq.coordinates), eq.body_coordinates, len(eq.stations)
    g = np.zeros((2 * nc, n))  # (d, t) = G q - (0, W)
    for i, station in enumerate(vehicle.stations):
        g[i, :nb] = [1.0, -station.x_m, station.y_m][:nb]
        g[i, nb + i] = -1.0
        g[nc + i, nb + i] = 1.0
    s = np.linalg.pinv(g)[:, nc:]
    planes = np.array([[1.0, st.x_m, st.y_m] for st in vehicle.stations])
    u = linalg.null_space(planes.T)[:, 0]  # the warp direction (one for four wheels)
    warp_w = u / (u @ u)  # W = (planar part) + u omega, omega = u'W / u'u
    e = b_wd.copy()
    e[:n] -= s
    d = b_w + a[:, :n] @ s
    a_e = np.zeros((2 * n + 1, 2 * n + 1))
    a_e[:2 * n, :2 * n], a_e[:2 * n, 2 * n] = a, d @ u
    b_e = np.zeros((2 * n + 1, 2 * nc))
    b_e[:2 * n, :nc], b_e[:2 * n, nc:], b_e[2 * n, nc:] = b_f, e, warp_w
    rows = nb + 2 * nc
    c_e = np.zeros((rows, 2 * n + 1))
    d_e = np.zeros((rows, nc))
    c_e[:nb, :2 * n], c_e[:nb, 2 * n], d_e[:nb] = a[n:n + nb], d[n:n + nb] @ u, b_f[n:n + nb]
    c_e[nb:, :n] = g  # d = G_d q = G_d x_q + G_d S W; t = G_t x_q + (G_t S - I) W: the warp's share below
    c_e[nb:, 2 * n] = (g @ s - np.vstack([np.zeros((nc, nc)), np.eye(nc)])) @ u
    weights = np.concatenate([1.0 / np.square(modal_references(vehicle, params)),
                              np.full(nc, params.travel_ref_m**-2.0), np.full(nc, params.tyre_ref_m**-2.0)])
    return a_e, b_e, c_e, d_e, weights, u


def full_line_model(vehicle, params: FullLQRParams, speed_m_s: float, period_s: float, road_class: str = "C",
                    coherent: bool = False) -> LineModel:
    """The full bus's ``LineModel``: a line of m rates per track (``coherent``: one line for both tracks); ``g``
    then has a column per line's new rate."""
    pairs = tracks(vehicle)
    wheelbases = [vehicle.stations[front].x_m - vehicle.stations[rear].x_m for front, rear in pairs]
    if max(wheelbases) - min(wheelbases) > 1e-9 * max(wheelbases):
        raise ValueError(f"the tracks' wheelbases differ: {wheelbases} m")
    delay = delay_periods(wheelbases[0], speed_m_s, period_s)
    a_e, b_e, c_e, d_e, weights, u = outputs(vehicle, params)
    ne, nc = a_e.shape[0], b_e.shape[1] // 2
    nx = ne - 1
    q = c_e.T @ (weights[:, None] * c_e)
    r = d_e.T @ (weights[:, None] * d_e) + np.eye(nc) / params.force_ref_n**2
    cross = c_e.T @ (weights[:, None] * d_e)
    zeros = np.zeros((ne, nc))
    ad, bd, qd, rd, nd = sampled(a_e, b_e, q, linalg.block_diag(r, np.zeros((nc, nc))), np.hstack([cross, zeros]),
                                 period_s)
    lines = 1 if coherent else len(pairs)
    big = nx + lines * delay
    width = big + nc + lines  # the period's variables (X, F, the lines' new rates)
    lift = np.zeros((ne + 2 * nc, width))  # (x_rel, omega, F, w per station) from them
    lift[:nx, :nx] = np.eye(nx)
    lift[ne:ne + nc, big:big + nc] = np.eye(nc)
    for track, (front, rear) in enumerate(pairs):
        line = 0 if coherent else track
        start = nx + line * delay
        if abs(u[front] + u[rear]) > 1e-9:
            raise ValueError("the warp does not pair each track's front and rear wheel")
        lift[nx, start:start + delay] += u[front] * period_s / (u @ u)  # omega: the window sums
        lift[ne + nc + front, big + nc + line] = 1.0  # the front's rate: the line's new one
        lift[ne + nc + rear, start + delay - 1] = 1.0  # the rear's: the line's oldest
    full = np.block([[qd, nd], [nd.T, rd]])
    cost = lift.T @ full @ lift
    step = np.zeros((big, width))
    step[:nx] = np.hstack([ad[:nx], bd[:nx]]) @ lift
    for line in range(lines):
        start = nx + line * delay
        step[start, big + nc + line] = 1.0
        step[start + 1:start + delay, start:start + delay - 1] += np.eye(delay - 1)
    variance = road_variance(road_class, speed_m_s, period_s)
    new = slice(big + nc, width)
    return LineModel(a=step[:, :big], b=step[:, big:big + nc], g=step[:, new], q=cost[:big, :big],
                     r=cost[big:big + nc, big:big + nc], n=cost[:big, big:big + nc],
                     constant=float(np.trace(cost[new, new])) * variance, variance=variance, period_s=period_s,
                     states=nx, delay=delay, preview=0, front=pairs[0][0], rear=pairs[0][1], pieces=(ad, bd, full))


def skyhook_gain(vehicle, c_sky: float) -> np.ndarray:
    """K on x_rel of F_c = -c_sky Y1_c' at every corner (the body point's velocity: no road, no warp)."""
    eq = reference.equations(vehicle)
    n, nb = len(eq.coordinates), eq.body_coordinates
    gain = np.zeros((len(vehicle.stations), 2 * n))
    for i, station in enumerate(vehicle.stations):
        gain[i, n:n + nb] = c_sky * np.array([1.0, -station.x_m, station.y_m][:nb])
    return gain
