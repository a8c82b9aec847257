"""Performance figures of an episode, each a function of the trace alone (see README).

Every metric here can be recomputed from ``trace.csv``; ``road_height_m`` is the
road's reference height (the step height, or the bump's crest). A vehicle's metrics
(``vehicle_metrics``) loop over its stations and its body dofs:

- per station s: every metric of ``METRICS`` (``compute``) on that station's columns, with its
  own k2, c2 and static tyre load, named ``metric_name(name, s)``: unsuffixed on one station
  (``peak_deflection_m``), prefixed on several (``fl_peak_deflection_m``);
- the body (``BODY_METRICS``): RMS and peak of the heave acceleration, and of each rotation's
  angle and angular acceleration it has. A one-station body is its station's body point (Y1 = Z),
  whose figures its station's already are: it has none of its own.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from models.vehicle import Vehicle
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


# name -> (column, unit, definition): the body's figures (a vehicle of several stations).
BODY_METRICS = {
    "rms_heave_acc_m_s2": ("Z_acc", "m/s^2", "sqrt(mean(Z''^2))"),
    "peak_heave_acc_m_s2": ("Z_acc", "m/s^2", "max |Z''|"),
    "rms_pitch_rad": ("pitch", "rad", "sqrt(mean(theta^2))"),
    "peak_pitch_rad": ("pitch", "rad", "max |theta|"),
    "rms_pitch_acc_rad_s2": ("pitch_acc", "rad/s^2", "sqrt(mean(theta''^2))"),
    "peak_pitch_acc_rad_s2": ("pitch_acc", "rad/s^2", "max |theta''|"),
    "rms_roll_rad": ("roll", "rad", "sqrt(mean(phi^2))"),
    "peak_roll_rad": ("roll", "rad", "max |phi|"),
    "rms_roll_acc_rad_s2": ("roll_acc", "rad/s^2", "sqrt(mean(phi''^2))"),
    "peak_roll_acc_rad_s2": ("roll_acc", "rad/s^2", "max |phi''|"),
}
_DOF_OF_COLUMN = {"Z": "heave", "pitch": "pitch", "roll": "roll"}  # a body column's first word -> its dof


def metric_name(name: str, station: str) -> str:
    """Metric ``name`` of ``station``: unsuffixed on a one-station vehicle (station ""), else ``<station>_<name>``."""
    return f"{station}_{name}" if station else name


def body_metric_names(vehicle: Vehicle) -> tuple[str, ...]:
    """The body's metrics of ``vehicle``: those of its body dofs; none on one station (module text)."""
    if len(vehicle.stations) == 1:
        return ()
    return tuple(name for name, (column, _, _) in BODY_METRICS.items()
                 if _DOF_OF_COLUMN[column.split("_")[0]] in vehicle.body_dofs)


def metric_units(vehicle: Vehicle) -> dict[str, str]:
    """Every metric name of ``vehicle`` with its unit (for ``metrics.json``), stations first."""
    units = {metric_name(name, s): unit for s in vehicle.station_names for name, (unit, _) in METRICS.items()}
    units.update({name: BODY_METRICS[name][1] for name in body_metric_names(vehicle)})
    return units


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


def vehicle_metrics(trace, road_height_m: float, vehicle: Vehicle, static_tyre_loads_n: Mapping[str, float] | None,
                    tyre_liftoff: bool = False) -> dict[str, float | None]:
    """Every metric of ``metric_units(vehicle)`` for ``trace`` (module text).

    Args:
        trace: the episode's rows: one station's ``Trace``, or a trace of several whose ``corner(s)``
            is station s's (``sim.suite.trace.Trace``).
        road_height_m: the road's reference height, m (> 0).
        vehicle: the vehicle (each station's k2, c2).
        static_tyre_loads_n: {station: its tyre's load at rest, N}; None leaves the road-holding ratios None.
        tyre_liftoff: the tyres cannot pull (``compute``).
    """
    if len(trace) == 0:
        raise ValueError("trace has no rows")
    if len(vehicle.stations) > 1 and tuple(trace.corners) != vehicle.station_names:
        raise ValueError(f"trace of stations {tuple(trace.corners)}, vehicle {vehicle.name} of {vehicle.station_names}")
    values: dict[str, float | None] = {}
    for s in vehicle.stations:
        own = trace if len(vehicle.stations) == 1 else trace.corner(s.name)
        static = None if static_tyre_loads_n is None else static_tyre_loads_n[s.name]
        station_values = compute(own, road_height_m, s.k2, s.c2, static, tyre_liftoff)
        values.update({metric_name(name, s.name): value for name, value in station_values.items()})
    for name in body_metric_names(vehicle):
        column = trace[BODY_METRICS[name][0]]
        values[name] = float(np.sqrt(np.mean(column**2)) if name.startswith("rms") else np.max(np.abs(column)))
    return values


def static_tyre_load_n(plant) -> float:
    """(m1 + m2) g, N: the tyre's load at rest."""
    from models.quarter_bus import STANDARD_GRAVITY_M_S2

    return (plant.m1 + plant.m2) * STANDARD_GRAVITY_M_S2


def all_finite(metrics: dict[str, float | None]) -> bool:
    return all(v is None or math.isfinite(v) for v in metrics.values())
