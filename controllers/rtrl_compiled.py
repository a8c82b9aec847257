"""The RTRL kernel of ``controllers.rtrl`` compiled with numba: the same arithmetic, no numpy call overhead.

The numpy kernel spends its ~15 us per step in the overhead of about twenty
small numpy calls, not in arithmetic (a 12 x 60 sensitivity matrix). These
loops do the same operations in compiled code. Sums run in a different order
from numpy's, so results agree to rounding (tests: 1e-12 against
``torch.autograd`` and the numpy kernel), not bit for bit. ``step_one`` (one network's forward pass
and update on a flat row of weights) is what ``CompiledRTRLBatch`` and the compiled batched loop
(``sim.batch.nn_law``) both run, so a batch's copy is the single kernel's run bit for bit.
Compiled on first use and cached beside this file (``controllers.numba_cache.cached_njit``).
"""

from __future__ import annotations

import math

import numpy as np

from controllers.numba_cache import cached_njit
from controllers.rtrl import NORMALISE_EPS, RTRLKernel


@cached_njit(fastmath=False)
def activate(h, S, a, n_linear):  # pragma: no cover - compiled
    """h = a for the first ``n_linear`` neurons, tanh(a) for the rest, each sensitivity row of a tanh
    neuron times its slope 1 - h^2 (the forward pass's last stage; the coupled kernel's too)."""
    n_params = S.shape[1]
    for i in range(h.shape[0]):
        if i < n_linear:
            h[i] = a[i]
        else:
            value = math.tanh(a[i])
            h[i] = value
            slope = 1.0 - value * value
            for p in range(n_params):
                S[i, p] *= slope


@cached_njit(fastmath=False)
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
    activate(h, S, a, n_linear)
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


@cached_njit(fastmath=False)
def _learn(theta, velocity, q, error, learning_rate, momentum, normalised, leakage, bound, alpha, beta,
           wh_start):  # pragma: no cover - compiled
    scale = learning_rate * error
    if normalised:
        total = 0.0
        for p in range(q.shape[0]):
            total += q[p] * q[p]
        scale /= NORMALISE_EPS + total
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


@cached_njit(fastmath=False)
def step_one(theta, velocity, h, S, q, a, u, y, error, learn, learning_rate, momentum, normalised, leakage, bound,
             alpha, beta, n_linear):  # pragma: no cover - compiled
    """One network whose weights are the flat row ``theta`` (WI row-major, then WH): ``_forward`` from the
    last output ``y``, then (if ``learn``) ``_learn`` from ``error``, the single kernel's operations in its
    order; returns the new y. What ``_step_batch`` and the compiled batched loop (``sim.batch.nn_law``) run."""
    wh_start = S.shape[0] * u.shape[0]
    output = _forward(theta[:wh_start].reshape((S.shape[0], u.shape[0])), theta[wh_start:], h, S, q, a, u, alpha,
                      beta, y, n_linear)
    if learn:
        _learn(theta, velocity, q, error, learning_rate, momentum, normalised, leakage, bound, alpha, beta, wh_start)
    return output


@cached_njit(fastmath=False)
def _step_batch(theta, velocity, h, S, q, a, y, u, errors, learn, learning_rate, momentum, normalised,
                leakage, bound, alpha, beta, n_linear):  # pragma: no cover - compiled
    """``step_one`` for every copy c on copy c's rows, so each copy does the single kernel's operations
    in its order (bit for bit)."""
    for c in range(theta.shape[0]):
        y[c] = step_one(theta[c], velocity[c], h[c], S[c], q[c], a[c], u[c], y[c], errors[c], learn, learning_rate,
                        momentum, normalised, leakage, bound, alpha, beta, n_linear)


class CompiledRTRLBatch:
    """The state of ``CompiledRTRLKernel`` for ``n_copies`` independent networks, stepped in one call.

    Every array of the single kernel gains a leading copy axis (weights, momentum, hidden state,
    sensitivities), each copy starting from ``theta``. ``step`` advances all copies by one control
    step (forward, then the on-line update) with one compiled call.
    """

    def __init__(self, n_copies: int, n_inputs: int, n_linear: int, n_nonlinear: int, alpha: float, beta: float,
                 theta: np.ndarray):
        n = n_linear + n_nonlinear
        self.n_copies, self.n_inputs, self.n_linear, self.n_hidden = n_copies, n_inputs, n_linear, n
        self.alpha, self.beta = float(alpha), float(beta)
        self.n_params = n * n_inputs + n
        theta = np.asarray(theta, dtype=np.float64).reshape(-1)
        if theta.shape != (self.n_params,):
            raise ValueError(f"theta has {theta.size} values, the sizes want {self.n_params}")
        self.theta = np.tile(theta, (n_copies, 1))
        self.WI = self.theta[:, : n * n_inputs].reshape(n_copies, n, n_inputs)  # views of theta
        self.WH = self.theta[:, n * n_inputs:]
        assert np.shares_memory(self.WI, self.theta) and np.shares_memory(self.WH, self.theta)
        self.velocity = np.zeros((n_copies, self.n_params))
        self.h = np.zeros((n_copies, n))
        self.y = np.zeros(n_copies)
        self.S = np.zeros((n_copies, n, self.n_params))
        self.q = np.zeros((n_copies, self.n_params))
        self._a = np.zeros((n_copies, n))

    def step(self, u: np.ndarray, errors: np.ndarray, learn: bool, learning_rate: float, momentum: float,
             normalised: bool, leakage: float = 0.0, recurrence_bound: float | None = None) -> np.ndarray:
        """Advances every copy with its input row ``u[c]`` and (if ``learn``) learns from ``errors[c]``,
        as ``forward`` then ``learn`` of the single kernel; returns y of every copy (a view: copy to keep)."""
        bound = math.nan if recurrence_bound is None else float(recurrence_bound)
        _step_batch(self.theta, self.velocity, self.h, self.S, self.q, self._a, self.y,
                    np.ascontiguousarray(u, dtype=np.float64), np.ascontiguousarray(errors, dtype=np.float64),
                    bool(learn), float(learning_rate), float(momentum), bool(normalised), float(leakage), bound,
                    self.alpha, self.beta, self.n_linear)
        return self.y
