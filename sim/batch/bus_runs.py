"""Bus runs of a sweep: one episode after the other through the bus's lean loop, and their rows.

Each run's controller is built from the run's ``design`` config, the sweep's
base config on the nominal bus, and then runs on the run's own (perturbed) bus
through ``sim.suite.bus_episode.run_fast_bus_episode``, the loop
``python -m sim.run --vehicle`` runs. A decoupled controller's parameters never
depend on the bus, so it is the controller ``sim.run`` builds for the same
config; a model-based whole-vehicle controller (``full_lqr``'s gain and
estimator, the modal skyhooks' distribution pinv(T) and their null modal gains)
is designed on the nominal bus, as a controller built for a bus before it is
loaded would be: that is what a robustness test asks of it.

A row holds the run's parameters (the bus's columns: ``sim.batch.plants``),
every metric of the bus episode (``sim.analysis.metrics``, ``seats``) and the
few whole-bus figures of the summary (``BUS_SUMMARY``), each a maximum or a sum
over the corners or seats of the episode's own metrics.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from models import bus as mb
from sim.batch.sweep import Run, code_version

# The whole-bus figures of a row: name -> (how, per-corner or per-seat metric). Each is computed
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
    """Every metric of a bus episode of ``run``'s vehicle and seats, in a fixed order."""
    from models.vehicle import from_bus
    from sim.analysis import metrics, seats
    from sim.suite.vehicles import bus_parameters

    corners = mb.CORNERS[run.vehicle]
    return [*metrics.metric_units(from_bus(bus_parameters(run.config, run.vehicle))),
            *seats.metric_units(run.config, len(corners) == 4)]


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
    """One row of a bus sweep's table (module text)."""
    row = run.parameters()
    metrics = result.metrics if result.ok else {}
    for name in names:
        value = metrics.get(name)
        row[name] = math.nan if value is None else float(value)
    corners = mb.CORNERS[run.vehicle]
    row.update(whole_bus_figures(metrics, corners, [seat.name for seat in run.config.bus.seats]))
    row.update(status=result.status, message=result.message, wall_time_s=float(result.wall_time_s),
               code_version=code_version())
    return row


def run_bus_chunk(chunk: Sequence[Run]) -> list[dict]:
    """Runs every bus run of ``chunk`` in turn; an exception fails its run alone (a failed row)."""
    from sim.suite.bus_episode import BusEpisodeResult, build_bus_controller, run_fast_bus_episode

    names = metric_names(chunk[0])
    batched = _run_batched(chunk)  # a chunk of one vectorised controller's plants (sim.batch.bus_batched)
    if batched is not None:
        return [result_row(run, result, names) for run, result in zip(chunk, batched)]
    rows = []
    for run in chunk:
        try:
            controller = build_bus_controller(run.design, run.controller, run.vehicle)
            result = run_fast_bus_episode(run.config, controller, run.road, run.seed, run.vehicle)
        except Exception as error:  # noqa: BLE001 - one broken run is recorded, the sweep goes on
            import numpy as np

            from sim.suite.trace import BusTrace, bus_columns as columns

            corners = mb.CORNERS[run.vehicle]
            result = BusEpisodeResult(run.controller, run.road, BusTrace(corners, np.zeros((0, len(columns(corners))))),
                                      status="failed", message=f"error: {type(error).__name__}: {error}",
                                      vehicle=run.vehicle)
        rows.append(result_row(run, result, names))
    return rows


def _run_batched(chunk: Sequence[Run]):
    """The chunk's results from one batched model, or None: not eligible, or a copy failed (then each
    run goes alone, its own result of record)."""
    from sim.batch.bus_batched import BatchedBusEpisodes, eligible

    first = chunk[0]
    if len(chunk) < 2 or any(run.batch_key() != first.batch_key() for run in chunk) \
            or not eligible(first.config, first.controller):
        return None
    try:
        return BatchedBusEpisodes([run.config for run in chunk], first.design, first.controller,
                                  [run.road for run in chunk], [run.seed for run in chunk],
                                  first.vehicle).run_batched()
    except Exception:  # noqa: BLE001 - Fallback or a build error: the runs one by one say what failed
        return None


def check_bus_controllers(runs: Iterable[Run]) -> None:
    """Builds each distinct controller once on the nominal bus, so that bad parameters fail before any work."""
    from sim.suite.bus_episode import build_bus_controller
    from sim.suite.episode import check_controller_sections

    seen = set()
    for run in runs:
        if not seen:
            check_controller_sections(run.design)
        key = (run.controller, repr(run.design.controllers.get(run.controller)))
        if key not in seen:
            seen.add(key)
            build_bus_controller(run.design, run.controller, run.vehicle)


def check_bus_roads(runs: Iterable[Run]) -> None:
    """Builds each distinct road once (a CSV's file, an ISO road's length), before any work.

    Raises:
        ConfigError: naming the sweep file and the road.
    """
    from sim.errors import ConfigError, UserError
    from sim.suite.roads import vehicle_road

    seen = set()
    for run in runs:
        key = (run.road, run.road_params, run.config.simulation.duration_s, run.seed)
        if key in seen:
            continue
        seen.add(key)
        try:
            vehicle_road(run.design, run.road, run.vehicle, random=run.seed)
        except UserError as error:
            raise ConfigError(f"{run.config.source}: roads.{run.road}: {error}") from None
