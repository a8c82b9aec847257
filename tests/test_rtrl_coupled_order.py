"""controllers/rtrl_coupled.py's blocked loops against the plain loops they replaced, bit for bit.

``forward_step`` and ``learn_step`` read several rows of S and Q per pass and run several sums side
by side, but every element's sum must add its terms in the plain loops' order (row by row, output by
output, weight by weight) and skip a zero output weight, so that traces and learnt networks stay what
they were. The plain loops are written out here (the kernel before it was blocked), compiled by numba
as the kernel is (and cached on disk as it is, ``cached_njit``: 1 s of CPU to compile), and both are run on
the same networks: every size case of the blocks (hidden counts that are not a multiple of four, one to four
outputs), J all ones and the station feedback, held cross-station weights, zero weights, the plain and the
normalised step.
"""

import math

import numpy as np
import pytest

from controllers.nn_coupled import Layout
from controllers.numba_cache import cached_njit
from controllers.rtrl import NORMALISE_EPS
from controllers.rtrl_coupled import CoupledRTRLKernel

_STATE = ("theta", "velocity", "h", "y", "S", "Q")


@cached_njit(fastmath=False)
def _plain_forward(WI, WH, h, S, Q, a, y, qsum, u, feedback_of, alpha, beta, n_linear):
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
        for p in range(n_params):
            S[i, p] = beta * S[i, p] + alpha * (qsum[p] if o < 0 else Q[o, p])
        for k in range(n_inputs):
            S[i, i * n_inputs + k] += u[k]
    for i in range(n):
        if i < n_linear:
            h[i] = a[i]
        else:
            value = math.tanh(a[i])
            h[i] = value
            for p in range(n_params):
                S[i, p] *= 1.0 - value * value
    offset = n * n_inputs
    for o in range(n_out):
        for p in range(n_params):
            Q[o, p] = 0.0
        for i in range(n):
            if WH[o, i] != 0.0:
                for p in range(n_params):
                    Q[o, p] += WH[o, i] * S[i, p]
        output = 0.0
        for i in range(n):
            Q[o, offset + o * n + i] += h[i]
            output += WH[o, i] * h[i]
        y[o] = output


@cached_njit(fastmath=False)
def _plain_learn(theta, velocity, Q, free, error, gram, x, learning_rate, momentum, normalised, leakage, bound,
                 alpha, beta, wh_start, n_hidden, bound_per_output):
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
        step = 0.0
        if free[p]:
            total = 0.0
            for o in range(n_out):
                total += x[o] * Q[o, p]
            step = total + momentum * velocity[p]
        velocity[p] = step
        theta[p] = (theta[p] + step) * keep
    if bound == bound:
        allowed = (bound - beta) / alpha
        groups = n_out if bound_per_output else 1
        size = n_hidden if bound_per_output else n_params - wh_start
        for g in range(groups):
            start = wh_start + g * size
            norm = 0.0
            for p in range(start, start + size):
                norm += abs(theta[p])
            if norm > allowed:
                for p in range(start, start + size):
                    theta[p] *= allowed / norm


def _kernel(layout, feedback, coupling, rng, zeros):
    own = layout.own_weights()
    theta = rng.uniform(-0.3, 0.3, own.size) * (1.0 if coupling == "full" else own)
    if zeros:
        theta[rng.random(own.size) < 0.2] = 0.0
    station = layout.hidden_station()
    return CoupledRTRLKernel(layout.n_stations * layout.n_inputs, layout.n_stations * layout.n_linear,
                             layout.n_stations * layout.n_nonlinear, layout.n_stations, 0.8, 0.8, theta,
                             station if feedback == "station" else np.full(station.size, -1),
                             own if coupling == "none" else None)


_CASES = [  # (stations, inputs, linear, tanh per station), feedback, coupling, some weights zero
    ((4, 4, 6, 6), "station", "full", False),  # the full bus's network
    ((4, 4, 6, 6), "station", "full", True),
    ((4, 3, 2, 3), "all", "full", False),
    ((4, 3, 2, 3), "station", "none", False),
    ((3, 2, 5, 0), "station", "full", True),  # 15 hidden: a block of three rows, three outputs
    ((2, 3, 1, 2), "all", "none", False),  # 6 hidden, two outputs
    ((1, 4, 6, 6), "station", "full", False),  # the quarter bus's network
    ((1, 2, 0, 7), "all", "full", True),  # 7 hidden, no linear neuron
]


@pytest.mark.parametrize("case", range(len(_CASES)))
@pytest.mark.parametrize("normalised", [True, False], ids=["normalised", "plain"])
def test_the_blocked_step_is_the_plain_loops_bit_for_bit(case, normalised):
    sizes, feedback, coupling, zeros = _CASES[case]
    layout = Layout(*sizes)
    rng = np.random.default_rng(case)
    kernel = _kernel(layout, feedback, coupling, rng, zeros)
    plain = {name: getattr(kernel, name).copy() for name in _STATE}
    n, n_inputs, n_out = kernel.n_hidden, kernel.n_inputs, kernel.n_outputs
    scratch = (np.zeros(n), np.zeros(kernel.n_params), np.zeros((n_out, n_out)), np.zeros(n_out))
    bound = 0.95  # binds: the bound's rescaling runs too
    for _ in range(60):
        u, error = rng.normal(size=n_inputs) * 2.0, rng.normal(size=n_out) * 0.3
        kernel.forward(u)
        kernel.learn(error, 0.05, 0.3, normalised, 1e-6, bound)
        wi, wh = plain["theta"][:n * n_inputs].reshape(n, n_inputs), plain["theta"][n * n_inputs:].reshape(n_out, n)
        _plain_forward(wi, wh, plain["h"], plain["S"], plain["Q"], scratch[0], plain["y"], scratch[1], u,
                       kernel.feedback_of, kernel.alpha, kernel.beta, kernel.n_linear)
        _plain_learn(plain["theta"], plain["velocity"], plain["Q"], kernel.free, error, scratch[2], scratch[3], 0.05,
                     0.3, normalised, 1e-6, bound, kernel.alpha, kernel.beta, n * n_inputs, n, kernel.bound_per_output)
    assert np.isfinite(kernel.S).all() and np.abs(kernel.S).max() > 0.0
    for name in _STATE:
        assert getattr(kernel, name).tobytes() == plain[name].tobytes(), name
