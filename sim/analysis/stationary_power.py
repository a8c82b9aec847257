"""The bus's mean actuator power at each corner on the two-track ISO road, from the reference's equations:
``sim.analysis.stationary``'s route (a solve of M, C, K per line of one run's road, summed over its
lines k / L), for the cross term of two outputs instead of one output's mean square.

The metric is mean(|F_c (Y1_c' - Y2_c')|) (``sim.analysis.comfort``). On a stationary Gaussian road the
force F_c and the suspension velocity v_c are jointly Gaussian with zero mean, so the mean is
E|F v| = (2/pi) sigma_F sigma_v (sqrt(1 - r^2) + r arcsin r), r = E[F v] / (sigma_F sigma_v)
(``sim.design.exact.gaussian_mean_abs_product``). On one line of amplitude a the two outputs' responses
to the left and the right track are h_L, h_R (the front corner's road, the rear one's delayed), the
right track's phase delta from the left's, so

    E[y_i y_k] on the line = a^2 / 2 Re(h_L,i conj h_L,k + h_R,i conj h_R,k
                                       + h_L,i conj h_R,k e^(-j delta) + h_R,i conj h_L,k e^(j delta))

("generator": that run's road, its phases), or with rho(n) for the phase factors ("expected": the
coherence model's mean over the phases). The mean square of one output (i = k) is
``stationary._two_track_mean_squares``'s.
"""

from __future__ import annotations

import math

import numpy as np

from models.vehicle import from_bus
from sim.analysis import reference
from sim.analysis.stationary import RoadLines, track_sums, two_track_setup


def track_cross(left_i, right_i, left_k, right_k, lines: RoadLines) -> tuple[float, float]:
    """(generator, expected) E[y_i y_k] of two outputs from their track responses, summed over the lines."""
    same = np.real(left_i * np.conj(left_k) + right_i * np.conj(right_k))
    phased = np.real(left_i * np.conj(right_k) * np.exp(-1j * lines.delta)
                     + right_i * np.conj(left_k) * np.exp(1j * lines.delta))
    between = np.real(left_i * np.conj(right_k) + right_i * np.conj(left_k))
    return float(np.sum(lines.weight * (same + phased))), float(np.sum(lines.weight * (same + lines.rho * between)))


def gaussian_power(force_square: float, velocity_square: float, cross: float) -> float:
    """E|F v| of jointly Gaussian F and v from E[F^2], E[v^2] and E[F v] (module text)."""
    from sim.design.exact import gaussian_mean_abs_product

    return gaussian_mean_abs_product(math.sqrt(max(force_square, 0.0)), math.sqrt(max(velocity_square, 0.0)), cross)


def exact_corner_power(config, seed: int | None = None, controller: str = "passive") -> dict[str, dict[str, float]]:
    """{corner: {"mean_actuator_power_w": the generator's value, "expected_mean_actuator_power_w"}} of a linear
    ``controller`` (unlimited force) on ``config``'s bus and ISO road (module text; arguments as
    ``sim.analysis.stationary.exact_corner_rms``)."""
    params, force_rows, lines, h = two_track_setup(config, seed, controller)
    eq = reference.equations(from_bus(params))
    corners, nb = list(eq.stations), eq.body_coordinates
    jw = 1j * lines.omega
    out = {}
    for i, corner in enumerate(corners):
        velocity = track_sums(jw[:, None] * (np.einsum("j,fjc->fc", eq.body_point(i), h) - h[:, nb + i, :]), corners,
                              lines)  # Y1_c' - Y2_c'
        force = track_sums(np.einsum("fj,fjc->fc", force_rows[:, i, :], h), corners, lines)
        crosses = [track_cross(*a, *b, lines) for a, b in ((force, force), (velocity, velocity), (force, velocity))]
        out[corner] = {key: gaussian_power(*(c[k] for c in crosses))
                       for k, key in enumerate(("mean_actuator_power_w", "expected_mean_actuator_power_w"))}
    return out
