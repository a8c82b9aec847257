"""The preview LQR as a design family, and by how much it falls below the LQ limit.

The family (``sim.design.families``: the LQR's four references and the sensor's range ``preview_m``, the config's
``preview.range_m``) is evaluated on the 1 kHz loop the simulator runs, the only form it has (the feed-forward
reads road samples one period apart): ``sim.analysis.preview.sampled_loop``'s feedback form and its road-ahead
force in ``sim.analysis.frequency.response``, integrated over the ISO band on 4 001 log-spaced frequencies
(Simpson; the digital Wk at 1 kHz, as the metrics filter). On a study of several roads each road has its own
N = round(preview_m / (v T)) samples.

The white-velocity road and the LQ limit. There the shipped controller has no finite statistics: its tyre-
deflection estimator reads m1 Y1'' + m2 Y2'' at the sampling instants, which carries c2 W'(t_k), a white noise's
point value. ``white_velocity_cost`` takes the preview law with the state measured (the information the limit
assumes) and computes its stationary cost exactly: with r_k = (w_k .. w_(k+N-1)), w = (W_(k+1) - W_k) / T the
register the scan fills (fed by the road at the far end of the window), the sampled plant and the register are a
finite discrete linear system driven by white noise,

    x_(k+1) = Phi x_k + Gamma F_k + Ed w_k + eta_k,   r_(k+1) = S r_k + e_N w_(k+N),   F_k = -K x_k - Kf r_k,

eta_k the state's response to the road within the period beyond its mean rate (independent of w_k), so the
stationary covariance is a discrete Lyapunov equation. The cost is the continuous one averaged over time
(``controllers.lqr``'s J): over each period x(t) = e^(At) x_k + Gamma(t) F_k + E(t) w_k + eta(t), integrated by
Gauss-Legendre on the period. A sampled law without preview is a causal controller, so its cost is at least the
continuous full-state LQR's J*(q) = sigma^2 E'PE; with preview it falls below. ``continuous_preview_cost`` is the
independent route: the continuous preview law's J*(q) - sigma^2 int_0^tp |R^-1/2 B' e^(Ac' s) P E|^2 ds (Bender,
"Optimum linear preview control with application to vehicle suspension", J. Basic Eng. 90 (1968) 213-221).
``python -m sim.design.preview`` prints the ratio against the preview range (docs/design.md).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import linalg
from scipy.integrate import simpson

from sim.design import exact as ex
from sim.roads.iso8608 import N0_CYCLES_M, class_gd_m3, iso_psd_m3

GRID = 4001
_NODES = 8  # Gauss-Legendre on one period: |A| T ~ 0.06 for Table 1, far below what 8 nodes integrate exactly


def road_samples(range_m: float, speed_m_s: float, period_s: float) -> int:
    """N of ``sim.suite.preview`` (round(range / (v T))) for a range on a road."""
    return round(range_m / (speed_m_s * period_s)) if range_m > 0 else 0


def evaluate(context, controller, range_m: float, roads, objectives) -> list[dict] | None:
    """[{objective: value} per road] of a built ``controller`` (``PreviewLQR``) with a sensor of ``range_m`` on the
    1 kHz loop, or None when that loop is unstable (the feed-forward does not move the poles: the feedback's)."""
    from sim.analysis import frequency as fr
    from sim.analysis.frequency_forms import lqr_form
    from sim.analysis.preview import ahead_force

    form = lqr_form(controller, sampled=True)
    if not fr.sampled_loop_stable(context.plant, form):
        return None
    period = controller.control_period_s
    delay = round(context.config.preview.delay_s / period)
    out = []
    for road in roads:
        if road.band_cycles_m is None:
            raise ex.UnboundedError("preview_lqr on the white-velocity road: its estimator reads c2 W'(t_k)")
        samples = road_samples(range_m, road.speed_m_s, period)
        n = np.geomspace(*road.band_cycles_m, GRID)
        f = n * road.speed_m_s
        ahead = ahead_force(controller, samples, max(samples - delay, 0), f) if samples else None
        out.append(_values(context, fr.response(context.plant, form, f, force_ahead=ahead), f, n, road, objectives))
    return out


def _values(context, h, f, n, road, objectives) -> dict[str, float]:
    """Each objective's stationary value from the loop's response ``h`` on ``road`` (one-sided, per cycle/m)."""
    from sim.analysis.frequency import wk_gain

    psd = iso_psd_m3(n, road.road_class, road.waviness)
    mean = lambda values: float(simpson(values * psd * n, x=np.log(n)))  # noqa: E731 - integral over the band
    rate = 2j * math.pi * f * h["suspension_travel"]
    signals = {"wk_rms_body_acc_m_s2": h["body_acc"] * wk_gain(f, 1.0 / context.plant.control_period_s),
               "rms_body_acc_m_s2": h["body_acc"], "rms_suspension_travel_m": h["suspension_travel"],
               "rms_tyre_deflection_m": h["tyre_deflection"],
               "rms_tyre_load_ratio": h["dynamic_tyre_force"] / context.static_load_n, "rms_force_n": h["force"]}
    values = {name: math.sqrt(mean(np.abs(signals[name]) ** 2)) for name in objectives if name in signals}
    if ex.POWER in objectives:
        force = math.sqrt(mean(np.abs(h["force"]) ** 2))
        values[ex.POWER] = ex.gaussian_mean_abs_product(force, math.sqrt(mean(np.abs(rate) ** 2)),
                                                        mean(np.real(h["force"] * np.conj(rate))))
    return {name: values[name] for name in objectives}


# -- the white-velocity road: the LQ limit ---------------------------------------------------
def velocity_intensity(road: ex.Road) -> float:
    """sigma^2 of W' on the white-velocity road, E[W'(t) W'(s)] = sigma^2 delta(t - s): 2 pi^2 v Gd(n0) n0^2, m^2/s."""
    return 2.0 * math.pi**2 * road.speed_m_s * class_gd_m3(road.road_class) * N0_CYCLES_M**2


def _noise_covariance(a, e, t: float) -> np.ndarray:
    """Sigma(t) = int_0^t e^(As) E E' e^(A's) ds (Van Loan: F22' F12 of expm([[-A, E E'], [0, A']] t))."""
    size = len(a)
    van_loan = linalg.expm(np.block([[-a, np.outer(e, e)], [np.zeros_like(a), a.T]]) * t)
    return van_loan[size:, size:].T @ van_loan[:size, size:]


def _period_maps(a, b, e, period_s):
    """Gauss-Legendre weights on [0, T] and, at each node t, (e^(At), Gamma(t) = int_0^t e^(As) B ds, E(t) likewise,
    Sigma(t)): F and the period's mean road rate held over the period."""
    nodes, weights = np.polynomial.legendre.leggauss(_NODES)
    size = len(a)
    block = np.zeros((size + 2, size + 2))  # [[A, B, E], [0, 0, 0], [0, 0, 0]]
    block[:size, :size], block[:size, size], block[:size, size + 1] = a, b, e
    out = []
    for t in 0.5 * period_s * (nodes + 1.0):
        held = linalg.expm(block * t)
        out.append((held[:size, :size], held[:size, size], held[:size, size + 1], _noise_covariance(a, e, t)))
    return 0.5 * period_s * weights, out


def white_velocity_cost(params, period_s: float, samples: int, road: ex.Road) -> float:
    """The time-averaged cost J of ``controllers.lqr`` (``params``' references) of the sampled preview law with a
    scan of ``samples`` and the state measured, on the white-velocity ``road`` (module text; 0: the discrete LQR).
    The plant is the law's own design model (``params``' copy of Table 1), as in ``continuous_preview_cost``."""
    from controllers.lqr import cost_matrices, design_model
    from controllers.preview_lqr import discrete_model, feedback_gain, preview_gains

    a, b, e, _, _ = design_model(params)
    q, r, cross = cost_matrices(params)
    phi, gamma, ed, *_ = discrete_model(params, period_s)
    sigma2 = velocity_intensity(road)
    register = max(samples, 1)   # (w_k is the period's own rate: a register of one without preview)
    size = 4 + register
    gain = np.zeros(size)        # F_k = gain . (x_k, r_k)
    gain[:4] = -feedback_gain(params, period_s)
    if samples:
        gain[4:4 + samples] = -preview_gains(params, period_s, samples)
    loop = np.zeros((size, size))
    loop[:4, :4] = phi
    loop[:4] += np.outer(gamma.ravel(), gain)
    loop[:4, 4] += ed.ravel()
    loop[4:-1, 5:] = np.eye(register - 1)  # the register shifts up; the road at the window's far end enters last
    weights, maps = _period_maps(a, b, e, period_s)
    sigma_period = _noise_covariance(a, e, period_s)
    noise = np.zeros((size, size))
    noise[:4, :4] = sigma2 * (sigma_period - np.outer(ed, ed) / period_s)
    noise[-1, -1] = sigma2 / period_s
    covariance = linalg.solve_discrete_lyapunov(loop, noise)
    pick = np.zeros((6, size))   # zeta_k = (x_k, F_k, w_k)
    pick[:4, :4], pick[4], pick[5, 4] = np.eye(4), gain, 1.0
    weight = np.block([[q, cross], [cross.T, r]])
    averaged, constant = np.zeros((6, 6)), 0.0
    for w, (exp_at, gamma_t, e_t, sigma_t) in zip(weights, maps):
        m = np.zeros((5, 6))     # (x(t), F) from zeta_k
        m[:4, :4], m[:4, 4], m[:4, 5], m[4, 4] = exp_at, gamma_t, e_t, 1.0
        averaged += w * m.T @ weight @ m
        constant += w * sigma2 * np.trace(q @ (sigma_t - np.outer(e_t, e_t) / period_s))
    return float((np.trace(averaged @ pick @ covariance @ pick.T) + constant) / period_s)


def continuous_preview_cost(params, preview_s: float, road: ex.Road) -> float:
    """J of the continuous preview law with the state measured, previewing ``preview_s`` of the white-velocity
    ``road`` (module text: Bender 1968); at 0 the continuous LQR's J* = sigma^2 E'PE."""
    from scipy.integrate import quad

    from controllers.lqr import cost_matrices, design_model

    a, b, e, _, _ = design_model(params)
    q, r, cross = cost_matrices(params)
    b = b.reshape(4, 1)
    riccati = linalg.solve_continuous_are(a, b, q, r, s=cross)
    closed = a - b @ np.linalg.solve(r, b.T @ riccati + cross.T)
    sigma2 = velocity_intensity(road)
    lam = riccati @ e
    gain = lambda s: float((b.T @ linalg.expm(closed.T * s) @ lam).item() ** 2 / r.item())  # noqa: E731
    reduction = quad(gain, 0.0, preview_s, limit=200)[0] if preview_s > 0 else 0.0
    return float(sigma2 * (e @ lam - reduction))


# -- python -m sim.design.preview: the table of docs/design.md --------------------------------
WHITE_ROAD = ex.Road("C", 20.0, 2.0, None)
RANGES_S = (0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.3)
# (label, LQR references): the config's (controllers.lqr of configs/default.yaml) and a comfort-weighted set
WEIGHTS = (("the config's lqr (a 1, s 0.05 m, t 0.005 m, F 5 kN)", {}),
           ("comfort (a 1, s 0.2 m, t 0.02 m, F 20 kN)",
            {"travel_ref_m": 0.2, "tyre_ref_m": 0.02, "force_ref_n": 20000.0}))


def table(config=None) -> str:
    """J / J*(q) of the sampled preview law (state measured) and of the continuous one against the preview range
    on the white-velocity road, for each of ``WEIGHTS`` (J*: ``sim.design.lq.lq_optimum``, the continuous LQR)."""
    import dataclasses

    from controllers.lqr import LQRParams
    from sim.config import load_config
    from sim.design import lq
    from sim.design.families import Context

    config = config or load_config()
    context = Context.of(config)
    period = config.simulation.control_period_s
    base = LQRParams(**(config.controllers.get("lqr") or {}))
    lines = ["| weights | preview, s | samples (1 kHz) | m at 20 m/s | sampled J / J* | continuous J / J* |",
             "|---|---|---|---|---|---|"]
    for label, change in WEIGHTS:
        params = dataclasses.replace(base, **change)
        weights = [params.acc_ref_m_s2**-2, params.travel_ref_m**-2, params.tyre_ref_m**-2, params.force_ref_n**-2]
        bound = lq.lq_optimum(context, weights, WHITE_ROAD)
        for preview_s in RANGES_S:
            samples = round(preview_s / period)
            sampled = white_velocity_cost(params, period, samples, WHITE_ROAD) / bound
            continuous = continuous_preview_cost(params, preview_s, WHITE_ROAD) / bound
            lines.append(f"| {label} | {preview_s:g} | {samples} | {preview_s * WHITE_ROAD.speed_m_s:g} | "
                         f"{sampled:.6f} | {continuous:.6f} |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(table())
