"""The road ahead in ``full_mpc`` (``controllers.mpc_coupled``): the design model's road input and its QP terms.

Road-relative coordinates. full_lqr's state estimate is q_hat = S_m (d, t), S_m its ``position_map``, with the
suspension deflections d = G_d q and the tyre deflections t = G_t q - W (W the road under each wheel): so
q_hat = q - S W, S = S_m's t-columns (S W: the body on the road's least-squares plane, each wheel on its road;
the static rest on the road when the road under the wheels is a plane). In x = (q - S W, q') the model is

    x' = A x + B_F F + E W' + D W,   E = B_W' - [S; 0],   D = B_W + A[:, q] S,

A, B_F, B_W, B_W' the reference's (``sim.analysis.reference.state_matrices``). D W is the spring force of the
road's warp (D W = 0 when the road under the wheels is a plane): D is zero on the quarter and half bus (two
wheels always lie on a plane), and on the full bus it is the one part of the road left out of the design model,
as full_lqr's least squares leave it out of the estimate (``design_model`` reports its size). The cost is full_lqr's, on x (the road's share
left out, as ``preview_lqr``'s).

Sampled as ``preview_lqr`` samples the quarter bus: F held, W' held at its mean over each period (the rates
w_k = (W_(k+1) - W_k) / T of the scan), x_(k+1) = Ad x_k + Bd F_k + Ed w_k. Over the horizon the rates enter
the plan, the travel and the QP's linear term linearly (``road_terms``); those beyond it the terminal cost
through b_H = sum_j (Ac')^(j+1) P Ed w_(H+j), the preview LQR's exact cost-to-go (``controllers.mpc_qp``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import linalg

from sim.analysis import reference


def design_model(vehicle, position_map: np.ndarray) -> tuple[np.ndarray, float]:
    """(E, warp): E of the module text (2n x corners), and the largest |D| entry over the largest |B_W| entry
    (0 up to rounding on the quarter and half bus)."""
    a, b_w, b_wd, _ = reference.state_matrices(vehicle)
    n, corners = a.shape[0] // 2, b_w.shape[1]
    s = position_map[:, corners:2 * corners]
    e = b_wd.copy()
    e[:n] -= s
    d = b_w + a[:, :n] @ s
    return e, float(np.abs(d).max() / np.abs(b_w).max())


def sampled_road(a, b, e, period_s: float) -> np.ndarray:
    """Ed: the road rate's input matrix with F and w held over the period (one exponential, as preview_lqr's)."""
    n, m, c = a.shape[0], b.shape[1], e.shape[1]
    block = np.zeros((n + m + c, n + m + c))
    block[:n, :n], block[:n, n:n + m], block[:n, n + m:] = a, b, e
    return linalg.expm(block * period_s)[:n, n + m:]


@dataclasses.dataclass
class RoadTerms:
    """What the rates add: plan F += uw w (N), travel t += tw w (m), linear term q_v += qw w + qe w_ext (scaled)."""

    uw: np.ndarray  # (H m, H c)
    tw: np.ndarray  # (M c', H c)
    qw: np.ndarray  # (H m, H c)
    terminal: np.ndarray  # (H m, 2n): d q_v / d b_H
    closed_t: np.ndarray  # Ac'
    riccati_ed: np.ndarray  # P Ed (2n, c)

    def extension(self, extra: int) -> np.ndarray:
        """qe (H m, extra c): the linear term of ``extra`` periods of rates beyond the horizon, time-major."""
        columns = []
        v = self.closed_t @ self.riccati_ed
        for _ in range(extra):
            columns.append(v)
            v = self.closed_t @ v
        return self.terminal @ np.hstack(columns)


def road_terms(ad, bd, ed, qd, rd, nd, riccati, gain, travel_rows, horizon, points, force_ref, scale) -> RoadTerms:
    """The ``RoadTerms`` of horizon H on the plant pre-stabilised by ``gain`` (mpc_coupled's ``_condense``, its
    v-columns computed again beside the road's: z = (v, w); x0's cross term with w does not enter q_v)."""
    n, m = bd.shape
    c, h = ed.shape[1], horizon
    size = h * m + h * c
    ac = ad - bd @ gain
    states = np.zeros((h + 1, n, size))
    for k in range(h):
        states[k + 1] = ac @ states[k]
        states[k + 1, :, k * m:(k + 1) * m] += bd
        states[k + 1, :, h * m + k * c:h * m + (k + 1) * c] += ed
    forces = -np.einsum("ij,kjz->kiz", gain, states[:h])
    for k in range(h):
        forces[k, :, k * m:(k + 1) * m] += np.eye(m)
    cross_vw = np.zeros((h * m, h * c))  # the (v, w) block of the cost's quadratic form
    for k in range(h):
        x, f = states[k], forces[k]
        cross_vw += (x[:, :h * m].T @ qd @ x[:, h * m:] + x[:, :h * m].T @ nd @ f[:, h * m:]
                     + f[:, :h * m].T @ nd.T @ x[:, h * m:] + f[:, :h * m].T @ rd @ f[:, h * m:])
    cross_vw += states[h][:, :h * m].T @ riccati @ states[h][:, h * m:]
    travel = np.einsum("ci,kiz->kcz", travel_rows, states[points + 1]).reshape(-1, size)
    unit = 2.0 * force_ref / scale  # q of OSQP in v~ = v / F_ref, the cost divided by ``scale``
    return RoadTerms(uw=forces.reshape(h * m, size)[:, h * m:], tw=travel[:, h * m:], qw=unit * cross_vw,
                     terminal=unit * states[h][:, :h * m].T, closed_t=ac.T, riccati_ed=riccati @ ed)
