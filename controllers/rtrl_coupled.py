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

Cost (the full bus: S is 48 x 960): the step is S' and Q' = WH S', a pass over S each. S' is one
pass per row (self-feedback, output feedback, E(u) and the tanh slope together); Q' takes four rows
of S into two outputs at a time, so that each row is read once per two outputs instead of once per
output and sum; the Gram matrix runs four of its sums side by side (four chains of additions, not
one), and Q' x goes output by output. Every element's sum adds its terms in the same order as the
plain loops (row by row, output by output, weight by weight), so results are those loops' bit for
bit (``uint64`` indices only keep numba from testing for negative indices, which blocks vector
instructions); a zero output weight is still skipped, never added.

Tests check the sensitivities and one update against ``torch.autograd`` to
1e-12 and, with the cross-station weights held at zero, that the kernel gives
the four decoupled networks of ``controllers.rtrl_compiled`` (tests/test_nn_coupled.py).
"""

from __future__ import annotations

import math

import numpy as np

from controllers.numba_cache import cached_njit
from controllers.rtrl import NORMALISE_EPS


@cached_njit(fastmath=False)
def forward_step(WI, WH, h, S, Q, a, y, qsum, u, feedback_of, alpha, beta, n_linear):  # pragma: no cover - compiled
    n, n_inputs = WI.shape
    n_out, n_params = Q.shape
    y_sum = 0.0
    for o in range(n_out):
        y_sum += y[o]
    summed = False  # J all ones: a neuron fed the sum of the outputs, its sensitivities' sum sum_o Q_o
    for i in range(n):
        summed |= feedback_of[i] < 0
    if summed:
        for p in range(n_params):  # output by output (each element's sum in the order of o)
            qsum[p] = 0.0
        for o in range(n_out):
            for p in range(n_params):
                qsum[p] += Q[o, p]
    for i in range(n):
        total = 0.0
        for k in range(n_inputs):
            total += WI[i, k] * u[k]
        o = feedback_of[i]
        a[i] = total + beta * h[i] + alpha * (y_sum if o < 0 else y[o])
    # S' = g (beta S + alpha Jf Q + E(u)), a row in one pass: each element's operations in that order
    # (uint64 indices: no test for a negative index, so that the loops that start past 0 compile to vector
    # instructions)
    fed_sum = qsum.reshape((1, n_params))
    for i in range(n):
        o = feedback_of[i]
        fed = Q if o >= 0 else fed_sum
        r = max(o, 0)
        start, stop, end = np.uint64(i * n_inputs), np.uint64((i + 1) * n_inputs), np.uint64(n_params)
        if i < n_linear:
            for p in range(start):
                S[i, p] = beta * S[i, p] + alpha * fed[r, p]
            for p in range(start, stop):
                S[i, p] = beta * S[i, p] + alpha * fed[r, p] + u[p - start]
            for p in range(stop, end):
                S[i, p] = beta * S[i, p] + alpha * fed[r, p]
        else:
            h[i] = value = math.tanh(a[i])
            slope = 1.0 - value * value
            for p in range(start):
                S[i, p] = (beta * S[i, p] + alpha * fed[r, p]) * slope
            for p in range(start, stop):
                S[i, p] = (beta * S[i, p] + alpha * fed[r, p] + u[p - start]) * slope
            for p in range(stop, end):
                S[i, p] = (beta * S[i, p] + alpha * fed[r, p]) * slope
    for i in range(n_linear):
        h[i] = a[i]
    offset = n * n_inputs
    for o in range(n_out):
        for p in range(n_params):
            Q[o, p] = 0.0
    # Q' = WH S', four rows of S into two outputs in one pass over the columns (each row is read once for
    # both); each element's sum still adds the rows one by one in row order, and skips a zero weight (a
    # held cross-station weight adds nothing)
    for first in range(0, n, 4):
        i0, i1, i2, i3 = first, first + 1, first + 2, first + 3
        four = first + 4 <= n
        o = 0
        while o < n_out:
            whole = four and WH[o, i0] != 0.0 and WH[o, i1] != 0.0 and WH[o, i2] != 0.0 and WH[o, i3] != 0.0
            if whole and o + 1 < n_out and WH[o + 1, i0] != 0.0 and WH[o + 1, i1] != 0.0 and \
                    WH[o + 1, i2] != 0.0 and WH[o + 1, i3] != 0.0:
                w0, w1, w2, w3 = WH[o, i0], WH[o, i1], WH[o, i2], WH[o, i3]
                v0, v1, v2, v3 = WH[o + 1, i0], WH[o + 1, i1], WH[o + 1, i2], WH[o + 1, i3]
                for p in range(n_params):
                    s0, s1, s2, s3 = S[i0, p], S[i1, p], S[i2, p], S[i3, p]
                    Q[o, p] = Q[o, p] + w0 * s0 + w1 * s1 + w2 * s2 + w3 * s3
                    Q[o + 1, p] = Q[o + 1, p] + v0 * s0 + v1 * s1 + v2 * s2 + v3 * s3
                o += 2
                continue
            if whole:
                w0, w1, w2, w3 = WH[o, i0], WH[o, i1], WH[o, i2], WH[o, i3]
                for p in range(n_params):
                    Q[o, p] = Q[o, p] + w0 * S[i0, p] + w1 * S[i1, p] + w2 * S[i2, p] + w3 * S[i3, p]
            else:
                for i in range(first, min(first + 4, n)):
                    weight = WH[o, i]
                    if weight != 0.0:
                        for p in range(n_params):
                            Q[o, p] += weight * S[i, p]
            o += 1
    for o in range(n_out):
        output = 0.0
        for i in range(n):
            Q[o, offset + o * n + i] += h[i]
            output += WH[o, i] * h[i]
        y[o] = output


@cached_njit(fastmath=False)
def _pair(k):  # pragma: no cover - compiled
    """(o, r), r <= o, of the k-th element of a lower triangle read row by row."""
    o = 0
    while k > o:
        k -= o + 1
        o += 1
    return o, k


@cached_njit(fastmath=False)
def learn_step(theta, velocity, Q, free, error, gram, x, qx, learning_rate, momentum, normalised, leakage, bound,
           alpha, beta, wh_start, n_hidden, bound_per_output):  # pragma: no cover - compiled
    """The on-line step (module text) on Q' from ``forward_step``; ``gram``, ``x`` and ``qx`` (one per
    weight: Q' x) are scratch (the kernel and the batched loop lend ``forward_step``'s ``qsum`` as ``qx``)."""
    n_out, n_params = Q.shape
    for o in range(n_out):
        x[o] = learning_rate * error[o]
    if normalised:
        # the Gram matrix Q Q' (free weights). Up to four outputs: its ten sums side by side from one
        # read of each column (an output past the last is the last again: its sums are computed twice);
        # more: four at a time. Each sums over p in order, as one sum after another would.
        if 2 <= n_out <= 4:
            a1, a2, a3 = 1, min(2, n_out - 1), min(3, n_out - 1)
            g00 = g10 = g11 = g20 = g21 = g22 = g30 = g31 = g32 = g33 = 0.0
            for p in range(n_params):
                if free[p]:
                    q0, q1, q2, q3 = Q[0, p], Q[a1, p], Q[a2, p], Q[a3, p]
                    g00 += q0 * q0
                    g10 += q1 * q0
                    g11 += q1 * q1
                    g20 += q2 * q0
                    g21 += q2 * q1
                    g22 += q2 * q2
                    g30 += q3 * q0
                    g31 += q3 * q1
                    g32 += q3 * q2
                    g33 += q3 * q3
            gram[0, 0] = g00
            gram[a1, 0] = gram[0, a1] = g10
            gram[a1, a1] = g11
            gram[a2, 0] = gram[0, a2] = g20
            gram[a2, a1] = gram[a1, a2] = g21
            gram[a2, a2] = g22
            gram[a3, 0] = gram[0, a3] = g30
            gram[a3, a1] = gram[a1, a3] = g31
            gram[a3, a2] = gram[a2, a3] = g32
            gram[a3, a3] = g33
        else:
            n_pairs = n_out * (n_out + 1) // 2
            whole = n_pairs - n_pairs % 4
            for first in range(0, whole, 4):
                o0, r0 = _pair(first)
                o1, r1 = _pair(first + 1)
                o2, r2 = _pair(first + 2)
                o3, r3 = _pair(first + 3)
                t0 = t1 = t2 = t3 = 0.0
                for p in range(n_params):
                    if free[p]:
                        t0 += Q[o0, p] * Q[r0, p]
                        t1 += Q[o1, p] * Q[r1, p]
                        t2 += Q[o2, p] * Q[r2, p]
                        t3 += Q[o3, p] * Q[r3, p]
                gram[o0, r0] = gram[r0, o0] = t0
                gram[o1, r1] = gram[r1, o1] = t1
                gram[o2, r2] = gram[r2, o2] = t2
                gram[o3, r3] = gram[r3, o3] = t3
            for k in range(whole, n_pairs):
                o, r = _pair(k)
                total = 0.0
                for p in range(n_params):
                    if free[p]:
                        total += Q[o, p] * Q[r, p]
                gram[o, r] = gram[r, o] = total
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
    for p in range(n_params):  # Q' x, output by output (each element's sum in the order of o)
        qx[p] = 0.0
    for o in range(n_out):
        for p in range(n_params):
            qx[p] += x[o] * Q[o, p]
    for p in range(n_params):
        step = qx[p] + momentum * velocity[p] if free[p] else 0.0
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
        learn_step(self.theta, self.velocity, self.Q, self.free, self._error, self._gram, self._x, self._qsum,
                   float(learning_rate), float(momentum), bool(normalised), float(leakage), bound, self.alpha,
                   self.beta, self.n_hidden * self.n_inputs, self.n_hidden, self.bound_per_output)

    def recurrence_gain(self) -> float:
        """The bound the learning step keeps: beta + alpha ||WH||_1 (J all ones) or its largest per-output value."""
        norms = np.abs(self.WH).sum(axis=1)
        return self.beta + self.alpha * float(norms.max() if self.bound_per_output else norms.sum())

    def to_network_weights(self) -> dict[str, np.ndarray]:
        """WI1, WI2, WH1, WH2 of ``recurrent_hybrid.RecurrentHybrid`` (copies)."""
        nl = self.n_linear
        return {"WI1": self.WI[:nl].copy(), "WI2": self.WI[nl:].copy(),
                "WH1": self.WH[:, :nl].copy(), "WH2": self.WH[:, nl:].copy()}
