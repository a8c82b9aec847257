"""The rows of a sweep's results table, one per run, for every vehicle.

A row holds the run's parameters (``Run.parameters``: the plant's columns,
``sim.batch.plants``), every metric of its episode by name (NaN where the
episode failed or did not give it), then, on the bus, the few whole-bus figures
of the summary (``BUS_SUMMARY``), each a maximum or a sum over the corners or
seats of the episode's own metrics, and last its status, message, wall time and
the version of the code that computed it (a cluster worker's).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from sim.batch import sweep
from sim.batch.sweep import Run

# The whole-bus figures of a bus row: name -> (how, per-corner or per-seat metric). Each is computed
# from the episode's own metrics only.
BUS_SUMMARY = {
    "max_seat_wk_rms_m_s2": ("max seat", "wk_rms_m_s2"),
    "max_rms_suspension_travel_m": ("max corner", "rms_suspension_travel_m"),
    "max_peak_deflection_m": ("max corner", "peak_deflection_m"),
    "max_rms_tyre_load_ratio": ("max corner", "rms_tyre_load_ratio"),
    "max_peak_dynamic_tyre_force_n": ("max corner", "peak_dynamic_tyre_force_n"),
    "max_rms_force_n": ("max corner", "rms_force_n"),
    "max_peak_force_n": ("max corner", "peak_force_n"),
    "total_mean_actuator_power_w": ("sum corner", "mean_actuator_power_w"),
    "total_actuator_energy_j": ("sum corner", "actuator_energy_j"),
}


def metric_names(run: Run) -> list[str]:
    """Every metric of an episode of ``run``'s vehicle (and the bus's seats), in a fixed order."""
    if run.design is None:
        from sim.analysis.metrics import METRICS

        return list(METRICS)
    from models import bus as mb
    from models.vehicle import from_bus
    from sim.analysis import metrics, seats
    from sim.suite.vehicles import bus_parameters

    return [*metrics.metric_units(from_bus(bus_parameters(run.config, run.vehicle))),
            *seats.metric_units(run.config, len(mb.CORNERS[run.vehicle]) == 4)]


def whole_bus_figures(metrics: dict, corners: Sequence[str], seat_names: Sequence[str]) -> dict[str, float]:
    """``BUS_SUMMARY`` from one episode's metrics (NaN where the metrics are missing)."""
    figures = {}
    for name, (how, metric) in BUS_SUMMARY.items():
        keys = ([f"seat_{s}_{metric}" for s in seat_names] if how == "max seat" else [f"{c}_{metric}" for c in corners])
        values = [metrics.get(key) for key in keys]
        if not keys or any(v is None for v in values):
            figures[name] = math.nan
        else:
            figures[name] = float(max(values) if how.startswith("max") else sum(values))
    return figures


def result_row(run: Run, result, names: Sequence[str]) -> dict:
    """The row of ``run`` and its episode's ``result`` (module text); ``names``: ``metric_names(run)``."""
    return _row(run, result.metrics if result.ok else {}, names, result.status, result.message,
                float(result.wall_time_s))


def failed_row(run: Run, error: Exception, names: Sequence[str]) -> dict:
    """The row of a run whose episode raised ``error``: no metric, status failed, the error as its message."""
    return _row(run, {}, names, "failed", f"error: {type(error).__name__}: {error}", 0.0)


def _row(run: Run, metrics: dict, names: Sequence[str], status: str, message: str, wall_time_s: float) -> dict:
    row = run.parameters()
    for name in names:
        value = metrics.get(name)
        row[name] = math.nan if value is None else float(value)  # settling NaN + ok: not settled
    if run.design is not None:
        from models import bus as mb

        row.update(whole_bus_figures(metrics, mb.CORNERS[run.vehicle], [seat.name for seat in run.config.bus.seats]))
    row.update(status=status, message=message, wall_time_s=wall_time_s, code_version=sweep.code_version())
    return row
