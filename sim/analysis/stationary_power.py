"""The bus's mean actuator power at each corner on the two-track ISO road, from the reference's equations:
``sim.analysis.stationary``'s route (a solve of M, C, K per line of one run's road, summed over its
lines k / L), for the cross term of two outputs instead of one output's mean square.

The metric is mean(|F_c (Y1_c' - Y2_c')|) (``sim.analysis.comfort``). On a stationary Gaussian road the
force F_c and the suspension velocity v_c are jointly Gaussian with zero mean, so the mean is
E|F v| = (2/pi) sigma_F sigma_v (sqrt(1 - r^2) + r arcsin r), r = E[F v] / (sigma_F sigma_v)
(``sim.design.exact.mean_power``). On one line of amplitude a the two outputs' responses
to the left and the right track are h_L, h_R (the front corner's road, the rear one's delayed), the
right track's phase delta from the left's, so

    E[y_i y_k] on the line = a^2 / 2 Re(h_L,i conj h_L,k + h_R,i conj h_R,k
                                       + h_L,i conj h_R,k e^(-j delta) + h_R,i conj h_L,k e^(j delta))

("generator": that run's road, its phases), or with rho(n) for the phase factors ("expected": the
coherence model's mean over the phases). The mean square of one output is the case i = k
(``stationary.two_track_cross``, which both use).
"""

from __future__ import annotations

import numpy as np

from models.vehicle import from_bus
from sim.analysis import reference
from sim.analysis.stationary import two_track_cross, two_track_setup


def exact_corner_power(config, seed: int | None = None, controller: str = "passive") -> dict[str, dict[str, float]]:
    """{corner: {"mean_actuator_power_w": the generator's value, "expected_mean_actuator_power_w"}} of a linear
    ``controller`` (unlimited force) on ``config``'s bus and ISO road (module text; arguments as
    ``sim.analysis.stationary.exact_corner_rms``)."""
    from sim.design.exact import mean_power

    params, force_rows, lines, h = two_track_setup(config, seed, controller)
    eq = reference.equations(from_bus(params))
    corners, nb = list(eq.stations), eq.body_coordinates
    jw = 1j * lines.omega
    out = {}
    for i, corner in enumerate(corners):
        velocity = jw[:, None] * (np.einsum("j,fjc->fc", eq.body_point(i), h) - h[:, nb + i, :])  # Y1_c' - Y2_c'
        force = np.einsum("fj,fjc->fc", force_rows[:, i, :], h)
        moments = [[float(np.sum(m)) for m in two_track_cross(i, k, corners, lines)]
                   for i, k in ((force, force), (velocity, velocity), (force, velocity))]  # each (generator, expected)
        out[corner] = {key: mean_power(*(m[kind] for m in moments))
                       for kind, key in enumerate(("mean_actuator_power_w", "expected_mean_actuator_power_w"))}
    return out
