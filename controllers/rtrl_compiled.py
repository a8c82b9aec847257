"""The RTRL kernel of ``controllers.rtrl`` compiled with numba: the same arithmetic, no numpy call overhead.

The numpy kernel spends its ~15 us per step in the overhead of about twenty
small numpy calls, not in arithmetic (a 12 x 60 sensitivity matrix). These
loops do the same operations in compiled code. Sums run in a different order
from numpy's, so results agree to rounding (tests: 1e-12 against
``torch.autograd`` and the numpy kernel), not bit for bit.
Compiled on first use and cached beside this file (``cache=True``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from controllers.rtrl import _NORMALISE_EPS, RTRLKernel


@numba.njit(cache=True, fastmath=False)
def _forward(WI, WH, h, S, q, a, u, alpha, beta, y, n_linear):  # pragma: no cover - compiled
    n, n_inputs = WI.shape
    n_params = S.shape[1]
    for i in range(n):
        total = 0.0
        for k in range(n_inputs):
            total += WI[i, k] * u[k]
        a[i] = total + beta * h[i] + alpha * y
    for i in range(n):
        for p in range(n_params):
            S[i, p] = beta * S[i, p] + alpha * q[p]
        for k in range(n_inputs):
            S[i, i * n_inputs + k] += u[k]
    for i in range(n):
        if i < n_linear:
            h[i] = a[i]
        else:
            value = math.tanh(a[i])
            h[i] = value
            slope = 1.0 - value * value
            for p in range(n_params):
                S[i, p] *= slope
    for p in range(n_params):
        total = 0.0
        for i in range(n):
            total += WH[i] * S[i, p]
        q[p] = total
    offset = n * n_inputs
    output = 0.0
    for i in range(n):
        q[offset + i] += h[i]
        output += WH[i] * h[i]
    return output


@numba.njit(cache=True, fastmath=False)
def _learn(theta, velocity, q, error, learning_rate, momentum, normalised, leakage, bound, alpha, beta,
           wh_start):  # pragma: no cover - compiled
    scale = learning_rate * error
    if normalised:
        total = 0.0
        for p in range(q.shape[0]):
            total += q[p] * q[p]
        scale /= _NORMALISE_EPS + total
    keep = 1.0 - leakage
    for p in range(q.shape[0]):
        step = q[p] * scale + momentum * velocity[p]
        velocity[p] = step
        theta[p] = (theta[p] + step) * keep
    if bound == bound:  # not NaN: a recurrence bound is set
        norm = 0.0
        for p in range(wh_start, theta.shape[0]):
            norm += abs(theta[p])
        allowed = (bound - beta) / alpha
        if norm > allowed:
            factor = allowed / norm
            for p in range(wh_start, theta.shape[0]):
                theta[p] *= factor


class CompiledRTRLKernel(RTRLKernel):
    """``RTRLKernel`` with ``forward`` and ``learn`` compiled; same state, same API."""

    def forward(self, u: np.ndarray) -> float:
        self.y = _forward(self.WI, self.WH, self.h, self.S, self.q, self._a, np.asarray(u, dtype=np.float64),
                          self.alpha, self.beta, self.y, self.n_linear)
        return self.y

    def learn(self, error: float, learning_rate: float, momentum: float, normalised: bool,
              leakage: float = 0.0, recurrence_bound: float | None = None) -> None:
        bound = math.nan if recurrence_bound is None else float(recurrence_bound)
        _learn(self.theta, self.velocity, self.q, float(error), float(learning_rate), float(momentum),
               bool(normalised), float(leakage), bound, self.alpha, self.beta, self.n_hidden * self.n_inputs)
