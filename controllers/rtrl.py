"""Per-step kernel of the recurrent hybrid network: forward pass and on-line update in numpy.

Runs exactly Eqs. (3)-(5) of ``controllers.recurrent_hybrid`` (one output) in
float64, and carries the real-time recurrent learning (RTRL, Williams and
Zipser 1989) sensitivities of the output to every weight through the
recurrence, so the gradient of y(t) is exact over the whole history, not
truncated. A test checks it against ``torch.autograd`` on the torch network
to 1e-12. It needs no torch, and each step is a few small numpy operations on
preallocated buffers.

Weights are one flat vector theta = [WI1, WI2, WH1, WH2] (each row-major),
the order of ``recurrent_hybrid.WEIGHT_NAMES``. With h = [x1; x2], WI = [WI1;
WI2] and WH = [WH1 WH2], one step with input u is

    a  = WI u + beta h + alpha y          h' = [a_lin; tanh(a_nl)]     y' = WH h'

and the sensitivities S = dh/dtheta (nH x P), q = dy/dtheta (P) follow

    S' = diag(g) (E(u) + beta S + alpha 1 q^T),   g = [1; 1 - tanh(a_nl)^2]
    q' = WH S' + [0; h']

where E(u) holds u in the WI columns of each neuron's own row.
"""

from __future__ import annotations

import math

import numpy as np

NORMALISE_EPS = 1e-8  # keeps the normalised step finite when the gradient vanishes


class RTRLKernel:
    """State, weights and RTRL sensitivities of one recurrent hybrid network with one output.

    Args:
        n_inputs, n_linear, n_nonlinear: layer sizes.
        alpha, beta: output-feedback and self-feedback gains of Eqs. (3)-(4).
        theta: initial weights, flat [WI1, WI2, WH1, WH2] (copied).
    """

    def __init__(self, n_inputs: int, n_linear: int, n_nonlinear: int, alpha: float, beta: float,
                 theta: np.ndarray):
        self.n_inputs, self.n_linear, self.n_nonlinear = n_inputs, n_linear, n_nonlinear
        self.alpha, self.beta = float(alpha), float(beta)
        n = n_linear + n_nonlinear
        self.n_hidden = n
        self.n_params = n * n_inputs + n
        theta = np.array(theta, dtype=np.float64).reshape(-1)
        if theta.shape != (self.n_params,):
            raise ValueError(f"theta has {theta.size} values, the sizes want {self.n_params}")
        self.theta = theta
        self.WI = theta[: n * n_inputs].reshape(n, n_inputs)  # views: updates of theta show here
        self.WH = theta[n * n_inputs:]
        self.velocity = np.zeros(self.n_params)  # the momentum term's last step
        self.h = np.zeros(n)
        self.y = 0.0
        self.S = np.zeros((n, self.n_params))
        self.q = np.zeros(self.n_params)
        # S's WI columns seen as (neuron, neuron, input): E(u) is u on the diagonal.
        self._S_input = self.S[:, : n * n_inputs].reshape(n, n, n_inputs)
        assert np.shares_memory(self._S_input, self.S)
        # E(u): u on the diagonal of S's WI columns, as a strided view of S (neuron i, input k
        # sits at row i, column i * nI + k).
        item = self.S.itemsize
        self._S_diagonal = np.lib.stride_tricks.as_strided(
            self.S, shape=(n, n_inputs), strides=((self.n_params + n_inputs) * item, item))
        nl = n_linear
        self._a = np.zeros(n)
        self._a_lin, self._a_nl = self._a[:nl], self._a[nl:]
        self._h_lin, self._h_nl = self.h[:nl], self.h[nl:]
        self._S_nl = self.S[nl:]
        self._g = np.zeros((n_nonlinear, 1))
        self._g_flat = self._g.reshape(-1)
        self._q_WH = self.q[n * n_inputs:]
        self._alpha_q = np.zeros(self.n_params)
        self._step = np.zeros(self.n_params)
        self._abs_WH = np.zeros(n)

    def reset_state(self) -> None:
        """Zeroes the network state and its sensitivities; keeps the weights."""
        self.h[:] = 0.0
        self.y = 0.0
        self.S[:] = 0.0
        self.q[:] = 0.0
        self.velocity[:] = 0.0

    def forward(self, u: np.ndarray) -> float:
        """Advances Eqs. (3)-(5) by one step with input ``u`` and returns y; updates S and q."""
        a, S = self._a, self.S
        np.dot(self.WI, u, out=a)
        a += self.beta * self.h + self.alpha * self.y
        S *= self.beta
        S += np.multiply(self.q, self.alpha, out=self._alpha_q)
        self._S_diagonal += u
        self._h_lin[:] = self._a_lin
        h_nl = np.tanh(self._a_nl, out=self._h_nl)
        g = np.multiply(h_nl, h_nl, out=self._g_flat)
        np.subtract(1.0, g, out=g)
        self._S_nl *= self._g
        np.dot(self.WH, S, out=self.q)
        self._q_WH += self.h
        self.y = y = float(self.WH @ self.h)
        return y

    def gradient(self, error: float) -> np.ndarray:
        """The gradient of L = -error * y (error held fixed) with respect to theta: -error * q."""
        return -error * self.q

    def learn(self, error: float, learning_rate: float, momentum: float, normalised: bool,
              leakage: float = 0.0, recurrence_bound: float | None = None) -> None:
        """One on-line step that moves y along ``error`` (descends L = -error * y).

        Plain: step = lr * error * q (Table 2). Normalised: step = lr * error *
        q / (eps + |q|^2), so that y moves by about lr * error whatever the
        size of the gradient (normalised LMS). Then step += momentum * last
        step, theta += step, theta *= 1 - leakage; with ``recurrence_bound``
        rho, WH is scaled so that beta + alpha ||WH||_1 <= rho.
        """
        q = self.q
        scale = learning_rate * error
        if normalised:
            scale /= NORMALISE_EPS + float(q @ q)
        step = np.multiply(q, scale, out=self._step)
        if momentum:
            step += momentum * self.velocity
        self.velocity, self._step = step, self.velocity
        theta = self.theta
        theta += step
        if leakage:
            theta *= 1.0 - leakage
        if recurrence_bound is not None:
            norm = float(np.abs(self.WH, out=self._abs_WH).sum())
            allowed = (recurrence_bound - self.beta) / self.alpha
            if norm > allowed:
                self.WH *= allowed / norm

    def finite(self) -> bool:
        return math.isfinite(self.y) and bool(np.isfinite(self.theta).all())
