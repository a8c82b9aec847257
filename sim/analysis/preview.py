"""What road preview buys: the LQR's own cost of an episode, and the runs docs/preview.md reports.

``lqr_cost`` is the cost ``controllers/lqr.py`` and ``controllers/preview_lqr.py``
minimise, evaluated on a recorded trace (each term over its reference squared,
summed over the control steps times T):

    J = sum_k T ((Y1''/a)^2 + ((Y1 - Y2)/s)^2 + ((Y2 - W)/t)^2 + (F/F_r)^2).

``compare`` runs the plain LQR and the preview LQR on one road with one
sensor and returns their metrics and costs side by side (``bench/bench_preview.py``
prints the tables of docs/preview.md with it).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from controllers.lqr import LQRParams


def lqr_cost(trace, params: LQRParams, period_s: float) -> float:
    """J of the module text for ``trace`` (a ``sim.suite.trace.Trace``), with ``params``' references."""
    terms = ((trace.body_acc / params.acc_ref_m_s2) ** 2 + ((trace.Y1 - trace.Y2) / params.travel_ref_m) ** 2
             + ((trace.Y2 - trace.W) / params.tyre_ref_m) ** 2 + (trace.F / params.force_ref_n) ** 2)
    return float(period_s * np.sum(terms))


@dataclasses.dataclass(frozen=True)
class Row:
    """One controller's episode: its cost J and the metrics docs/preview.md quotes."""

    controller: str
    cost: float
    metrics: dict


def run(config, controller: str, road: str, seed: int | None = None) -> Row:
    """One quarter-bus episode of ``controller`` on ``road`` (``sim.suite.fast_episode``), with its cost."""
    from sim.suite.episode import build_controller
    from sim.suite.fast_episode import run_fast_episode

    built = build_controller(config, controller)
    result = run_fast_episode(config, built, road, seed)
    if not result.ok:
        raise RuntimeError(f"{controller} on {road}: {result.message}")
    return Row(controller, lqr_cost(result.trace, built.params, config.simulation.control_period_s),
               result.metrics)


def gain_pct(plain: float, preview: float) -> float:
    """How much lower ``preview`` is than ``plain``, % of ``plain``."""
    return 100.0 * (plain - preview) / plain


def augmented_model(params: LQRParams, period_s: float, n: int):
    """(A, B, Q, R, S) of the sampled plant with the N-sample register of road rates w_k .. w_(k+N-1): the whole
    preview problem as one Riccati equation, for the independent check of ``controllers.preview_lqr``'s gains
    (which come from its closed-form recursion instead)."""
    from controllers.preview_lqr import discrete_model

    ad, bd, ed, qd, rd, nd = discrete_model(params, period_s)
    size = 4 + n
    a = np.zeros((size, size))
    a[:4, :4], a[:4, 4] = ad, ed.ravel()
    a[4:-1, 5:] = np.eye(n - 1)  # the register shifts up; its last entry is the unknown road
    b = np.zeros((size, 1))
    b[:4] = bd
    q = np.zeros((size, size))
    q[:4, :4] = qd
    s = np.zeros((size, 1))
    s[:4] = nd
    return a, b, q, rd, s


def gain_check(params: LQRParams, period_s: float, n: int) -> tuple[float, float]:
    """The largest difference of ``preview_lqr``'s feedback gain (relative) and preview gains (over the largest
    preview gain) from the gain of the augmented Riccati equation solved by scipy."""
    from scipy import linalg

    from controllers.preview_lqr import feedback_gain, preview_gains

    a, b, q, r, s = augmented_model(params, period_s, n)
    riccati = linalg.solve_discrete_are(a, b, q, r, s=s)
    gain = np.linalg.solve(r + b.T @ riccati @ b, b.T @ riccati @ a + s.T).ravel()
    feedback, kf = feedback_gain(params, period_s), preview_gains(params, period_s, n)
    return (float(np.max(np.abs(gain[:4] - feedback) / np.abs(feedback))),
            float(np.max(np.abs(gain[4:] - kf)) / np.max(np.abs(kf))))


def feedforward_samples(config, road_name: str = "iso") -> int:
    """How many road rates w_k .. w_(k+M-1) the preview LQR's feed-forward reads on ``road_name`` with the sensor
    of ``config``: N of its scan less the delay's d periods (a stale scan is re-registered and taken level beyond
    its end: ``controllers.preview_lqr``), 0 without a sensor."""
    from sim.suite.preview import sample_count

    n = sample_count(config, road_name)
    delay = round(config.preview.delay_s / config.simulation.control_period_s)
    return max(n - delay, 0) if n else 0


def ahead_force(controller, samples: int, used: int, frequency_hz) -> np.ndarray:
    """F_ff of ``controller`` (a ``controllers.preview_lqr.PreviewLQR``) per m of a road W = e^(jwt) at t_k = k T:
    -sum_(j < used) Kf_j w_(k+j), w_(k+j) = (q - 1) q^j / T, q = e^(jwT), Kf the gains of a ``samples``-sample scan."""
    period = controller.control_period_s
    q = np.exp(2j * np.pi * np.atleast_1d(np.asarray(frequency_hz, dtype=float)) * period)
    if used < 1:
        return np.zeros_like(q)
    gains = controller.preview_gains(samples)[:used]
    return -np.polyval(gains[::-1], q) * (q - 1.0) / period


def sampled_loop(config, controller):
    """(the 1 kHz loop's ``LinearController``, its road-ahead force as a function of the frequency or None) of
    ``controller`` on the ISO road of ``config``: a preview LQR's feedback is the LQR's form with its discrete
    gain, its feed-forward ``ahead_force`` (an input ``sim.analysis.frequency.response`` takes as force_ahead);
    any other controller's form is ``linear_form``'s.

    Raises:
        sim.analysis.frequency.NotLinearError: no linear form, or a preview with noise or dropouts (random, so
            not a linear function of the road).
    """
    from sim.analysis import frequency as fr
    from sim.analysis.frequency_forms import lqr_form
    from sim.suite.preview import sample_count

    if not getattr(controller, "uses_preview", False):
        return fr.linear_form(controller, sampled=True), None
    if config.preview.range_m > 0 and (config.preview.noise_std_m > 0 or config.preview.dropout > 0):
        raise fr.NotLinearError("preview_lqr with a noisy or lossy sensor (preview.noise_std_m, preview.dropout) "
                                "has no exact linear loop: its scans are random")
    samples, used = sample_count(config, "iso"), feedforward_samples(config)
    return lqr_form(controller, sampled=True), (lambda f: ahead_force(controller, samples, used, f)) if used else None
