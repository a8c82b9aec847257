"""Performance figures of an episode, each a function of the trace alone (see README).

Every metric here can be recomputed from ``trace.csv``; ``road_height_m`` is the
road's reference height (the step height, or the bump's crest).
"""

from __future__ import annotations

import math

import numpy as np

from sim.suite.trace import Trace

SETTLING_BAND = 0.02  # settling band: +/-2 % of the road height

# name -> (unit, definition) for the tables and README.
METRICS = {
    "peak_deflection_m": ("m", "max |Y1 - Y2|"),
    "overshoot_pct": ("%", "max |Y1 - Y2| / road height x 100"),
    "settling_time_s": ("s", "last t with |Y1 - Y2| > 2 % of road height (null: not settled)"),
    "rms_body_acc_m_s2": ("m/s^2", "sqrt(mean(Y1''^2))"),
    "peak_body_acc_m_s2": ("m/s^2", "max |Y1''|"),
    "rms_suspension_travel_m": ("m", "sqrt(mean((Y1 - Y2)^2))"),
    "peak_dynamic_tyre_force_n": ("N", "max |Ft|, Ft = k2 (W - Y2) + c2 (W' - Y2'), >= -(m1 + m2) g with lift-off"),
    "peak_force_n": ("N", "max |F|"),
    "actuator_energy_j": ("J", "sum over intervals of |F_k ((Y1-Y2)_(k+1) - (Y1-Y2)_k)|"),
    # Beyond the paper (sim/analysis/comfort.py; README "Beyond the paper"):
    "wk_rms_body_acc_m_s2": ("m/s^2", "sqrt(mean(a_w^2)), a_w = Y1'' through ISO 2631-1 Wk (comfort)"),
    "vdv_m_s1_75": ("m/s^1.75", "(sum a_w^4 dt)^(1/4), vibration dose value"),
    "rms_tyre_deflection_m": ("m", "sqrt(mean((Y2 - W)^2))"),
    "rms_tyre_load_ratio": ("1", "sqrt(mean(Ft^2)) / ((m1 + m2) g), Ft the dynamic tyre force (road holding)"),
    "tyre_lift_off_fraction": ("1", "fraction of rows with Ft <= -(m1 + m2) g: a real tyre would leave the road"),
    "rms_force_n": ("N", "sqrt(mean(F^2))"),
    "mean_actuator_power_w": ("W", "mean(|F (Y1' - Y2')|)"),
    # Tyre lift-off (sim/analysis/nonlinear.py, docs/nonlinear.md): on the linear plant the flights it would take
    "airborne_time_s": ("s", "rows with (m1 + m2) g + Ft <= 0 (the tyre would not push: the wheel flies) x period"),
    "airborne_count": ("1", "separate runs of such rows: the wheel's flights"),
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


def compute(trace: Trace, road_height_m: float, k2: float, c2: float,
            static_tyre_load_n: float | None = None, tyre_liftoff: bool = False) -> dict[str, float | None]:
    """Returns every metric of ``METRICS`` for ``trace``.

    Args:
        trace: the episode's rows (at least one).
        road_height_m: the road's reference height, m (> 0).
        k2: tyre stiffness, N/m; c2: tyre damping, N s/m (for the dynamic tyre force).
        static_tyre_load_n: (m1 + m2) g, N; None leaves the two road-holding ratios None.
        tyre_liftoff: the plant's tyre cannot pull (``nonlinear.tyre_liftoff``): the tyre metrics use
            the force it has, max(Ft, -(m1 + m2) g) (0 in total while airborne), not the linear Ft.
    """
    if len(trace) == 0:
        raise ValueError("trace has no rows")
    if not road_height_m > 0:
        raise ValueError(f"road_height_m must be > 0, got {road_height_m!r}")
    deflection = trace.deflection
    peak = float(np.max(np.abs(deflection)))
    tyre_force = k2 * (trace.W - trace.Y2) + c2 * (trace.W_dot - trace.Y2_dot)
    linear_tyre_force = tyre_force  # the flights: where the linear tyre would pull (its total <= 0)
    if tyre_liftoff and static_tyre_load_n is not None:
        tyre_force = np.maximum(tyre_force, -static_tyre_load_n)  # the one-sided tyre's dynamic force
    work = np.abs(trace.F[:-1] * np.diff(deflection))
    # Here, not at the top: a sweep's main process needs METRICS' names, not scipy.signal (0.7 s).
    from sim.analysis.comfort import comfort_metrics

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
        **comfort_metrics(trace.t, trace.body_acc, trace.F, trace.Y1_dot - trace.Y2_dot, tyre_force,
                          trace.Y2 - trace.W, static_tyre_load_n),
        **_airborne(trace, linear_tyre_force, static_tyre_load_n),
    }


def _airborne(trace: Trace, tyre_force: np.ndarray, static_tyre_load_n: float | None) -> dict:
    if static_tyre_load_n is None:
        return {"airborne_time_s": None, "airborne_count": None}
    from sim.analysis.nonlinear import airborne_metrics

    return airborne_metrics(trace.t, static_tyre_load_n + tyre_force > 0.0)


def static_tyre_load_n(plant) -> float:
    """(m1 + m2) g, N: the tyre's load at rest."""
    from models.quarter_bus import STANDARD_GRAVITY_M_S2

    return (plant.m1 + plant.m2) * STANDARD_GRAVITY_M_S2


def all_finite(metrics: dict[str, float | None]) -> bool:
    return all(v is None or math.isfinite(v) for v in metrics.values())
