"""ISO 8608 random road profiles, classes A to H, as sums of sinusoids with random phases.

The standard's displacement PSD (one-sided, in m^3 = m^2 per cycle/m) is

    Gd(n) = Gd(n0) (n / n0)^(-w),   n0 = 0.1 cycles/m,  w = 2 (waviness),

with Gd(n0) = 16e-6 m^3 for class A (the geometric mean of its range) and four
times more for each class after it (B 64e-6, C 256e-6, ... H 262 144e-6).

Method (Shinozuka's, on an FFT grid): a profile of length L (by default the
distance the run drives plus the fade-in, ``road_length_m``; the bus never
drives past its end) holds the spatial frequencies n_k = k / L inside the band
[n_min, n_max] (the standard's 0.011 to 2.83 cycles/m by default), each with
the deterministic amplitude sqrt(2 Gd(n_k) / L) and a phase drawn uniformly
from the task's random state:

    z(x) = sum_k sqrt(2 Gd(n_k) dn) cos(2 pi n_k x + phi_k),   dn = 1 / L.

Its mean square over one period is exactly sum_k Gd(n_k) dn, the standard's
integral over the band. z and its exact slope z' are evaluated on a grid of
spacing ``dx`` (1 cm) by inverse FFT, and W is the C1 cubic Hermite through
those exact values and slopes: W' is the derivative of the W the bus follows
and differs from the analytic sum's by under 1e-4 of each component's amplitude
(at 2.83 cycles/m and dx = 1 cm, 35 points per wavelength). A fade-in of
``fade_in_m`` (a (1 - cos) ramp of the amplitude) lets the bus start at rest on
a level road.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from sim.roads.profiles import PiecewiseCubic, SampledRoad

N0_CYCLES_M = 0.1  # reference spatial frequency of ISO 8608
CLASS_A_GD_M3 = 16e-6  # geometric mean of class A's Gd(n0)
ROAD_CLASSES = "ABCDEFGH"
ISO_BAND_CYCLES_M = (0.011, 2.83)  # the standard's band of spatial frequencies
DEFAULT_GRID_M = 0.01


def class_gd_m3(road_class: str) -> float:
    """Gd(n0) of an ISO 8608 class (the geometric mean of its range), m^3."""
    if not (isinstance(road_class, str) and len(road_class) == 1 and road_class in ROAD_CLASSES):
        raise ValueError(f"road class {road_class!r} must be one of {', '.join(ROAD_CLASSES)}")
    return CLASS_A_GD_M3 * 4.0 ** ROAD_CLASSES.index(road_class)


def iso_psd_m3(n_cycles_m, road_class: str, waviness: float = 2.0):
    """Gd(n), m^3: the ISO 8608 displacement PSD of ``road_class`` at spatial frequency n, cycles/m."""
    n = np.asarray(n_cycles_m, dtype=float)
    return class_gd_m3(road_class) * (n / N0_CYCLES_M) ** (-waviness)


def sinusoid_profile(psd: Callable[[np.ndarray], np.ndarray], band_cycles_m: tuple[float, float],
                     length_m: float, random: np.random.RandomState, grid_m: float = DEFAULT_GRID_M,
                     fade_in_m: float = 0.0, phases: np.ndarray | None = None) -> PiecewiseCubic:
    """A periodic profile of length ``length_m`` with one-sided PSD ``psd`` over the band (module text).

    Args:
        psd: Gd(n) in m^3 for n in cycles/m (vectorised).
        band_cycles_m: (n_min, n_max), cycles/m.
        length_m: L, m: the period and 1 / (frequency spacing).
        random: draws the phases (one uniform number per component, in order of n).
        grid_m: spacing of the Hermite nodes, m; L / grid_m is rounded to a whole number.
        fade_in_m: length of the (1 - cos) amplitude ramp at x = 0, m (0: none).
        phases: the phases of the lines, in order of n (one per line), instead of drawing them
            (``sim.roads.two_track``: the right track's); ``random`` is then not used.
    """
    n_min, n_max = band_cycles_m
    if not 0 < n_min < n_max:
        raise ValueError(f"band {band_cycles_m!r} must satisfy 0 < n_min < n_max")
    nodes = int(round(length_m / grid_m))
    if n_max * grid_m >= 0.25:
        raise ValueError(f"grid {grid_m!r} m is too coarse for n_max {n_max!r} cycles/m (needs < 0.25 / n_max)")
    k = np.arange(int(math.ceil(n_min * length_m - 1e-9)), int(math.floor(n_max * length_m + 1e-9)) + 1)
    k = k[k > 0]
    if len(k) == 0:
        raise ValueError(f"length {length_m!r} m holds no frequency k / L inside the band {band_cycles_m!r}")
    n = k / length_m
    amplitude = np.sqrt(2.0 * psd(n) / length_m)
    if phases is None:
        phase = random.uniform(0.0, 2.0 * math.pi, size=len(k))
    else:
        phase = np.asarray(phases, dtype=float)
        if phase.shape != k.shape:
            raise ValueError(f"phases: {phase.size} given for {len(k)} lines")
    # z(x_j) = sum_k a_k cos(2 pi k j / N + phi_k) = Re(sum_k a_k e^(i phi_k) e^(2 pi i k j / N)).
    spectrum = np.zeros(nodes, dtype=complex)
    spectrum[k] = amplitude * np.exp(1j * phase)
    values = np.fft.ifft(spectrum).real * nodes
    slopes = np.fft.ifft(_slope_spectrum(spectrum, k, length_m)).real * nodes
    x = np.arange(nodes + 1) * (length_m / nodes)
    values, slopes = np.append(values, values[0]), np.append(slopes, slopes[0])
    if fade_in_m > 0:
        # The ramp over the nodes before fade_in_m; beyond, its value is 1 and its slope 0, and the
        # products ramp x value and ramp x slope + 0 x value those nodes' own numbers: left as they are.
        ramped = min(int(np.searchsorted(x, fade_in_m, side="left")), nodes + 1)
        s = np.clip(x[:ramped] / fade_in_m, 0.0, 1.0)
        ramp = 0.5 * (1.0 - np.cos(math.pi * s))
        ramp_slope = np.where(s < 1.0, 0.5 * math.pi * np.sin(math.pi * s) / fade_in_m, 0.0)
        head = values[:ramped].copy()
        values[:ramped], slopes[:ramped] = ramp * head, ramp * slopes[:ramped] + ramp_slope * head
        values[-1], slopes[-1] = values[0], slopes[0]  # the ramp is not repeated: the period closes at 0
    return PiecewiseCubic(x, hermite_coefficients(x, values, slopes), periodic=True)


def hermite_coefficients(x: np.ndarray, values: np.ndarray, slopes: np.ndarray) -> np.ndarray:
    """The (4, len(x) - 1) coefficients (c3, c2, c1, c0) of the C1 cubic Hermite through ``values`` and
    ``slopes`` at the increasing ``x``: scipy's ``CubicHermiteSpline(x, values, slopes).c``, its operations in
    its order (the same numbers bit for bit, tests/test_iso_roads.py), without its checks of the inputs,
    which a profile built here meets (finite, x increasing)."""
    dx = np.diff(x)
    slope = np.diff(values) / dx
    t = (slopes[:-1] + slopes[1:] - 2 * slope) / dx
    c = np.empty((4, len(dx)))
    np.divide(t, dx, out=c[0])
    np.subtract((slope - slopes[:-1]) / dx, t, out=c[1])
    c[2], c[3] = slopes[:-1], values[:-1]
    return c


def _slope_spectrum(spectrum: np.ndarray, k: np.ndarray, length_m: float) -> np.ndarray:
    slope = np.zeros_like(spectrum)
    slope[k] = spectrum[k] * (2j * math.pi * k / length_m)
    return slope


def road_length_m(speed_m_s: float, duration_s: float, fade_in_m: float, n_min_cycles_m: float,
                  length_m: float | None = None) -> float:
    """The length of profile a run generates: ``length_m`` when given, else the distance driven
    (speed x duration) plus the fade-in, and at least 1 / n_min so that the band's lowest
    frequency is one of the lines. The profile is never driven past its end (``sim.suite.tasks.iso``)."""
    if length_m is not None:
        return float(length_m)
    return float(max(speed_m_s * duration_s + fade_in_m, 1.0 / n_min_cycles_m))


def iso_road(road_class: str, speed_m_s: float, random: np.random.RandomState, length_m: float = 1000.0,
             waviness: float = 2.0, band_cycles_m: tuple[float, float] = ISO_BAND_CYCLES_M,
             fade_in_m: float = 5.0, grid_m: float = DEFAULT_GRID_M) -> SampledRoad:
    """An ISO 8608 road of ``road_class`` crossed at ``speed_m_s`` (module text).

    The reference height (for overshoot and settling, which mean little on a
    random road) is the profile's RMS over one period.
    """
    profile = sinusoid_profile(lambda n: iso_psd_m3(n, road_class, waviness), band_cycles_m, length_m,
                               random, grid_m, fade_in_m)
    rms = float(np.sqrt(np.mean(profile.c0**2)))
    return SampledRoad(profile, speed_m_s, 0.0, rms)
