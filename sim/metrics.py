"""Performance figures of an episode, each a function of the trace alone (see README).

Every metric here can be recomputed from ``trace.csv``; ``road_height_m`` is the
road's reference height (the step height, or the bump's crest).
"""

from __future__ import annotations

import math

import numpy as np

from sim.trace import Trace

SETTLING_BAND = 0.02  # settling band: +/-2 % of the road height

# name -> (unit, definition) for the tables and README.
METRICS = {
    "peak_deflection_m": ("m", "max |Y1 - Y2|"),
    "overshoot_pct": ("%", "max |Y1 - Y2| / road height x 100"),
    "settling_time_s": ("s", "last t with |Y1 - Y2| > 2 % of road height (null: not settled)"),
    "rms_body_acc_m_s2": ("m/s^2", "sqrt(mean(Y1''^2))"),
    "peak_body_acc_m_s2": ("m/s^2", "max |Y1''|"),
    "rms_suspension_travel_m": ("m", "sqrt(mean((Y1 - Y2)^2))"),
    "peak_dynamic_tyre_force_n": ("N", "max |k2 (W - Y2) + c2 (W' - Y2')|"),
    "peak_force_n": ("N", "max |F|"),
    "actuator_energy_j": ("J", "sum over intervals of |F_k ((Y1-Y2)_(k+1) - (Y1-Y2)_k)|"),
}


def settling_time_s(trace: Trace, road_height_m: float) -> float | None:
    """The last time |Y1 - Y2| is outside the settling band, s; None if it is outside at the end.

    A response that never leaves the band settles at t = 0.
    """
    band = SETTLING_BAND * road_height_m
    outside = np.flatnonzero(np.abs(trace.deflection) > band)
    if outside.size == 0:
        return 0.0
    if outside[-1] == len(trace) - 1:
        return None
    return float(trace.t[outside[-1]])


def compute(trace: Trace, road_height_m: float, k2: float, c2: float) -> dict[str, float | None]:
    """Returns every metric of ``METRICS`` for ``trace``.

    Args:
        trace: the episode's rows (at least one).
        road_height_m: the road's reference height, m (> 0).
        k2: tyre stiffness, N/m; c2: tyre damping, N s/m (for the dynamic tyre force).
    """
    if len(trace) == 0:
        raise ValueError("trace has no rows")
    if not road_height_m > 0:
        raise ValueError(f"road_height_m must be > 0, got {road_height_m!r}")
    deflection = trace.deflection
    peak = float(np.max(np.abs(deflection)))
    tyre_force = k2 * (trace.W - trace.Y2) + c2 * (trace.W_dot - trace.Y2_dot)
    work = np.abs(trace.F[:-1] * np.diff(deflection))
    return {
        "peak_deflection_m": peak,
        "overshoot_pct": 100.0 * peak / road_height_m,
        "settling_time_s": settling_time_s(trace, road_height_m),
        "rms_body_acc_m_s2": float(np.sqrt(np.mean(trace.body_acc**2))),
        "peak_body_acc_m_s2": float(np.max(np.abs(trace.body_acc))),
        "rms_suspension_travel_m": float(np.sqrt(np.mean(deflection**2))),
        "peak_dynamic_tyre_force_n": float(np.max(np.abs(tyre_force))),
        "peak_force_n": float(np.max(np.abs(trace.F))),
        "actuator_energy_j": float(np.sum(work)),
    }


def all_finite(metrics: dict[str, float | None]) -> bool:
    return all(v is None or math.isfinite(v) for v in metrics.values())
