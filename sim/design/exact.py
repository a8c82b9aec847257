"""Exact stationary RMS of a linear design on an ISO 8608 road, fast enough to search with.

The continuous closed loop (``sim.analysis.frequency``'s ``continuous_loop`` of the plant and the
controller's continuous linear form) gives every output's response to the road displacement,
H_d(s) = C (sI - A)^-1 (b0 + s b1) + d0 + s d1, the road entering as (W, W'). On a road of
waviness w the mean square is

    integral over the band of |H_d(j 2 pi n v)|^2 Gd(n0) (n / n0)^-w dn.

For the standard's w = 2 that is K integral |H_v(jw)|^2 dw, K = 2 pi v Gd(n0) n0^2, with the response
to the road's velocity H_v(s) = H_d(s) / s = d1 + h0 / s + sum_i rho_i / (s - lambda_i)
(h0 = H_d(0), lambda_i the closed-loop poles, rho_i from the eigenvectors of A). Its square splits
into terms 1 / ((w - a)(w - conj b)), each integrated in closed form (logarithms: the path of real w
never crosses a branch cut, since every a is off the real axis but the pole at 0, and w > 0):
``band_mean_squares``, a few microseconds of arithmetic after one eigendecomposition. Without band
limits (the white-velocity road, 0 to infinity) the same integral is pi G P G' with
A P + P A' + f f' = 0 (``white_velocity_mean_squares``: the Lyapunov equation, an independent route,
finite only when d1 = 0 and h0 = 0). Another waviness is integrated numerically (Simpson on
4001 log-spaced points of the same pole-residue form); a loop with nearly repeated poles (no
eigenbasis) is integrated by Simpson on 20 001 points of a solve per frequency.

Wk: the body acceleration is passed through the standard's analogue Wk (``sim.analysis.comfort``'s
sections, cascaded as states), so ``wk_rms_body_acc_m_s2`` here is the analogue-weighted value; the
metrics' digital filter at 1 kHz is within 0.5 % of it to 31.5 Hz (comfort.py). The 1 kHz sampling of
the loop is not part of this form: ``sim.design.verify`` compares with the sampled loop and with MuJoCo.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
from scipy import linalg, signal
from scipy.integrate import simpson

from sim.analysis import frequency as fr
from sim.roads.iso8608 import ISO_BAND_CYCLES_M, N0_CYCLES_M, class_gd_m3

# Objective names as in metrics.json (sim.analysis.metrics.METRICS); each plant output they read.
OBJECTIVES = {"wk_rms_body_acc_m_s2": "body_acc", "rms_body_acc_m_s2": "body_acc",
              "rms_suspension_travel_m": "suspension_travel", "rms_tyre_deflection_m": "tyre_deflection",
              "rms_tyre_load_ratio": "dynamic_tyre_force", "rms_force_n": "force"}
# The metrics' mean(|F (Y1' - Y2')|) (sim.analysis.comfort), the quarter bus's only: from the force's and the
# suspension velocity's variances and their covariance (``gaussian_mean_abs_product``). Its loop row is the
# suspension velocity; the force's row comes with it.
POWER = "mean_actuator_power_w"
DESIGN_OBJECTIVES = (*OBJECTIVES, POWER)
_VELOCITY = "suspension_velocity"


@dataclasses.dataclass(frozen=True)
class Road:
    """An ISO 8608 road as the design sees it: class, speed, waviness, band (cycles/m; None: 0 to infinity)."""

    road_class: str
    speed_m_s: float
    waviness: float = 2.0
    band_cycles_m: tuple[float, float] | None = ISO_BAND_CYCLES_M

    @property
    def label(self) -> str:
        band = "" if self.band_cycles_m is not None else " white velocity"
        return f"ISO {self.road_class} {self.speed_m_s:g} m/s{band}"


class UnboundedError(ValueError):
    """An output whose mean square is infinite on the white-velocity road (feedthrough of W', or a DC gain)."""


@functools.lru_cache(maxsize=1)
def wk_state_space() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of the analogue Wk of ISO 2631-1 (``sim.analysis.comfort``'s sections in cascade)."""
    from sim.analysis.comfort import WK_PARAMETERS, analog_sections

    a, b, c, d = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.eye(1)
    for num, den in analog_sections(WK_PARAMETERS, lambda w: w):  # in series, section by section: a
        sa, sb, sc, sd = signal.tf2ss(num, den)                     # companion form of all 8 is ill-conditioned
        n, m = len(a), len(sa)
        big = np.zeros((n + m, n + m))
        big[:n, :n], big[n:, :n], big[n:, n:] = a, sb @ c, sa
        a, b = big, np.vstack([b, sb @ d])
        c, d = np.hstack([sd @ c, sc]), sd @ d
    return a, b, c, d


@dataclasses.dataclass(frozen=True)
class Loop:
    """The closed loop of one design, road velocity in: x' = A x + f_b W', the rows of ``names`` as
    H_v(s) = d1 + h0 / s + G (sI - A)^-1 f (module text); G = C A^-1 folded in."""

    names: tuple[str, ...]
    a: np.ndarray
    f: np.ndarray       # (n,)
    g: np.ndarray       # (outputs, n): C A^-1
    h0: np.ndarray      # (outputs,): H_d(0)
    d1: np.ndarray      # (outputs,): W' feedthrough


def closed_loop(plant, form, static_load_n: float, objectives=tuple(OBJECTIVES)) -> Loop:
    """The ``Loop`` of ``form`` (continuous ``LinearController``) on the one-station ``plant``, with an output per
    objective (the tyre load over ``static_load_n``; Wk cascaded on the body acceleration)."""
    (a, b, c, d), (kx, kz, kr) = fr.continuous_loop(plant, fr.as_law(plant, form))
    rows = {name: i for i, name in enumerate(plant.outputs)}
    force_c = np.hstack([kx, kz])[0]
    out_c, out_d, scale = [], [], []
    for name in objectives:
        source = OBJECTIVES.get(name, _VELOCITY)
        if source == _VELOCITY:  # d/dt of the travel C x (no road feedthrough): C (A x + B r)
            travel = rows["suspension_travel"]
            if np.any(d[travel] != 0.0):
                raise ValueError("the suspension travel reads the road directly: no velocity row")
            out_c.append(c[travel] @ a), out_d.append(c[travel] @ b)
        elif source == "force":
            out_c.append(force_c), out_d.append(kr[0])
        else:
            out_c.append(c[rows[source]]), out_d.append(d[rows[source]])
        scale.append(1.0 / static_load_n if name == "rms_tyre_load_ratio" else 1.0)
    out_c = np.array(out_c) * np.array(scale)[:, None]
    out_d = np.array(out_d) * np.array(scale)[:, None]
    if "wk_rms_body_acc_m_s2" in objectives:  # cascade Wk: xi' = Aw xi + Bw y_acc, y_wk = Cw xi + Dw y_acc
        aw, bw, cw, dw = wk_state_space()
        k = list(objectives).index("wk_rms_body_acc_m_s2")
        n, m = len(a), len(aw)
        big = np.zeros((n + m, n + m))
        big[:n, :n], big[n:, :n], big[n:, n:] = a, bw @ out_c[k:k + 1], aw
        b = np.vstack([b, bw @ out_d[k:k + 1]])
        out_c = np.hstack([out_c, np.zeros((len(out_c), m))])
        out_c[k] = np.concatenate([dw[0, 0] * out_c[k, :n], cw[0]])
        out_d[k] = dw[0, 0] * out_d[k]
        a = big
    b0, b1 = b[:, 0], b[:, 1]
    e = out_d[:, 0] + out_c @ b1
    f = b0 + a @ b1
    g = np.linalg.solve(a.T, out_c.T).T  # C A^-1
    return Loop(tuple(objectives), a, f, g, e - g @ f, out_d[:, 1])


def _poles_residues(loop: Loop) -> tuple[np.ndarray, np.ndarray]:
    """(mu, rho): H_v = d1 + sum_j rho[:, j] / (s - mu_j), mu_0 = 0 (residue h0)."""
    lam, v = np.linalg.eig(loop.a)
    if np.linalg.cond(v) > 1e12:
        raise np.linalg.LinAlgError("closed-loop poles nearly repeated: no eigenbasis")
    w = np.linalg.solve(v, loop.f.astype(complex))
    rho = (loop.g @ v) * w[None, :]
    return np.concatenate([[0.0], lam]), np.hstack([loop.h0[:, None].astype(complex), rho])


def _log_span(a: np.ndarray, w1: float, w2: float) -> np.ndarray:
    return np.log(w2 - a) - np.log(w1 - a)


def band_cross(loop: Loop, w1: float, w2: float, i: int, k: int, poles=None) -> float:
    """integral from w1 to w2 of Re(H_v,i conj(H_v,k)) dw: the one-sided cross-spectrum of outputs i and k
    (``band_mean_squares``' terms with the second output's residues conjugated); ``poles``: the loop's
    ``_poles_residues`` if already computed."""
    mu, rho = poles or _poles_residues(loop)
    single, pair = _band_terms(mu, w1, w2)
    d1 = loop.d1
    total = d1[i] * d1[k] * (w2 - w1) + np.real(d1[i] * rho[k] @ single) + np.real(d1[k] * rho[i] @ single)
    return float(total + np.real(np.einsum("j,k,jk->", rho[i], np.conj(rho[k]), pair)))


def _band_terms(mu: np.ndarray, w1: float, w2: float):
    """(integral of 1 / (jw - mu_j), integral of 1 / ((jw - mu_j) conj(jw - mu_k))) from w1 to w2."""
    a = -1j * mu                      # j w - mu = j (w - a)
    span = _log_span(a, w1, w2)
    diff = a[:, None] - np.conj(a)[None, :]
    same = np.abs(diff) < 1e-12 * (1.0 + np.abs(a))[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        pair = (span[:, None] - np.conj(span)[None, :]) / np.where(same, 1.0, diff)
    square = 1.0 / (w1 - a) - 1.0 / (w2 - a)  # integral of 1 / (w - a)^2, the one term with a = conj(a)
    pair = np.where(same, np.diag(square) @ same, pair) if same.any() else pair
    return -1j * span, pair


def band_mean_squares(loop: Loop, w1: float, w2: float, poles=None) -> np.ndarray:
    """integral from w1 to w2 (rad/s, 0 < w1 < w2) of |H_v(jw)|^2 dw per output, in closed form (module text)."""
    mu, rho = poles or _poles_residues(loop)
    single, pair = _band_terms(mu, w1, w2)
    d1 = loop.d1
    total = (d1**2) * (w2 - w1) + 2.0 * np.real(d1[:, None] * rho * single[None, :]).sum(axis=1)
    total = total + np.real(np.einsum("oj,ok,jk->o", rho, np.conj(rho), pair))
    return total


def white_velocity_mean_squares(loop: Loop) -> np.ndarray:
    """integral from 0 to infinity of |H_v(jw)|^2 dw = pi G P G' (Lyapunov; module text)."""
    scale = np.maximum(np.abs(loop.g) @ np.abs(loop.f), 1e-300)
    bad = [name for name, d1, h0, s in zip(loop.names, loop.d1, loop.h0, scale)
           if abs(d1) > 1e-9 * s or abs(h0) > 1e-9 * s]
    if bad:
        raise UnboundedError(f"infinite on the white-velocity road: {', '.join(bad)}")
    p = linalg.solve_continuous_lyapunov(loop.a, -np.outer(loop.f, loop.f))
    return math.pi * np.einsum("oi,ij,oj->o", loop.g, p, loop.g)


def road_mean_squares(loop: Loop, road: Road) -> np.ndarray:
    """Each output's stationary mean square on ``road`` (module text)."""
    gd0 = class_gd_m3(road.road_class)
    v = road.speed_m_s
    if road.band_cycles_m is None:
        if road.waviness != 2.0:
            raise ValueError("a road without band limits must have waviness 2 (white velocity)")
        return 2.0 * math.pi * v * gd0 * N0_CYCLES_M**2 * white_velocity_mean_squares(loop)
    n1, n2 = road.band_cycles_m
    w1, w2 = 2.0 * math.pi * n1 * v, 2.0 * math.pi * n2 * v
    try:
        if road.waviness == 2.0:
            return 2.0 * math.pi * v * gd0 * N0_CYCLES_M**2 * band_mean_squares(loop, w1, w2)
        omega = np.geomspace(w1, w2, 4001)
        mu, rho = _poles_residues(loop)
        h_v = loop.d1[:, None] + rho @ (1.0 / (1j * omega[None, :] - mu[:, None]))
    except np.linalg.LinAlgError:  # nearly repeated poles: no eigenbasis; a solve per frequency instead
        omega = np.geomspace(w1, w2, 20001)
        eye = np.eye(len(loop.a))
        states = np.linalg.solve(1j * omega[:, None, None] * eye - loop.a, np.broadcast_to(
            loop.f.astype(complex), (len(omega), len(loop.f)))[..., None])[..., 0]
        h_v = (states @ loop.g.T).T + (loop.h0[:, None] / (1j * omega[None, :])) + loop.d1[:, None]
    h_d2 = np.abs(h_v) ** 2 * omega**2
    psd = gd0 * (omega / (2.0 * math.pi * v) / N0_CYCLES_M) ** (-road.waviness) / (2.0 * math.pi * v)
    return simpson(h_d2 * psd * omega, x=np.log(omega), axis=1)


def road_cross(loop: Loop, road: Road, i: int, k: int) -> float:
    """E[y_i y_k] on ``road``: ``road_mean_squares``' three routes for the cross term (module text)."""
    gd0 = class_gd_m3(road.road_class)
    v = road.speed_m_s
    scale = 2.0 * math.pi * v * gd0 * N0_CYCLES_M**2
    if road.band_cycles_m is None:
        if road.waviness != 2.0:
            raise ValueError("a road without band limits must have waviness 2 (white velocity)")
        p = linalg.solve_continuous_lyapunov(loop.a, -np.outer(loop.f, loop.f))
        return float(scale * math.pi * loop.g[i] @ p @ loop.g[k])
    n1, n2 = road.band_cycles_m
    w1, w2 = 2.0 * math.pi * n1 * v, 2.0 * math.pi * n2 * v
    if road.waviness == 2.0:
        try:
            return float(scale * band_cross(loop, w1, w2, i, k))
        except np.linalg.LinAlgError:
            pass
    omega = np.geomspace(w1, w2, 20001)  # another waviness, or no eigenbasis: a solve per frequency
    states = np.linalg.solve(1j * omega[:, None, None] * np.eye(len(loop.a)) - loop.a, np.broadcast_to(
        loop.f.astype(complex), (len(omega), len(loop.f)))[..., None])[..., 0]
    h_v = (states @ loop.g[[i, k]].T).T + loop.h0[[i, k], None] / (1j * omega[None, :]) + loop.d1[[i, k], None]
    psd = gd0 * (omega / (2.0 * math.pi * v) / N0_CYCLES_M) ** (-road.waviness) / (2.0 * math.pi * v)
    return float(simpson(np.real(h_v[0] * np.conj(h_v[1])) * omega**2 * psd * omega, x=np.log(omega)))


def gaussian_mean_abs_product(sigma_x: float, sigma_y: float, covariance: float) -> float:
    """E|X Y| of zero-mean jointly Gaussian X, Y: (2/pi) sx sy (sqrt(1 - r^2) + r arcsin r), r their correlation."""
    if sigma_x <= 0.0 or sigma_y <= 0.0:
        return 0.0
    r = min(max(covariance / (sigma_x * sigma_y), -1.0), 1.0)
    return 2.0 / math.pi * sigma_x * sigma_y * (math.sqrt(1.0 - r * r) + r * math.asin(r))


def mean_power(force_square: float, velocity_square: float, cross: float) -> float:
    """Mean actuator power E|F v| of the zero-mean jointly Gaussian force F and suspension velocity v from E[F^2],
    E[v^2] and E[F v] (``gaussian_mean_abs_product``; a mean square rounded below 0 is 0): every exact route's."""
    return gaussian_mean_abs_product(math.sqrt(max(force_square, 0.0)), math.sqrt(max(velocity_square, 0.0)), cross)


def loop_objectives(objectives) -> tuple[str, ...]:
    """The loop's rows for ``objectives``: the power's needs the force's row too."""
    objectives = tuple(objectives)
    return objectives + ("rms_force_n",) if POWER in objectives and "rms_force_n" not in objectives else objectives


def road_values(loop: Loop, road: Road, objectives) -> dict[str, float]:
    """{objective: value} on ``road`` of a ``closed_loop`` built for ``loop_objectives(objectives)``: each RMS,
    and the power's E|F v| from the stationary variances and covariance of F and v (Gaussian on a Gaussian road)."""
    if POWER not in objectives:
        squares = road_mean_squares(loop, road)
        return {name: math.sqrt(max(value, 0.0)) for name, value in zip(loop.names, squares) if name in objectives}
    i, k = loop.names.index("rms_force_n"), loop.names.index(POWER)
    banded = road.band_cycles_m is not None and road.waviness == 2.0
    try:  # the usual road: one eigendecomposition for the mean squares and the cross term
        poles = _poles_residues(loop) if banded else None
    except np.linalg.LinAlgError:
        banded = False
    if banded:
        scale = 2.0 * math.pi * road.speed_m_s * class_gd_m3(road.road_class) * N0_CYCLES_M**2
        w1, w2 = (2.0 * math.pi * n * road.speed_m_s for n in road.band_cycles_m)
        squares = scale * band_mean_squares(loop, w1, w2, poles)
        cross = scale * band_cross(loop, w1, w2, i, k, poles)
    else:
        squares, cross = road_mean_squares(loop, road), road_cross(loop, road, i, k)
    values = {name: math.sqrt(max(value, 0.0)) for name, value in zip(loop.names, squares)}
    values[POWER] = gaussian_mean_abs_product(values["rms_force_n"], values[POWER], cross)
    return {name: values[name] for name in objectives}


def exact_rms(plant, form, road: Road, static_load_n: float, objectives=tuple(OBJECTIVES)) -> dict[str, float]:
    """{objective: stationary value} of the continuous ``form`` on ``plant`` and ``road``."""
    loop = closed_loop(plant, form, static_load_n, loop_objectives(objectives))
    return {name: float(value) for name, value in road_values(loop, road, objectives).items()}


def stable(plant, form) -> bool:
    """Whether the continuous closed loop is asymptotically stable."""
    return bool(np.max(fr.closed_loop_poles(plant, form).real) < 0.0)
