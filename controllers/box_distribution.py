"""Distribution of wanted modal forces to the corners within the actuators' limits, with redistribution.

``F = pinv(T) Q`` then a clip at each corner (``controllers.coupled``'s default) loses the clipped
corner's share of Q. ``BoxDistribution`` instead returns the corner forces that come nearest to
T F = Q in least squares within the box |F_c| <= F_max, and among those the one of least norm:

    F* = argmin { |F|^2 : F in argmin_{|F_c| <= F_max} |W (T F - Q)|^2 },

W a diagonal weight of the modes: the identity (the error in N and N m as it stands: a pitch moment
error then counts as much as a heave force error of the same number, whatever the lever), or
diag(1/M, 1/Iyy, 1/Ixx), the error in the body's heave, pitch and roll accelerations.

When pinv(T) Q is inside the box it is F* (exactly that vector: the default's forces). Otherwise F* is found
exactly by the active sets of this small problem (n corners, 3^n sets: 81 on the full bus): at F*
each corner is free or at +-F_max, and the free ones are the least-norm least-squares solution for
what the fixed ones leave, F_free = pinv(T_free) (Q - T_fixed F_fixed) (F* is the least-norm point
of the convex set of minimisers; a free corner strictly inside the box can move along the null space
of T_free without changing the residual, so F_free must be orthogonal to it). Every set's solution is
affine in Q, precomputed, so one call is a few array operations: among the candidates inside the box,
the smallest residual, then the least norm. With W, T and Q are W T and W Q throughout (the
unweighted pinv(T) Q is kept inside the box: it is W's too, T having full row rank).
tests/test_box_distribution.py checks it by hand, against ``scipy.optimize.lsq_linear`` (the
residual) and along T's null space (the least norm).
"""

from __future__ import annotations

import itertools

import numpy as np


class BoxDistribution:
    """F* of the module text for the corner-to-modal map ``t`` (modes x corners), the limit ``force_limit_n``
    and the modes' weights ``mode_weights`` (the diagonal of W; None: ones)."""

    def __init__(self, t: np.ndarray, force_limit_n: float, mode_weights=None):
        t = np.asarray(t, dtype=float)
        self.limit = float(force_limit_n)
        self.pinv = np.linalg.pinv(t)
        self.weights = np.ones(t.shape[0]) if mode_weights is None else np.asarray(mode_weights, dtype=float)
        if self.weights.shape != (t.shape[0],) or not (self.weights > 0).all():
            raise ValueError(f"mode_weights must be {t.shape[0]} numbers > 0, got {mode_weights!r}")
        t = self.weights[:, None] * t
        self.t = t
        modes, corners = t.shape
        gains, offsets = [], []
        for state in itertools.product((0, 1, -1), repeat=corners):  # free, at +F_max, at -F_max
            state = np.array(state)
            free = state == 0
            fixed_force = state * self.limit
            gain = np.zeros((corners, modes))
            offset = fixed_force.astype(float)
            if free.any():
                solve = np.linalg.pinv(t[:, free])
                gain[free] = solve
                offset[free] = -solve @ (t[:, ~free] @ fixed_force[~free])
            gains.append(gain)
            offsets.append(offset)
        self._gains = np.array(gains)  # (sets, corners, modes)
        self._offsets = np.array(offsets)  # (sets, corners)
        self._scale = (np.linalg.norm(t) * self.limit) ** 2

    def __call__(self, q: np.ndarray) -> np.ndarray:
        """The corner forces, N, for the wanted modal forces ``q`` (heave N, pitch and roll N m)."""
        q = np.asarray(q, dtype=float)
        force = self.pinv @ q
        if np.abs(force).max() <= self.limit:
            return force
        q = self.weights * q
        candidates = self._gains @ q + self._offsets  # (sets, corners)
        inside = np.abs(candidates).max(axis=1) <= self.limit * (1 + 1e-12)
        candidates = candidates[inside]  # never empty: every corner at a bound is a candidate
        residual = np.square(candidates @ self.t.T - q).sum(axis=1)
        tolerance = 1e-22 * (self._scale + float(q @ q))  # rounding of equal residuals
        nearest = candidates[residual <= residual.min() + tolerance]
        best = nearest[np.argmin(np.square(nearest).sum(axis=1))]
        return np.clip(best, -self.limit, self.limit)


__all__ = ["BoxDistribution"]
