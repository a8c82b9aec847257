"""Per-step kernel of a recurrent hybrid network with several outputs (the coupled neural scheme), compiled.

The same equations as ``controllers.rtrl`` (Eqs. 3-5 of the paper), for nO
outputs instead of one, with the two things the coupled network of
``controllers.nn_coupled`` needs:

- an output-feedback pattern: the paper's J is all ones, so every hidden
  neuron gets alpha * sum_o y_o (``feedback_of[i] = -1``); or hidden neuron i
  gets its own station's output alone, alpha * y_o (``feedback_of[i] = o``);
- a mask of the weights that learn (``free``): a held weight keeps its value
  (zero for the cross-station weights of ``coupling: none``).

Weights are one flat vector theta = [WI (nH x nI), WH (nO x nH)], each
row-major (not ``recurrent_hybrid.flat_weights``'s order when nO > 1: use
``to_network_weights``). With h = [x1; x2], one step with input u is

    a = WI u + beta h + alpha Jf y      h' = [a_lin; tanh(a_nl)]      y' = WH h'

and the real-time recurrent learning sensitivities S = dh/dtheta (nH x P),
Q = dy/dtheta (nO x P) follow

    S' = diag(g) (E(u) + beta S + alpha Jf Q),    Q' = WH S' + [0; h' in row o's WH columns].

The on-line step moves y along the errors e (nO), descending L = -e . y:
plain, d theta = lr Q' e (Table 2's gradient step); normalised, the least-norm
step that moves y by lr e to first order, d theta = Q' (eps I + Q Q')^-1 lr e
(Q restricted to the free weights): for one output exactly
``controllers.rtrl``'s lr e q / (eps + |q|^2), and for outputs whose free
weights are disjoint (``coupling: none``) that step for each output. Then
momentum, leakage and the recurrence bound as ``controllers.rtrl``, the bound
on the network's own contraction: beta + alpha ||WH||_1 <= rho with J all
ones (every hidden neuron sees every output), beta + alpha ||WH_o||_1 <= rho
for each output o with the station feedback.

``forward_step`` and ``learn_step`` are the step's two halves, on plain arrays: the kernel calls them,
and so does the compiled batched loop (``sim.batch.nn_coupled_law``, a network per copy).

Tests check the sensitivities and one update against ``torch.autograd`` to
1e-12 and, with the cross-station weights held at zero, that the kernel gives
the four decoupled networks of ``controllers.rtrl_compiled`` (tests/test_nn_coupled.py).
"""

from __future__ import annotations

import math

import numpy as np

from controllers.numba_cache import cached_njit
from controllers.rtrl import NORMALISE_EPS
from controllers.rtrl_compiled import activate


@cached_njit(fastmath=False)
def forward_step(WI, WH, h, S, Q, a, y, qsum, u, feedback_of, alpha, beta, n_linear):  # pragma: no cover - compiled
    n, n_inputs = WI.shape
    n_out, n_params = Q.shape
    y_sum = 0.0
    for o in range(n_out):
        y_sum += y[o]
    for p in range(n_params):
        total = 0.0
        for o in range(n_out):
            total += Q[o, p]
        qsum[p] = total
    for i in range(n):
        total = 0.0
        for k in range(n_inputs):
            total += WI[i, k] * u[k]
        o = feedback_of[i]
        a[i] = total + beta * h[i] + alpha * (y_sum if o < 0 else y[o])
    for i in range(n):
        o = feedback_of[i]
        if o < 0:
            for p in range(n_params):
                S[i, p] = beta * S[i, p] + alpha * qsum[p]
        else:
            for p in range(n_params):
                S[i, p] = beta * S[i, p] + alpha * Q[o, p]
        for k in range(n_inputs):
            S[i, i * n_inputs + k] += u[k]
    activate(h, S, a, n_linear)
    offset = n * n_inputs
    for o in range(n_out):
        for p in range(n_params):
            Q[o, p] = 0.0
        for i in range(n):
            weight = WH[o, i]
            if weight != 0.0:  # a held cross-station weight adds nothing (and costs nothing)
                for p in range(n_params):
                    Q[o, p] += weight * S[i, p]
        output = 0.0
        for i in range(n):
            Q[o, offset + o * n + i] += h[i]
            output += WH[o, i] * h[i]
        y[o] = output


@cached_njit(fastmath=False)
def learn_step(theta, velocity, Q, free, error, gram, x, learning_rate, momentum, normalised, leakage, bound,
           alpha, beta, wh_start, n_hidden, bound_per_output):  # pragma: no cover - compiled
    n_out, n_params = Q.shape
    for o in range(n_out):
        x[o] = learning_rate * error[o]
    if normalised:
        for o in range(n_out):
            for r in range(o + 1):
                total = 0.0
                for p in range(n_params):
                    if free[p]:
                        total += Q[o, p] * Q[r, p]
                gram[o, r] = total
                gram[r, o] = total
        for o in range(n_out):
            gram[o, o] = NORMALISE_EPS + gram[o, o]
        # Gaussian elimination without pivoting (the matrix is symmetric positive definite): on a
        # diagonal matrix it gives x_o = lr e_o / (eps + |q_o|^2) exactly, as controllers.rtrl.
        for k in range(n_out):
            for r in range(k + 1, n_out):
                factor = gram[r, k] / gram[k, k]
                if factor != 0.0:
                    for c in range(k, n_out):
                        gram[r, c] -= factor * gram[k, c]
                    x[r] -= factor * x[k]
        for r in range(n_out - 1, -1, -1):
            total = x[r]
            for c in range(r + 1, n_out):
                total -= gram[r, c] * x[c]
            x[r] = total / gram[r, r]
    keep = 1.0 - leakage
    for p in range(n_params):
        if free[p]:
            total = 0.0
            for o in range(n_out):
                total += x[o] * Q[o, p]
            step = total + momentum * velocity[p]
        else:
            step = 0.0
        velocity[p] = step
        theta[p] = (theta[p] + step) * keep
    if bound == bound:  # not NaN: a recurrence bound is set
        allowed = (bound - beta) / alpha
        if bound_per_output:
            for o in range(n_out):
                start = wh_start + o * n_hidden
                norm = 0.0
                for p in range(start, start + n_hidden):
                    norm += abs(theta[p])
                if norm > allowed:
                    factor = allowed / norm
                    for p in range(start, start + n_hidden):
                        theta[p] *= factor
        else:
            norm = 0.0
            for p in range(wh_start, n_params):
                norm += abs(theta[p])
            if norm > allowed:
                factor = allowed / norm
                for p in range(wh_start, n_params):
                    theta[p] *= factor


class CoupledRTRLKernel:
    """State, weights and RTRL sensitivities of one recurrent hybrid network with ``n_outputs`` outputs.

    Args:
        n_inputs, n_linear, n_nonlinear, n_outputs: layer sizes (hidden: linear neurons first).
        alpha, beta: output-feedback and self-feedback gains of Eqs. (3)-(4).
        theta: initial weights, flat [WI, WH] (copied).
        feedback_of: per hidden neuron, the output fed back to it, or -1 for the sum of all (J all ones).
        free: per weight, whether it learns (default: all).
    """

    def __init__(self, n_inputs: int, n_linear: int, n_nonlinear: int, n_outputs: int, alpha: float,
                 beta: float, theta: np.ndarray, feedback_of=None, free=None):
        n = n_linear + n_nonlinear
        self.n_inputs, self.n_linear, self.n_nonlinear, self.n_outputs = n_inputs, n_linear, n_nonlinear, n_outputs
        self.n_hidden = n
        self.n_params = n * n_inputs + n_outputs * n
        self.alpha, self.beta = float(alpha), float(beta)
        theta = np.array(theta, dtype=np.float64).reshape(-1)
        if theta.shape != (self.n_params,):
            raise ValueError(f"theta has {theta.size} values, the sizes want {self.n_params}")
        self.theta = theta
        self.WI = theta[: n * n_inputs].reshape(n, n_inputs)  # views: updates of theta show here
        self.WH = theta[n * n_inputs:].reshape(n_outputs, n)
        self.feedback_of = np.full(n, -1, dtype=np.int64) if feedback_of is None else \
            np.asarray(feedback_of, dtype=np.int64).copy()
        if self.feedback_of.shape != (n,) or not ((self.feedback_of >= -1) & (self.feedback_of < n_outputs)).all():
            raise ValueError(f"feedback_of must give each of the {n} hidden neurons an output index or -1")
        all_ones, own = (self.feedback_of == -1).all(), (self.feedback_of >= 0).all()
        if not (all_ones or own):
            raise ValueError("feedback_of must be all -1 (J all ones) or all output indices (station feedback)")
        self.bound_per_output = bool(own)
        self.free = np.ones(self.n_params, dtype=np.bool_) if free is None else np.asarray(free, dtype=np.bool_).copy()
        if self.free.shape != (self.n_params,):
            raise ValueError(f"free must hold one flag per weight ({self.n_params})")
        self.velocity = np.zeros(self.n_params)
        self.h = np.zeros(n)
        self.y = np.zeros(n_outputs)
        self.S = np.zeros((n, self.n_params))
        self.Q = np.zeros((n_outputs, self.n_params))
        self._a = np.zeros(n)
        self._qsum = np.zeros(self.n_params)
        self._gram = np.zeros((n_outputs, n_outputs))
        self._x = np.zeros(n_outputs)
        self._error = np.zeros(n_outputs)

    def reset_state(self) -> None:
        """Zeroes the network state and its sensitivities; keeps the weights."""
        self.h[:] = 0.0
        self.y[:] = 0.0
        self.S[:] = 0.0
        self.Q[:] = 0.0
        self.velocity[:] = 0.0

    def forward(self, u: np.ndarray) -> np.ndarray:
        """Advances Eqs. (3)-(5) by one step with input ``u``; returns y (the kernel's own array); updates S, Q."""
        forward_step(self.WI, self.WH, self.h, self.S, self.Q, self._a, self.y, self._qsum,
                 np.asarray(u, dtype=np.float64), self.feedback_of, self.alpha, self.beta, self.n_linear)
        return self.y

    def learn(self, error, learning_rate: float, momentum: float, normalised: bool, leakage: float = 0.0,
              recurrence_bound: float | None = None) -> None:
        """One on-line step that moves y along ``error`` (one per output); module text."""
        self._error[:] = error
        bound = math.nan if recurrence_bound is None else float(recurrence_bound)
        learn_step(self.theta, self.velocity, self.Q, self.free, self._error, self._gram, self._x, float(learning_rate),
               float(momentum), bool(normalised), float(leakage), bound, self.alpha, self.beta,
               self.n_hidden * self.n_inputs, self.n_hidden, self.bound_per_output)

    def recurrence_gain(self) -> float:
        """The bound the learning step keeps: beta + alpha ||WH||_1 (J all ones) or its largest per-output value."""
        norms = np.abs(self.WH).sum(axis=1)
        return self.beta + self.alpha * float(norms.max() if self.bound_per_output else norms.sum())

    def to_network_weights(self) -> dict[str, np.ndarray]:
        """WI1, WI2, WH1, WH2 of ``recurrent_hybrid.RecurrentHybrid`` (copies)."""
        nl = self.n_linear
        return {"WI1": self.WI[:nl].copy(), "WI2": self.WI[nl:].copy(),
                "WH1": self.WH[:, :nl].copy(), "WH2": self.WH[:, nl:].copy()}
