"""``full_mpc``'s state estimate x0 (``FullLQR.measured``, then q = position_map @ (d, t_hat[, phi])) in numba.

The estimator is full_lqr's per corner (Ft = m2 Y2'' - k1 d - c1 d' + F_(k-1), ``controllers.lqr``'s
``tyre_deflection_step``), written with the same IEEE operations in the same order as its numpy code; the
product with ``position_map`` is summed here in index order (numpy's BLAS sum order is not reproducible from
numba), so that ``FullMPC.__call__`` and a compiled episode's law (``sim.batch.full_mpc_law``) compute the
same x0 bit for bit.
"""

from __future__ import annotations

import numpy as np

from controllers.numba_cache import cached_njit

_HEADER = 4  # corners m, position rows n, position columns (m, or m + 1 with phi), body rates


def pack(m2, k1, c1, k2, decay, position_map, rates: int) -> np.ndarray:
    """The parameter vector of ``estimate``: the corners' constants and ``position_map`` (n, m [+ 1])."""
    n, cols = position_map.shape
    header = [float(len(m2)), float(n), float(cols), float(rates)]
    parts = [header, m2, k1, c1, k2, decay, np.asarray(position_map, dtype=float).ravel()]
    return np.ascontiguousarray(np.concatenate([np.asarray(part, dtype=float) for part in parts]))


def state_for(corners: int) -> np.ndarray:
    """A zeroed estimator state: (started, the last tyre forces, the estimates t_hat), an episode's start."""
    return np.zeros(1 + 2 * corners)


@cached_njit
def estimate(parameters, state, last, d, v, wheel_acc, wheel_vel, rates, roll, x0):  # pragma: no cover - compiled
    """x0 = (q, (body rates, Y2_c')) into ``x0`` from the corners' d, d', Y2'' and Y2', the body ``rates`` and
    ``roll`` (read with ``position_map``'s m + 1 columns only), the last forces ``last``; ``state`` advanced."""
    m, n, cols, nb = int(parameters[0]), int(parameters[1]), int(parameters[2]), int(parameters[3])
    o = _HEADER
    m2, k1, c1, k2, decay = (parameters[o:o + m], parameters[o + m:o + 2 * m], parameters[o + 2 * m:o + 3 * m],
                             parameters[o + 3 * m:o + 4 * m], parameters[o + 4 * m:o + 5 * m])
    position_map = parameters[o + 5 * m:o + 5 * m + n * cols].reshape((n, cols))
    started = state[0] != 0.0
    positions = np.empty(cols)
    for c in range(m):
        suspension_force = -k1[c] * d[c] - c1[c] * v[c] + last[c]
        tyre_force = m2[c] * wheel_acc[c] + suspension_force
        if started:
            mean_force = 0.5 * (state[1 + c] + tyre_force)
            value = decay[c] * state[1 + m + c] - (1.0 - decay[c]) * mean_force / k2[c]
        else:
            value = -tyre_force / k2[c]
        state[1 + c], state[1 + m + c] = tyre_force, value
        positions[c], positions[m + c] = d[c], value
    if cols > 2 * m:
        positions[2 * m] = roll
    state[0] = 1.0
    for i in range(n):
        total = 0.0
        for j in range(cols):
            total += position_map[i, j] * positions[j]
        x0[i] = total
    for j in range(nb):
        x0[n + j] = rates[j]
    for c in range(m):
        x0[n + nb + c] = wheel_vel[c]
