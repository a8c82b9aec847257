"""Two parallel ISO 8608 tracks (left and right wheel paths) with the coherence of a published road model.

Each track is the quarter bus's ISO road (``sim.roads.iso8608.sinusoid_profile``):
the lines n_k = k / L of the band, each of the deterministic amplitude
A_k = sqrt(2 Gd(n_k) / L), so that each track's spectrum is the class's exactly,
line by line, as the quarter bus's road is. The left track draws its phases
phi_k from the run's random state first, exactly as the quarter bus's road does
(same seed, same left track, bit for bit); the right track has the phases

    phi_k + s_k arccos(rho(n_k)),   s_k = +1 or -1 with probability 1/2 each (drawn next),

so that E[exp(i (phase_R - phase_L))] = rho(n_k): the tracks' cross-spectral
density is rho(n) Gd(n), real, and their coherence (Welch's magnitude squared
coherence) is rho(n)^2, while each track keeps its exact amplitudes.

Coherence models (``roads.iso.coherence_model``):

- ``isotropic``: the isotropic road surface of Dodds & Robson (1973, "The description
  of road surface roughness", J. Sound Vib. 31(2), 175-183) and Kamash & Robson (1978,
  "The application of isotropy in road surface modelling", J. Sound Vib. 57(1), 89-100):
  a surface whose two-dimensional spectrum depends only on the wavenumber's magnitude,
  S(|kappa|) ~ |kappa|^-(w+1), has on every straight line the track PSD Gd(n) ~ n^-w
  of ISO 8608 and, between two parallel tracks B apart, the cross-spectral density
  ratio

      rho(n) = 2 (x/2)^nu K_nu(x) / Gamma(nu),   x = 2 pi n B,  nu = w / 2,

  (K_nu the modified Bessel function of the second kind); for the standard's w = 2,
  rho = x K_1(x). B is ``roads.iso.coherence_separation_m`` (null: ``bus.track_m``)
  and w is the road's own ``roads.iso.waviness`` (isotropy ties them).
- ``independent``: rho = 0 (two unrelated tracks; a bound, not a road model).
- ``identical``: rho = 1 (the same profile under both tracks; the other bound).

The rear wheels meet each track ``wheelbase / speed`` later (``sim.roads.tracks.track_road``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import special

from sim.roads.iso8608 import DEFAULT_GRID_M, ISO_BAND_CYCLES_M, iso_psd_m3, sinusoid_profile
from sim.roads.profiles import SampledRoad

COHERENCE_MODELS = ("isotropic", "independent", "identical")


def coherence(n_cycles_m, model: str, separation_m: float, waviness: float = 2.0) -> np.ndarray:
    """rho(n): the real cross-spectral density ratio of the two tracks, G_LR(n) / Gd(n) (module text).

    Args:
        n_cycles_m: spatial frequency, cycles/m (>= 0).
        model: one of ``COHERENCE_MODELS``.
        separation_m: B, the distance between the tracks, m (> 0).
        waviness: w of Gd(n) ~ n^-w (> 0), for the isotropic model.
    """
    if model not in COHERENCE_MODELS:
        raise ValueError(f"coherence model {model!r} must be one of {', '.join(COHERENCE_MODELS)}")
    if not (math.isfinite(separation_m) and separation_m > 0):
        raise ValueError(f"separation_m must be a finite number > 0, got {separation_m!r}")
    if not (math.isfinite(waviness) and waviness > 0):
        raise ValueError(f"waviness must be a finite number > 0, got {waviness!r}")
    n = np.asarray(n_cycles_m, dtype=float)
    if model == "independent":
        return np.zeros_like(n)
    if model == "identical":
        return np.ones_like(n)
    nu = waviness / 2.0
    x = 2.0 * math.pi * n * separation_m
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        rho = 2.0 * (x / 2.0) ** nu * special.kv(nu, x) / special.gamma(nu)
    rho = np.where(x > 0, rho, 1.0)  # the limit x -> 0
    return np.clip(np.nan_to_num(rho, nan=0.0), 0.0, 1.0)[()]  # K_nu underflows to 0 far out


def band_lines(band_cycles_m: tuple[float, float], length_m: float) -> np.ndarray:
    """n_k = k / L, cycles/m: the lines ``sinusoid_profile`` sums for this band and length."""
    n_min, n_max = band_cycles_m
    k = np.arange(int(math.ceil(n_min * length_m - 1e-9)), int(math.floor(n_max * length_m + 1e-9)) + 1)
    return k[k > 0] / length_m


def two_track_profiles(road_class: str, random: np.random.RandomState, length_m: float, waviness: float = 2.0,
                       band_cycles_m: tuple[float, float] = ISO_BAND_CYCLES_M, fade_in_m: float = 5.0,
                       model: str = "isotropic", separation_m: float = 2.1, grid_m: float = DEFAULT_GRID_M,
                       right: bool = True):
    """(left, right) ``PiecewiseCubic`` profiles of distance (module text); right is None when not ``right``.

    Draws from ``random``: the left track's phases (as ``sim.roads.iso8608.iso_road``), then,
    for the right track, one uniform number per line for the sign s_k.
    """
    rho = coherence(band_lines(band_cycles_m, length_m), model, separation_m, waviness)  # checks first

    def psd(n):
        return iso_psd_m3(n, road_class, waviness)

    if not right:
        left_phases = random.uniform(0.0, 2.0 * math.pi, size=len(rho))  # the very draw of iso8608.iso_road
        return sinusoid_profile(psd, band_cycles_m, length_m, random, grid_m, fade_in_m, phases=left_phases), None
    left_phases, phases = line_phases(random, rho)
    return (sinusoid_profile(psd, band_cycles_m, length_m, random, grid_m, fade_in_m, phases=left_phases),
            sinusoid_profile(psd, band_cycles_m, length_m, random, grid_m, fade_in_m, phases=phases))


def line_phases(random: np.random.RandomState, rho: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(left, right) phases of the lines of coherence ``rho`` (module text), in the order they are drawn:
    the left phases (as ``sim.roads.iso8608.iso_road``), then one uniform number per line for s_k."""
    left = random.uniform(0.0, 2.0 * math.pi, size=len(rho))
    signs = np.where(random.uniform(0.0, 1.0, size=len(rho)) < 0.5, -1.0, 1.0)
    return left, left + signs * np.arccos(rho)


def two_track_roads(road_class: str, speed_m_s: float, random: np.random.RandomState, length_m: float,
                    waviness: float = 2.0, band_cycles_m: tuple[float, float] = ISO_BAND_CYCLES_M,
                    fade_in_m: float = 5.0, model: str = "isotropic", separation_m: float = 2.1,
                    right: bool = True) -> dict[str, SampledRoad]:
    """{"left": road, "right": road} crossed at ``speed_m_s`` (only "left" when not ``right``).

    Each road's reference height is its profile's RMS over one period, as the quarter bus's.
    """
    profiles = two_track_profiles(road_class, random, length_m, waviness, band_cycles_m, fade_in_m, model,
                                  separation_m, right=right)
    roads = {}
    for name, profile in zip(("left", "right"), profiles):
        if profile is not None:
            roads[name] = SampledRoad(profile, speed_m_s, 0.0, float(np.sqrt(np.mean(profile.c0**2))))
    return roads

