"""The quadratic program of ``controllers.mpc``: the sampled quarter bus over a horizon, condensed once
(``qp_matrices`` also builds ``full_mpc``'s, m forces a period).

Plant and cost are ``controllers.preview_lqr``'s sampled ones (``discrete_model``): x_(k+1) = Ad x_k + Bd F_k
+ Ed w_k with the road rate w_k, and the stage cost x'Qd x + 2 x'Nd F + F'Rd F, over H steps, with the
terminal cost the DARE solution P and, when the road is known beyond the horizon, the linear term 2 b_H' x_H,
b_H = sum_j (Ac')^(j+1) P Ed w_(H+j): the exact cost-to-go of the preview LQR (its recursion b_k = Ac' (P Ed
w_k + b_(k+1)), ``preview_lqr``'s module text).

The moves are pre-stabilised by the LQR gain K: F_k = -K x_k + v_k, so that x_(k+1) = Ac x_k + Bd v_k + Ed w_k
with Ac = Ad - Bd K. By the DARE, x'Qd x + 2 x'Nd F + F'Rd F + x+'P x+ - x'P x = v'(Rd + Bd'P Bd) v when
w = 0, so the cost's Hessian in v is (Rd + Bd'P Bd) I, diagonal (checked to 1e-12 on build), whatever the
horizon: the ADMM of OSQP converges in a few iterations instead of thousands (the plain sparse form, with
Ad near the identity at 1 kHz, needs > 4000). The road enters the linear term and the bounds only. Without
active constraints the optimum is v = -(Rd + Bd'P Bd)^-1 (its linear term), whose v_0 is the preview LQR's
feed-forward and 0 without preview: the first move is the (preview) LQR's.

Scaled for OSQP: v = F_ref v~, slack s = s_ref s~, the cost divided by (Rd + Bd'P Bd) F_ref^2.
Variables (v~_0..v~_(H-1), s~_1..s~_M), M the travel points (every ``stride`` steps, the last at H).
Rows: F_k within +-F_max (H), F_k - F_(k-1) within +-rate T (H, with F_(-1) the last force; only with a rate
limit), x1 + s >= -compression and x1 - s <= rebound at the travel points (2 M), s >= 0 (M).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import sparse

from controllers.lqr import LQRParams
from controllers.preview_lqr import discrete_design, discrete_model


@dataclasses.dataclass
class Condensed:
    """Every matrix of the module text; each step's q, l and u are products of these with (x0, w, w_ext).

    Force plan F = ux x0 + uw w + uv v (N), travel at the points t = tx x0 + tw w + tv v (m), linear term
    q_v = qx x0 + qw w + qe w_ext (scaled), w the H rates within the horizon, w_ext those beyond it.
    """

    horizon: int
    points: np.ndarray  # the travel points' step indices (x_(k+1) for k in points)
    ux: np.ndarray
    uw: np.ndarray
    uv: np.ndarray
    tx: np.ndarray
    tw: np.ndarray
    tv: np.ndarray
    qx: np.ndarray
    qw: np.ndarray
    terminal: np.ndarray  # (H, 4): d q_v / d b_H, for qe = terminal @ Mb
    closed_t: np.ndarray  # Ac'
    riccati_ed: np.ndarray  # P Ed
    hessian_scale: float  # (Rd + Bd'P Bd) F_ref^2: the cost's unit in the scaled problem
    gain: np.ndarray  # K

    def extension(self, extra: int) -> np.ndarray:
        """qe (H, extra): the linear term of the road ``extra`` rates beyond the horizon (b_H's)."""
        columns = np.empty((4, extra))
        v = self.closed_t @ self.riccati_ed
        for j in range(extra):
            columns[:, j] = v
            v = self.closed_t @ v
        return self.terminal @ columns


def condense(p: LQRParams, period_s: float, horizon: int, stride: int, force_ref_n: float) -> Condensed:
    """The ``Condensed`` matrices of the module text for horizon H = ``horizon``."""
    ad, bd, ed, qd, rd, nd = discrete_model(p, period_s)
    _, _, _, riccati, _, gain = discrete_design(p, period_s)
    ac = ad - bd @ gain
    h, n = horizon, 4
    size = h + n + h  # z = (v, x0, w)
    states = np.zeros((h + 1, n, size))  # x_k = states[k] @ z
    states[0, :, h:h + n] = np.eye(n)
    for k in range(h):
        states[k + 1] = ac @ states[k]
        states[k + 1, :, k] += bd[:, 0]
        states[k + 1, :, h + n + k] += ed[:, 0]
    forces = -np.einsum("ij,kjz->kz", gain, states[:h])
    forces[np.arange(h), np.arange(h)] += 1.0
    cost = np.zeros((size, size))  # J = z' cost z (+ the terminal linear term)
    for k in range(h):
        x, f = states[k], forces[k:k + 1]
        cross = x.T @ nd @ f
        cost += x.T @ qd @ x + cross + cross.T + rd[0, 0] * f.T @ f
    cost += states[h].T @ riccati @ states[h]
    hessian = (rd + bd.T @ riccati @ bd).item()
    deviation = np.abs(cost[:h, :h] - hessian * np.eye(h)).max() / hessian
    if not deviation < 1e-8:  # the DARE identity of the module text; a failing design model is refused earlier
        raise ArithmeticError(f"the pre-stabilised Hessian is not diagonal (deviation {deviation:.1e})")
    scale = 1.0 / (hessian * force_ref_n ** 2)
    points = np.arange(min(stride, h) - 1, h, stride)
    if points[-1] != h - 1:
        points = np.append(points, h - 1)
    travel = states[points + 1, 0, :]
    return Condensed(
        horizon=h, points=points,
        ux=forces[:, h:h + n], uw=forces[:, h + n:], uv=forces[:, :h] * force_ref_n,
        tx=travel[:, h:h + n], tw=travel[:, h + n:], tv=travel[:, :h] * force_ref_n,
        qx=2.0 * scale * force_ref_n * cost[:h, h:h + n], qw=2.0 * scale * force_ref_n * cost[:h, h + n:],
        terminal=2.0 * scale * force_ref_n * states[h, :, :h].T,
        closed_t=ac.T, riccati_ed=(riccati @ ed)[:, 0], hessian_scale=hessian * force_ref_n ** 2, gain=gain.ravel(),
    )


def qp_matrices(uv: np.ndarray, tv: np.ndarray, hessian: np.ndarray, hessian_scale: float, slack_weight: float,
                period_s: float, travel_ref_m: float, force_ref_n: float,
                rate_limited: bool) -> tuple[sparse.csc_matrix, sparse.csc_matrix, np.ndarray]:
    """(P, A, q) of OSQP (P upper triangular; q zero but for the slacks' linear term), in the scaled variables
    of the module text, for m forces a period (``mpc``: m = 1; ``full_mpc``: one per corner): ``uv`` and ``tv``
    the plan's and the travel points' rows per v~ (``Condensed``'s), ``hessian`` a period's (m, m) block of the
    scaled cost (``mpc``'s: [[1]]), ``hessian_scale`` the cost's unit.

    A slack costs ``slack_weight`` T ((s / s_ref)^2 + s / s_ref) per travel point, in the cost's units (the
    travel term of the stage cost is T (x1 / s_ref)^2: a slack weighs ``slack_weight`` times the travel it
    exceeds by). The linear part keeps s >= 0 active (a nonzero multiplier) while the limit is not reached,
    so that OSQP's polishing always has an active set (without one it prints a line to stdout).
    """
    hm, k, m = uv.shape[0], len(tv), len(hessian)
    slack = 2.0 * slack_weight * period_s / hessian_scale  # s = s_ref s~: (s/s_ref)^2 = s~^2
    p = sparse.block_diag([sparse.kron(sparse.eye(hm // m), sparse.csc_matrix(2.0 * hessian)),
                           sparse.diags(slack * np.ones(k))], format="csc")
    zeros, eye = np.zeros((hm, k)), np.eye(k)
    blocks = [np.hstack([uv / force_ref_n, zeros])]
    if rate_limited:  # F_k - F_(k-1), per force
        difference = np.kron(np.eye(hm // m) - np.eye(hm // m, k=-1), np.eye(m))
        blocks.append(np.hstack([difference @ uv / force_ref_n, zeros]))
    travel = tv / travel_ref_m
    blocks += [np.hstack([travel, eye]), np.hstack([travel, -eye]), np.hstack([np.zeros((k, hm)), eye])]
    a = np.vstack(blocks)
    a[np.abs(a) < 1e-14 * np.abs(a).max()] = 0.0  # the closed loop's far-off terms: structural zeros
    return sparse.triu(p, format="csc"), sparse.csc_matrix(a), np.concatenate([np.zeros(hm), 0.5 * slack * np.ones(k)])
