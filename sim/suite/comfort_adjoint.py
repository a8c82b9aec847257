"""The rollout of ``sim.suite.comfort_rollout`` and its exact gradient (backpropagation through time written
out), compiled by numba: what the off-line comfort training runs, some hundred times faster than the torch
graph of ``comfort_rollout.rollout``, which stays the readable reference (tests/test_nn_comfort.py and
tests/test_nn_comfort_bus.py hold the two equal: the forces to 1e-12, the gradients to 1e-9 relative).

Per road, control period k and station s (one network, its weights shared by the m stations, each with its own
state; one output, nO = 1; f_-1 = y_-1 = 0, held_0 = 0):

    u_k,s   = U_k,s + R_s held_k + r_f,s f_(k-1)            (U: the road's part; R, r_f: observation_rows)
    x1_k,s  = WI1 u_k,s + beta x1_(k-1),s + alpha y_(k-1),s
    x2_k,s  = tanh(WI2 u_k,s + beta x2_(k-1),s + alpha y_(k-1),s)
    y_k,s   = WH1 x1_k,s + WH2 x2_k,s
    f_k,s   = clip(scale y_k,s - kp d_s . (free_k + held_k))    (d_s: Y1_s - Y2_s's row)
    held_(k+1) = Phi held_k + Gamma f_k

The cost's own derivatives in the states x_k = free_k + held_k and the forces f_k come from torch (its
terms are vectorised over the whole record); ``backward`` carries them back through the loop above. With one
station the operations are the quarter bus's of before, in their order (its shipped weights bit for bit).
"""

from __future__ import annotations

import numpy as np

from controllers.numba_cache import cached_njit


@cached_njit(fastmath=False)
def forward(free, free_u, rows_x, rows_f, travel, phi, gamma, wi1, wi2, wh1, wh2, alpha, beta, scale, kp, limit):
    """(states (T, B, nx), forces (T, B, m), and the record the backward pass needs: u, x1, x2, the clip's mask).
    Scalar loops over the tiny dimensions: no temporaries (an allocation costs more than the arithmetic)."""
    steps, roads, nx = free.shape[0], free.shape[1], free.shape[2]
    m, n_in, n1, n2 = rows_x.shape[0], rows_x.shape[1], wi1.shape[0], wi2.shape[0]
    states = np.zeros((steps, roads, nx))
    forces = np.zeros((steps, roads, m))
    us = np.zeros((steps, roads, m, n_in))
    x1s = np.zeros((steps, roads, m, n1))
    x2s = np.zeros((steps, roads, m, n2))
    mask = np.zeros((steps, roads, m))
    held, new_held = np.zeros(nx), np.zeros(nx)
    x1, x2, u = np.zeros((m, n1)), np.zeros((m, n2)), np.zeros((m, n_in))
    y, force = np.zeros(m), np.zeros(m)
    for b in range(roads):
        held[:] = 0.0
        x1[:] = 0.0
        x2[:] = 0.0
        y[:] = 0.0
        force[:] = 0.0
        for k in range(steps):
            for i in range(nx):
                states[k, b, i] = free[k, b, i] + held[i]
            for s in range(m):  # every input before any new force: they see the previous period's
                for i in range(n_in):
                    value = free_u[k, b, s, i] + rows_f[s, i, 0] * force[0]
                    for t in range(1, m):
                        value += rows_f[s, i, t] * force[t]
                    for j in range(nx):
                        value += rows_x[s, i, j] * held[j]
                    u[s, i] = value
                    us[k, b, s, i] = value
            for s in range(m):
                feedback = alpha * y[s]
                out = 0.0
                for i in range(n1):
                    value = beta * x1[s, i] + feedback
                    for j in range(n_in):
                        value += wi1[i, j] * u[s, j]
                    x1[s, i] = value
                    x1s[k, b, s, i] = value
                    out += wh1[0, i] * value
                for i in range(n2):
                    value = beta * x2[s, i] + feedback
                    for j in range(n_in):
                        value += wi2[i, j] * u[s, j]
                    value = np.tanh(value)
                    x2[s, i] = value
                    x2s[k, b, s, i] = value
                    out += wh2[0, i] * value
                y[s] = out
                deflection = 0.0
                for j in range(nx):
                    deflection += travel[s, j] * states[k, b, j]
                g = scale * out - kp * deflection
                if g > limit:  # limit: inf for an unlimited actuator
                    force[s] = limit
                elif g < -limit:
                    force[s] = -limit
                else:
                    force[s] = g
                    mask[k, b, s] = 1.0
                forces[k, b, s] = force[s]
            for i in range(nx):
                value = gamma[i, 0] * force[0]
                for t in range(1, m):
                    value += gamma[i, t] * force[t]
                for j in range(nx):
                    value += phi[i, j] * held[j]
                new_held[i] = value
            held[:] = new_held
    return states, forces, us, x1s, x2s, mask


@cached_njit(fastmath=False)
def backward(grad_x, grad_f, us, x1s, x2s, mask, rows_x, rows_f, travel, phi, gamma, wi1, wi2, wh1, wh2, alpha,
             beta, scale, kp):
    """dJ/d(WI1, WI2, WH1, WH2) from dJ/dx_k (T, B, nx) and dJ/df_k (T, B, m) (the cost's explicit derivatives)."""
    steps, roads, m = grad_f.shape[0], grad_f.shape[1], grad_f.shape[2]
    nx = grad_x.shape[2]
    n_in, n1, n2 = rows_x.shape[1], wi1.shape[0], wi2.shape[0]
    g_wi1, g_wi2 = np.zeros_like(wi1), np.zeros_like(wi2)
    g_wh1, g_wh2 = np.zeros_like(wh1), np.zeros_like(wh2)
    a_held = np.zeros(nx)  # dJ/dheld_(k+1) through the future
    d_held = np.zeros(nx)
    a_x1, a_x2 = np.zeros((m, n1)), np.zeros((m, n2))  # dJ/dx1_k,s, dJ/dx2_k,s through step k + 1
    d_p1, d_p2, d_u = np.zeros((m, n1)), np.zeros((m, n2)), np.zeros((m, n_in))
    a_y, a_f = np.zeros(m), np.zeros(m)  # dJ/dy_k,s through the output feedback; dJ/df_k,s through u_(k+1)
    d_g, d_y, sum_p = np.zeros(m), np.zeros(m), np.zeros(m)
    for b in range(roads):
        a_held[:] = 0.0
        a_x1[:] = 0.0
        a_x2[:] = 0.0
        a_y[:] = 0.0
        a_f[:] = 0.0
        for k in range(steps - 1, -1, -1):
            for s in range(m):
                d_f = grad_f[k, b, s] + a_f[s]
                for i in range(nx):
                    d_f += gamma[i, s] * a_held[i]
                d_g[s] = d_f * mask[k, b, s]
                d_y[s] = a_y[s] + scale * d_g[s]
            for j in range(nx):
                value = grad_x[k, b, j]
                for i in range(nx):
                    value += phi[i, j] * a_held[i]
                d_held[j] = value
            for s in range(m):
                pull = kp * d_g[s]
                for j in range(nx):
                    if travel[s, j] != 0.0:
                        d_held[j] -= pull * travel[s, j]
            for s in range(m):
                total = 0.0
                for i in range(n1):
                    g_wh1[0, i] += d_y[s] * x1s[k, b, s, i]
                    d_p1[s, i] = a_x1[s, i] + d_y[s] * wh1[0, i]
                    total += d_p1[s, i]
                for i in range(n2):
                    x2 = x2s[k, b, s, i]
                    g_wh2[0, i] += d_y[s] * x2
                    d_p2[s, i] = (a_x2[s, i] + d_y[s] * wh2[0, i]) * (1.0 - x2 * x2)
                    total += d_p2[s, i]
                sum_p[s] = total
                for j in range(n_in):
                    d_u[s, j] = 0.0
                for i in range(n1):
                    for j in range(n_in):
                        g_wi1[i, j] += d_p1[s, i] * us[k, b, s, j]
                        d_u[s, j] += wi1[i, j] * d_p1[s, i]
                for i in range(n2):
                    for j in range(n_in):
                        g_wi2[i, j] += d_p2[s, i] * us[k, b, s, j]
                        d_u[s, j] += wi2[i, j] * d_p2[s, i]
            for t in range(m):
                value = 0.0
                for s in range(m):
                    for j in range(n_in):
                        value += d_u[s, j] * rows_f[s, j, t]
                a_f[t] = value
            for i in range(nx):
                value = d_held[i]
                for s in range(m):
                    for j in range(n_in):
                        value += rows_x[s, j, i] * d_u[s, j]
                a_held[i] = value
            for s in range(m):
                for i in range(n1):
                    a_x1[s, i] = beta * d_p1[s, i]
                for i in range(n2):
                    a_x2[s, i] = beta * d_p2[s, i]
                a_y[s] = alpha * sum_p[s]
    return g_wi1, g_wi2, g_wh1, g_wh2


def inputs_of(batch, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(the road's part of every input (T, B, m, nI), R (m, nI, nx), r_f (m, nI, m)), contiguous for the kernels."""
    nx = batch.free.shape[2]
    rows_x = np.ascontiguousarray(rows[:, :, :nx])
    # one product per station (the quarter bus's one, as it was: its weights bit for bit)
    free_u = np.ascontiguousarray(np.stack([batch.free @ rows_x[s].T for s in range(rows_x.shape[0])], axis=2))
    return free_u, rows_x, np.ascontiguousarray(rows[:, :, nx:])
