"""Discrete-time optimal preview control (Tomizuka 1976; Hac 1992; Youn 2000) of the quarter bus.

Design model: ``controllers/lqr.py``'s (its road-relative states, its cost
references, its copy of Table 1), sampled at the control period T with the
force held (ZOH) and the road rate W' held at its mean over each period:

    x_(k+1) = Ad x_k + Bd F_k + Ed w_k,    w_k = (W_(k+1) - W_k) / T,

Ad = e^(A T), Bd = int_0^T e^(A s) ds B, Ed likewise with E. The continuous
cost J = int x'Qx + 2 x'N F + F'RF dt of ``lqr.py`` over one period, with F held
and the road's share left out, is the exact quadratic form (Van Loan 1978)
x_k'Qd x_k + 2 x_k'Nd F_k + F_k'Rd F_k.

Preview: the sensor (``sim.suite.preview``) gives W_k .. W_(k+N), so w_k ..
w_(k+N-1) are known; beyond them the road is unknown (zero mean). The plant is
augmented with the shift register z_k = (w_k .. w_(k+N-1)), z_(k+1) = S z_k +
e_N w_(k+N) (S shifts up), and the LQ problem on (x, z) gives F = -K x - sum_j
Kf_j w_(k+j). Its Riccati equation splits (Tomizuka 1976): the x block is the
plain discrete Riccati equation, so K is the discrete LQR's gain for the same
cost whatever N, and the feed-forward gains are, with G = (Rd + Bd'P Bd)^-1
and the closed loop Ac = Ad - Bd K,

    Kf_j = G Bd' (Ac')^j P Ed,   j = 0 .. N-1

(``preview_gains``; tests/test_preview.py checks them against the whole
augmented Riccati equation solved by scipy and by python-control). As T -> 0
this is Hac's continuous preview law, F_ff = -int_0^tp R^-1 B' e^(Ac' s) P E W'(t + s) ds.

The state estimate is ``lqr.py``'s (the tyre deflection from the two
accelerometers; no road sensor needed for the feedback). A scan ``age`` periods
old (``road_preview_age_s``: delay, dropouts) is re-registered: its sample
j + age is the road j periods ahead, and the part beyond its end is taken level
(w = 0), so that a stale scan shortens the preview instead of shifting it.
Without a scan (``preview.range_m`` 0) the controller is the discrete LQR.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy import linalg

from controllers.lqr import LQR, LQRParams, checked_design, cost_matrices, design_model
from controllers.registry import register


def sampled(a, b, q, r, cross, period_s: float):
    """(Ad, Bd, Qd, Rd, Nd): x' = A x + B F with F held over the period, and the cost x'Qx + 2x'N F + F'RF
    integrated over it (Van Loan 1978)."""
    n, m = b.shape
    abar = np.zeros((n + m, n + m))
    abar[:n, :n], abar[:n, n:] = a, b
    held = linalg.expm(abar * period_s)
    qbar = np.block([[q, cross], [cross.T, r]])
    van_loan = linalg.expm(np.block([[-abar.T, qbar], [np.zeros_like(abar), abar]]) * period_s)
    k = n + m
    qd = van_loan[k:, k:].T @ van_loan[:k, k:]
    qd = 0.5 * (qd + qd.T)
    return held[:n, :n], held[:n, n:], qd[:n, :n], qd[n:, n:], qd[:n, n:]


def discrete_model(p: LQRParams, period_s: float):
    """(Ad, Bd, Ed, Qd, Rd, Nd) of the module text; Bd, Ed and Nd are columns."""
    a, b, e, _, _ = design_model(p)
    q, r, n = cost_matrices(p)
    size = 4
    # [x; F; W']' = [[A, B, E], [0, 0, 0], [0, 0, 0]] [x; F; W'], held over the period.
    block = np.zeros((size + 2, size + 2))
    block[:size, :size], block[:size, size], block[:size, size + 1] = a, b, e
    held = linalg.expm(block * period_s)
    _, _, qd, rd, nd = sampled(a, b.reshape(size, 1), q, r, n, period_s)  # the cost: x and F only
    return held[:size, :size], held[:size, size:size + 1], held[:size, size + 1:size + 2], qd, rd, nd


@functools.lru_cache(maxsize=32)
def discrete_design(p: LQRParams, period_s: float):
    """(Ad, Bd, Ed, P, G, K) of the sampled LQR: the model, the Riccati solution, (Rd + Bd' P Bd)^-1, K."""
    ad, bd, ed, qd, rd, nd = discrete_model(p, period_s)
    riccati = linalg.solve_discrete_are(ad, bd, qd, rd, s=nd)
    g = np.linalg.inv(rd + bd.T @ riccati @ bd)
    k = g @ (bd.T @ riccati @ ad + nd.T)
    return ad, bd, ed, riccati, g, k


def feedback_gain(p: LQRParams, period_s: float) -> np.ndarray:
    """K (shape (4,)) of F = -K x: the discrete LQR of the module text, N per state unit."""
    return discrete_design(p, period_s)[5].ravel().copy()


def preview_gains(p: LQRParams, period_s: float, samples: int) -> np.ndarray:
    """Kf_j, j = 0 .. samples - 1 (shape (samples,)), N s/m: F_ff = -sum_j Kf_j w_(k+j) (module text)."""
    ad, bd, ed, riccati, g, k = discrete_design(p, period_s)
    closed_t = (ad - bd @ k).T
    gains = np.empty(samples)
    v = riccati @ ed  # (Ac')^j P Ed
    row = g @ bd.T
    for j in range(samples):
        gains[j] = (row @ v).item()
        v = closed_t @ v
    return gains


def scan_rates(scan, age_s, period_s: float) -> np.ndarray:
    """The road rates (rows, N), m/s, of scans of N + 1 heights (one, or rows of them) ``age_s`` old (one age, or
    one a row): each re-registered by its age, the road level beyond its end (module text)."""
    rows = np.atleast_2d(np.asarray(scan, dtype=float))
    samples = rows.shape[1] - 1
    ages = np.broadcast_to(np.asarray(age_s, dtype=float).reshape(-1), rows.shape[:1])
    shift = np.rint(ages / period_s).astype(np.int64)
    if np.any(shift):
        index = np.minimum(np.arange(samples + 1)[None, :] + np.maximum(shift, 0)[:, None], samples)
        rows = np.take_along_axis(rows, index, axis=1)
    return np.diff(rows, axis=1) / period_s


def sampled_gain_and_loop(p: LQRParams, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """K (shape (4,)) and the closed loop Ad - Bd K, the pair ``checked_design`` checks."""
    ad, bd, _, _, _, k = discrete_design(p, period_s)
    return k.ravel().copy(), ad - bd @ k


@functools.lru_cache(maxsize=32)
def _sampled_design(name: str, p: LQRParams, period_s: float) -> np.ndarray:
    """The checked discrete gain, once per (name, parameters, period) in a process (read-only: copy it)."""
    gain = checked_design(name, p, lambda: sampled_gain_and_loop(p, period_s), discrete=True)
    gain.flags.writeable = False
    return gain


@register("preview_lqr")
class PreviewLQR(LQR):
    """F = -K x_hat - sum_j Kf_j w_(k+j), clipped to the force limit; see the module text.

    Reads ``road_preview`` and ``road_preview_age_s`` (``sim.suite.preview``) when the bus
    has the sensor; vectorised over buses or corners (scans of shape (n, N + 1)).
    """

    Params = LQRParams  # the cost keys and design model of controllers/lqr.py
    vectorised = True
    design_name = "preview_lqr"
    uses_preview = True  # sim.run warns when the sensor is off, and about the controllers that ignore it

    def __init__(self, params, control_period_s, force_limit_n=None):
        super().__init__(params, control_period_s, force_limit_n)
        self.gain = _sampled_design(self.design_name, params, self.control_period_s).copy()
        self._preview = {}  # N -> Kf

    def linear_form(self, sampled: bool = False):
        """Refused: ``sim.analysis.frequency``'s loop has no input for the road ahead, and the LQR's form
        (which ``isinstance`` would give) would describe this controller without its preview."""
        from sim.analysis.frequency import NotLinearError

        raise NotLinearError("preview_lqr reads the road ahead (road_preview), an input the frequency-domain "
                             "loop of sim.analysis.frequency does not have")

    def preview_gains(self, samples: int) -> np.ndarray:
        """Kf for a scan of ``samples`` + 1 points (cached)."""
        if samples not in self._preview:
            self._preview[samples] = preview_gains(self.params, self.control_period_s, samples)
        return self._preview[samples]

    def feedforward(self, scan, age_s) -> np.ndarray:
        """-sum_j Kf_j w_(k+j) from a scan (N + 1 heights, m; or (n, N + 1)) ``age_s`` old, N."""
        scan = np.asarray(scan, dtype=float)
        if scan.shape[-1] < 2:
            return np.zeros(scan.shape[:-1])[()]
        rates = scan_rates(scan, age_s, self.control_period_s)  # w_k .. w_(k+N-1), m/s
        force = -(rates @ self.preview_gains(rates.shape[1]))
        return force.reshape(scan.shape[:-1])[()]

    def __call__(self, observation):
        scan = observation.get("road_preview")
        if scan is None:  # no sensor: the discrete LQR's feedback alone (the float path included)
            return super().__call__(observation)
        x1, x2, x3, x4 = self.state_estimate(observation)
        k1, k2, k3, k4 = self.gain
        force = -(k1 * x1 + k2 * x2 + k3 * x3 + k4 * x4)
        force = force + self.feedforward(scan, observation.get("road_preview_age_s", 0.0))
        return self.clip(np.asarray(force)[()])
