"""The rollout of ``sim.suite.comfort_rollout`` and its exact gradient (backpropagation through time written
out), compiled by numba: what the off-line comfort training runs, some hundred times faster than the torch
graph of ``comfort_rollout.rollout``, which stays the readable reference (tests/test_nn_comfort.py holds the
two equal: the forces to 1e-12, the gradients to 1e-9 relative).

Per road and control period k (one output, nO = 1; f_-1 = y_-1 = 0, held_0 = 0):

    u_k   = U_k + R held_k + r_f f_(k-1)               (U_k: the road's part; R, r_f: observation_rows)
    x1_k  = WI1 u_k + beta x1_(k-1) + alpha y_(k-1)
    x2_k  = tanh(WI2 u_k + beta x2_(k-1) + alpha y_(k-1))
    y_k   = WH1 x1_k + WH2 x2_k
    f_k   = clip(s y_k - kp d . (free_k + held_k))      (d: Y1 - Y2's row)
    held_(k+1) = Phi held_k + gamma f_k

The cost's own derivatives in the states x_k = free_k + held_k and the forces f_k come from torch (its
terms are vectorised over the whole record); ``backward`` carries them back through the loop above.
"""

from __future__ import annotations

import numpy as np

from controllers.numba_cache import cached_njit


@cached_njit(fastmath=False)
def forward(free, free_u, rows_x, rows_f, phi, gamma, wi1, wi2, wh1, wh2, alpha, beta, scale, kp, limit):
    """(states (T, B, 4), forces (T, B), and the record the backward pass needs: u, x1, x2, the clip's mask).
    Scalar loops over the tiny dimensions: no temporaries (an allocation costs more than the arithmetic)."""
    steps, roads = free.shape[0], free.shape[1]
    n_in, n1, n2 = rows_x.shape[0], wi1.shape[0], wi2.shape[0]
    states = np.zeros((steps, roads, 4))
    forces = np.zeros((steps, roads))
    us = np.zeros((steps, roads, n_in))
    x1s = np.zeros((steps, roads, n1))
    x2s = np.zeros((steps, roads, n2))
    mask = np.zeros((steps, roads))
    held, new_held = np.zeros(4), np.zeros(4)
    x1, x2, u = np.zeros(n1), np.zeros(n2), np.zeros(n_in)
    for b in range(roads):
        held[:] = 0.0
        x1[:] = 0.0
        x2[:] = 0.0
        y = 0.0
        force = 0.0
        for k in range(steps):
            for i in range(4):
                states[k, b, i] = free[k, b, i] + held[i]
            for i in range(n_in):
                value = free_u[k, b, i] + rows_f[i] * force
                for j in range(4):
                    value += rows_x[i, j] * held[j]
                u[i] = value
                us[k, b, i] = value
            feedback = alpha * y
            y = 0.0
            for i in range(n1):
                value = beta * x1[i] + feedback
                for j in range(n_in):
                    value += wi1[i, j] * u[j]
                x1[i] = value
                x1s[k, b, i] = value
                y += wh1[0, i] * value
            for i in range(n2):
                value = beta * x2[i] + feedback
                for j in range(n_in):
                    value += wi2[i, j] * u[j]
                value = np.tanh(value)
                x2[i] = value
                x2s[k, b, i] = value
                y += wh2[0, i] * value
            g = scale * y - kp * (states[k, b, 0] - states[k, b, 2])
            if g > limit:  # limit: inf for an unlimited actuator
                force = limit
            elif g < -limit:
                force = -limit
            else:
                force = g
                mask[k, b] = 1.0
            forces[k, b] = force
            for i in range(4):
                value = gamma[i] * force
                for j in range(4):
                    value += phi[i, j] * held[j]
                new_held[i] = value
            held[:] = new_held
    return states, forces, us, x1s, x2s, mask


@cached_njit(fastmath=False)
def backward(grad_x, grad_f, us, x1s, x2s, mask, rows_x, rows_f, phi, gamma, wi1, wi2, wh1, wh2, alpha, beta,
             scale, kp):
    """dJ/d(WI1, WI2, WH1, WH2) from dJ/dx_k (T, B, 4) and dJ/df_k (T, B) (the cost's explicit derivatives)."""
    steps, roads = grad_f.shape[0], grad_f.shape[1]
    n_in, n1, n2 = rows_x.shape[0], wi1.shape[0], wi2.shape[0]
    g_wi1, g_wi2 = np.zeros_like(wi1), np.zeros_like(wi2)
    g_wh1, g_wh2 = np.zeros_like(wh1), np.zeros_like(wh2)
    a_held = np.zeros(4)  # dJ/dheld_(k+1) through the future
    d_held = np.zeros(4)
    a_x1, a_x2 = np.zeros(n1), np.zeros(n2)  # dJ/dx1_k, dJ/dx2_k through step k + 1's pre-activations
    d_p1, d_p2, d_u = np.zeros(n1), np.zeros(n2), np.zeros(n_in)
    for b in range(roads):
        a_held[:] = 0.0
        a_x1[:] = 0.0
        a_x2[:] = 0.0
        a_y = 0.0  # dJ/dy_k through the output feedback
        a_f = 0.0  # dJ/df_k through u_(k+1)
        for k in range(steps - 1, -1, -1):
            d_f = grad_f[k, b] + a_f
            for i in range(4):
                d_f += gamma[i] * a_held[i]
            d_g = d_f * mask[k, b]
            d_y = a_y + scale * d_g
            for j in range(4):
                value = grad_x[k, b, j]
                for i in range(4):
                    value += phi[i, j] * a_held[i]
                d_held[j] = value
            d_held[0] -= kp * d_g
            d_held[2] += kp * d_g
            sum_p = 0.0
            for i in range(n1):
                g_wh1[0, i] += d_y * x1s[k, b, i]
                d_p1[i] = a_x1[i] + d_y * wh1[0, i]
                sum_p += d_p1[i]
            for i in range(n2):
                x2 = x2s[k, b, i]
                g_wh2[0, i] += d_y * x2
                d_p2[i] = (a_x2[i] + d_y * wh2[0, i]) * (1.0 - x2 * x2)
                sum_p += d_p2[i]
            for j in range(n_in):
                d_u[j] = 0.0
            for i in range(n1):
                for j in range(n_in):
                    g_wi1[i, j] += d_p1[i] * us[k, b, j]
                    d_u[j] += wi1[i, j] * d_p1[i]
            for i in range(n2):
                for j in range(n_in):
                    g_wi2[i, j] += d_p2[i] * us[k, b, j]
                    d_u[j] += wi2[i, j] * d_p2[i]
            a_f = 0.0
            for j in range(n_in):
                a_f += d_u[j] * rows_f[j]
            for i in range(4):
                value = d_held[i]
                for j in range(n_in):
                    value += rows_x[j, i] * d_u[j]
                a_held[i] = value
            for i in range(n1):
                a_x1[i] = beta * d_p1[i]
            for i in range(n2):
                a_x2[i] = beta * d_p2[i]
            a_y = alpha * sum_p
    return g_wi1, g_wi2, g_wh1, g_wh2


def inputs_of(batch, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(the road's part of every input (T, B, nI), R (nI, 4), r_f (nI,)), contiguous for the kernels."""
    rows_x = np.ascontiguousarray(rows[:, :4])
    return np.ascontiguousarray(batch.free @ rows_x.T), rows_x, np.ascontiguousarray(rows[:, 4])
