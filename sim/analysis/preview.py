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
