"""The D-scale of hinf's uncertainty channel (``controllers.robust_design``, docs/robust.md).

The channel (w_D, z_D) carries a constant scale alpha: z_D times alpha, w_D over alpha. The closed loop's
w_D -> z_D, the small-gain bound, is the same for every alpha; its cross terms to and from the road and the
performance channels are not, and the synthesis minimises one norm over all of them, so alpha decides how much
of gamma the cross terms take. ``best_delta_scale`` finds the alpha of the smallest gamma: a D-K iteration
with a constant D on a one-block Delta. The robust presets ship its result to 3 digits::

    from controllers.robust_design import RobustParams
    from controllers.robust_dscale import best_delta_scale
    best_delta_scale(RobustParams(preset="robust_comfort"))   # (0.000859, 0.585...)
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from controllers.robust_design import RobustParams, synthesise
from sim.errors import ConfigError


def best_delta_scale(params: RobustParams, name: str = "hinf", decades: tuple[float, float] = (-5.0, 0.0),
                     tolerance: float = 0.02) -> tuple[float, float]:
    """(alpha, gamma): the D-scale of the uncertainty channel (``delta_scale``) that minimises the H-infinity
    synthesis's gamma, a golden-section search on log10(alpha) within ``decades`` after a grid of whole decades
    (a D-K iteration with a constant D: T_DD is the same for every alpha, the cross terms are not)."""
    def gamma(log_alpha):
        try:
            return synthesise("hinf", dataclasses.replace(params, delta_scale=10.0 ** log_alpha), name).gamma
        except ConfigError:
            return math.inf

    grid = np.arange(decades[0], decades[1] + 0.5)
    values = [gamma(u) for u in grid]
    best = int(np.argmin(values))
    low, high = grid[max(best - 1, 0)], grid[min(best + 1, len(grid) - 1)]
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = high - ratio * (high - low), low + ratio * (high - low)
    ga, gb = gamma(a), gamma(b)
    while high - low > tolerance:
        if ga <= gb:
            high, b, gb = b, a, ga
            a = high - ratio * (high - low)
            ga = gamma(a)
        else:
            low, a, ga = a, b, gb
            b = low + ratio * (high - low)
            gb = gamma(b)
    u = a if ga <= gb else b
    return float(round(10.0 ** u, 2 - int(math.floor(u)))), min(ga, gb)  # 3 significant digits
