"""Performance figures of a bus episode, each a function of its ``trace.csv`` alone (and the parameters).

Per corner c: every quarter-bus metric of ``sim.analysis.metrics.METRICS`` on
that corner's columns (``BusTrace.corner``), named ``<c>_<metric>`` (e.g.
``fl_peak_deflection_m``), with the corner's own k2, c2 and static tyre load.
The body: RMS and peak of the heave acceleration, the pitch and roll angles and
their angular accelerations (``BODY_METRICS``; the half bus has no roll).
"""

from __future__ import annotations

import numpy as np

from models import bus as mb
from models.quarter_bus import STANDARD_GRAVITY_M_S2
from sim.analysis import metrics as quarter_metrics
from sim.analysis.report import _TITLES, format_value
from sim.suite.trace import Trace as BusTrace

# name -> (column, unit, definition)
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


def body_metric_names(corners) -> tuple[str, ...]:
    return tuple(name for name, (column, _, _) in BODY_METRICS.items()
                 if len(corners) == 4 or not column.startswith("roll"))


def metric_units(corners) -> dict[str, str]:
    """Every metric name of a vehicle with its unit (for ``metrics.json``)."""
    units = {f"{c}_{name}": unit for c in corners for name, (unit, _) in quarter_metrics.METRICS.items()}
    units.update({name: BODY_METRICS[name][1] for name in body_metric_names(corners)})
    return units


def compute(trace: BusTrace, road_height_m: float, params: mb.BusParameters,
            gravity_m_s2: float = STANDARD_GRAVITY_M_S2, tyre_liftoff: bool = False) -> dict[str, float | None]:
    """Every metric of the module text for ``trace``.

    Args:
        trace: the episode's rows (at least one).
        road_height_m: the road's reference height, m (> 0).
        params: the bus (each corner's k2, c2 and its static tyre load).
        tyre_liftoff: the tyres cannot pull (``sim.analysis.metrics.compute``).
    """
    if len(trace) == 0:
        raise ValueError("trace has no rows")
    if tuple(trace.corners) != tuple(mb.CORNERS[params.vehicle]):
        raise ValueError(f"trace of corners {trace.corners}, parameters of the {params.vehicle}")
    static = mb.static_spring_forces_n(params, gravity_m_s2)
    values: dict[str, float | None] = {}
    for corner in trace.corners:
        station = params.corners[corner]
        corner_values = quarter_metrics.compute(trace.corner(corner), road_height_m, station.k2, station.c2,
                                                static[corner][1], tyre_liftoff)
        values.update({f"{corner}_{name}": value for name, value in corner_values.items()})
    for name in body_metric_names(trace.corners):
        column = trace[BODY_METRICS[name][0]]
        values[name] = float(np.sqrt(np.mean(column**2)) if name.startswith("rms") else np.max(np.abs(column)))
    return values


# -- tables ----------------------------------------------------------------------------
_BODY_TITLES = {
    "rms_heave_acc_m_s2": "RMS heave acc m/s2", "peak_heave_acc_m_s2": "peak heave acc m/s2",
    "rms_pitch_rad": "RMS pitch rad", "peak_pitch_rad": "peak pitch rad",
    "rms_pitch_acc_rad_s2": "RMS pitch acc rad/s2", "peak_pitch_acc_rad_s2": "peak pitch acc rad/s2",
    "rms_roll_rad": "RMS roll rad", "peak_roll_rad": "peak roll rad",
    "rms_roll_acc_rad_s2": "RMS roll acc rad/s2", "peak_roll_acc_rad_s2": "peak roll acc rad/s2",
}
# The comparison table's corner columns: the worst corner's value.
_WORST_CORNER = ("peak_deflection_m", "rms_body_acc_m_s2", "peak_dynamic_tyre_force_n", "peak_force_n")


def _markdown(header, rows, left) -> str:
    """A markdown table; the columns in ``left`` are text (left-aligned), the others numbers."""
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]

    def line(cells):
        return "| " + " | ".join(str(c).ljust(w) if i in left else str(c).rjust(w)
                                 for i, (c, w) in enumerate(zip(cells, widths))) + " |"

    separator = "|" + "|".join(("-" * (w + 2)) if i in left else ("-" * (w + 1) + ":")
                               for i, w in enumerate(widths)) + "|"
    return "\n".join([line(header), separator, *map(line, rows)])


def metric_table(result, corners, duration_s: float | None = None) -> str:
    """One bus episode: a row per quarter-bus metric with a column per corner, then the body's metrics."""
    ok = result.ok
    rows = [[_TITLES[name], *((format_value(name, result.metrics[f"{c}_{name}"], duration_s) if ok else "-")
                              for c in corners)] for name in quarter_metrics.METRICS]
    corner_table = _markdown([f"{result.controller} on {result.road} ({result.status})", *corners], rows, {0})
    body_rows = [[_BODY_TITLES[name], format_value(name, result.metrics[name]) if ok else "-",
                  BODY_METRICS[name][2]] for name in body_metric_names(corners)]
    table = corner_table + "\n\n" + _markdown(["body", "value", "definition"], body_rows, {0, 2})
    return table if ok else f"{table}\n\n{result.message}"


def comparison_table(results, corners, duration_s: float | None = None) -> str:
    """One row per episode: the worst corner's headline metrics, then the body's."""
    body = body_metric_names(corners)
    header = ["controller", "road", "status", *(f"{_TITLES[n]} (worst)" for n in _WORST_CORNER),
              *(_BODY_TITLES[n] for n in body)]
    rows = []
    for result in results:
        if result.ok:
            worst = [format_value(n, max(result.metrics[f"{c}_{n}"] for c in corners), duration_s)
                     for n in _WORST_CORNER]
            cells = worst + [format_value(n, result.metrics[n]) for n in body]
        else:
            cells = ["-"] * (len(_WORST_CORNER) + len(body))
        rows.append([result.controller, result.road, result.status, *cells])
    return _markdown(header, rows, {0, 1, 2})
