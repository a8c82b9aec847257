"""Ride comfort (ISO 2631-1), road holding and actuator figures of an episode's trace.

ISO 2631-1:1997 Annex A gives the vertical weighting Wk as the product of

    band limiting   H_h(s) = 1 / (1 + sqrt(2) w1 / s + (w1 / s)^2)        f1 = 0.4 Hz (high-pass)
                    H_l(s) = 1 / (1 + sqrt(2) s / w2 + (s / w2)^2)        f2 = 100 Hz (low-pass)
    a-v transition  H_t(s) = (1 + s / w3) / (1 + s / (Q4 w4) + (s / w4)^2)  f3 = f4 = 12.5 Hz, Q4 = 0.63
    upward step     H_s(s) = (1 + s / (Q5 w5) + (s / w5)^2) / (1 + s / (Q6 w6) + (s / w6)^2) (w5 / w6)^2
                                                                          f5 = 2.37, f6 = 3.35 Hz, Q5 = Q6 = 0.91

with w_i = 2 pi f_i. ``wk_filter`` discretises each section by the bilinear
transform at the trace's sample rate, each of its frequencies pre-warped so
that the digital section has the analogue corner exactly; when f2 is within
10 % of the Nyquist frequency the low-pass is left out (the sampled signal
holds nothing above Nyquist). At 1 kHz the digital gain is within 0.5 % of
the standard's Table 3 up to 31.5 Hz and 3.3 % low at 100 Hz (the bilinear
map compresses the frequency axis there; a bus body has nothing there). The
weighted signal a_w starts from rest, as the bus does.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy import signal

# Wk of ISO 2631-1 Annex A (Table A.2): f1, f2, f3, f4, Q4, f5, Q5, f6, Q6.
WK_PARAMETERS = dict(f1=0.4, f2=100.0, f3=12.5, f4=12.5, q4=0.63, f5=2.37, q5=0.91, f6=3.35, q6=0.91)
# We (rotational vibration) and Wf (motion sickness, Annex D) of the same table; an infinite f3 is
# an a-v transition without its numerator's zero, infinite f5 = f6 no upward step (the standard's "-").
WE_PARAMETERS = dict(f1=0.4, f2=100.0, f3=1.0, f4=1.0, q4=0.63, f5=math.inf, q5=1.0, f6=math.inf, q6=1.0)
WF_PARAMETERS = dict(f1=0.08, f2=0.63, f3=math.inf, f4=0.25, q4=0.86, f5=0.0625, q5=0.80, f6=0.1, q6=0.80)
WEIGHTINGS = {"Wk": WK_PARAMETERS, "We": WE_PARAMETERS, "Wf": WF_PARAMETERS}


def analog_sections(p: dict, warp) -> list[tuple[list[float], list[float]]]:
    """(b, a) polynomials in s, highest power first, of each Wk section, with frequencies ``warp``ed."""
    w = {name: math.inf if math.isinf(p[name]) else warp(2.0 * math.pi * p[name])
         for name in ("f1", "f2", "f3", "f4", "f5", "f6")}
    w1, w2, w3, w4, w5, w6 = (w[f"f{i}"] for i in range(1, 7))
    sections = [
        ([1.0, 0.0, 0.0], [1.0, math.sqrt(2) * w1, w1 * w1]),           # high-pass, times s^2 / s^2
        ([1.0], [1.0 / (w2 * w2), math.sqrt(2) / w2, 1.0]),              # low-pass
        ([1.0 / w3, 1.0], [1.0 / (w4 * w4), 1.0 / (p["q4"] * w4), 1.0]),  # a-v transition (1 / inf = 0)
    ]
    if math.isfinite(w5):
        sections.append(([(w5 / w6) ** 2 / (w5 * w5), (w5 / w6) ** 2 / (p["q5"] * w5), (w5 / w6) ** 2],
                         [1.0 / (w6 * w6), 1.0 / (p["q6"] * w6), 1.0]))  # upward step
    return sections


def wk_analog_gain(frequency_hz) -> np.ndarray:
    """|Wk(j 2 pi f)| of the standard's transfer function (no discretisation)."""
    return analog_gain("Wk", frequency_hz)


def analog_gain(weighting: str, frequency_hz) -> np.ndarray:
    """|W(j 2 pi f)| of ``weighting`` (Wk, We, Wf: ``WEIGHTINGS``), the standard's transfer function."""
    s = 2j * math.pi * np.asarray(frequency_hz, dtype=float)
    gain = np.ones_like(s)
    for b, a in analog_sections(WEIGHTINGS[weighting], lambda w: w):
        gain = gain * np.polyval(b, s) / np.polyval(a, s)
    return np.abs(gain)


def wk_filter(sample_rate_hz: float) -> np.ndarray:
    """Second-order sections (scipy ``sos``) of Wk at ``sample_rate_hz`` (module text)."""
    return weighting_filter("Wk", sample_rate_hz)


def weighting_filter(weighting: str, sample_rate_hz: float) -> np.ndarray:
    """Second-order sections of ``weighting`` (Wk, We, Wf) at ``sample_rate_hz``, designed as Wk is."""
    if weighting not in WEIGHTINGS:
        raise ValueError(f"weighting {weighting!r} must be one of {', '.join(WEIGHTINGS)}")
    if not sample_rate_hz > 0:
        raise ValueError(f"sample_rate_hz must be > 0, got {sample_rate_hz!r}")
    # The design costs ~2 ms, as much as the rest of an episode's metrics: sim.batch computes
    # thousands, so each rate is designed once (a fresh copy each call: callers may write to it).
    return _design(weighting, float(sample_rate_hz)).copy()


@functools.lru_cache(maxsize=48)
def _design(weighting: str, fs: float) -> np.ndarray:
    p = WEIGHTINGS[weighting]
    low_pass = 2.0 * math.pi * p["f2"] < 0.9 * math.pi * fs
    parameters = p if low_pass else dict(p, f2=0.25 * fs)  # f2 dropped below
    sections = analog_sections(parameters, lambda w: 2.0 * fs * math.tan(w / (2.0 * fs)))
    if not low_pass:
        del sections[1]
    sos = []
    for b, a in sections:
        bz, az = signal.bilinear(b, a, fs)
        bz, az = np.pad(bz, (3 - len(bz), 0)), np.pad(az, (3 - len(az), 0))
        sos.append(np.concatenate([bz, az]) / az[0])
    return np.array(sos)


def weighted_acceleration(acceleration_m_s2: np.ndarray, sample_rate_hz: float, weighting: str = "Wk") -> np.ndarray:
    """a_w(t): the acceleration through ``weighting`` (default Wk), from rest, m/s^2 (rad/s^2 for We)."""
    return signal.sosfilt(weighting_filter(weighting, sample_rate_hz), np.asarray(acceleration_m_s2, dtype=float))


def fourth_powers(a_w: np.ndarray) -> np.ndarray:
    """a_w^4 as (a_w^2)^2, for the VDV: two roundings, as accurate as pow(a, 4) to within an ulp or
    two, and some fifty times cheaper than numpy's ``a_w**4`` (a libm pow per element: it was nine
    tenths of a batched chunk's metrics). Every VDV of the project takes its fourth powers here, so
    that a batched run's and a single run's agree to the last bit."""
    return np.square(np.square(a_w))


def comfort_metrics(t, body_acc, F, suspension_velocity, dynamic_tyre_force, tyre_deflection,
                    static_tyre_load_n: float | None) -> dict[str, float | None]:
    """The figures of ``sim.analysis.metrics`` that go beyond the paper (README, "Beyond the paper").

    Args:
        t: row times, s (uniform). body_acc: Y1'', m/s^2. F: force, N.
        suspension_velocity: Y1' - Y2', m/s. dynamic_tyre_force: k2 (W - Y2) + c2 (W' - Y2'), N
            (positive: more compressed than at rest). tyre_deflection: Y2 - W, m.
        static_tyre_load_n: (m1 + m2) g, N, or None (the road-holding ratios are then None).
    """
    rows = len(t)
    weighted_rms = vdv = None
    if rows >= 2:
        dt = float(t[1] - t[0])
        a_w = weighted_acceleration(body_acc, 1.0 / dt)
        weighted_rms = float(np.sqrt(np.mean(a_w**2)))
        vdv = float(np.sum(fourth_powers(a_w)) * dt) ** 0.25
    load_ratio = lift_off = None
    if static_tyre_load_n is not None:
        load_ratio = float(np.sqrt(np.mean(dynamic_tyre_force**2))) / static_tyre_load_n
        lift_off = float(np.mean(dynamic_tyre_force <= -static_tyre_load_n))  # <=: the one-sided tyre's force
    return {
        "wk_rms_body_acc_m_s2": weighted_rms,
        "vdv_m_s1_75": vdv,
        "rms_tyre_deflection_m": float(np.sqrt(np.mean(tyre_deflection**2))),
        "rms_tyre_load_ratio": load_ratio,
        "tyre_lift_off_fraction": lift_off,
        "rms_force_n": float(np.sqrt(np.mean(F**2))),
        "mean_actuator_power_w": float(np.mean(np.abs(F * suspension_velocity))),
    }
