"""Transient objectives of a design study: the metrics of a deterministic road (the step, the bump, the
pothole), which have no stationary form, so every design is simulated on each such road in the lean loop
``sim.run`` runs (``sim.suite.fast_episode``), and its objective is the episode's own metric.

A study names them as ``metrics.json`` does (``sim.analysis.metrics.METRICS``): the quarter bus's metric
itself; on the half and full bus the worst corner's (``fl_peak_deflection_m``, ...), and for the VDV the
worst seat's (``seat_<name>_vdv_m_s1_75``, as ``wk_rms_body_acc_m_s2`` is the worst seat's). Each
objective is the worst over the study's deterministic roads. A settling time the metrics leave null (the
deflection still outside its band at the run's end) makes the design infeasible (the ``settled``
margin), as does an episode that fails (diverged, or the controller raised).
"""

from __future__ import annotations

import dataclasses
import math

# Objective -> where the bus takes its worst: every corner's metric, or every seat's.
OBJECTIVES = {"peak_deflection_m": "corner", "overshoot_pct": "corner", "settling_time_s": "corner",
              "peak_body_acc_m_s2": "corner", "peak_force_n": "corner", "peak_dynamic_tyre_force_n": "corner",
              "vdv_m_s1_75": "seat"}
ROADS = ("step", "bump", "pothole")  # the deterministic roads with a reference height (roads.<name>)
SETTLED = "settled"                  # the margin of a study that names settling_time_s: 1 when not settled


@dataclasses.dataclass(frozen=True)
class TransientRoad:
    """A deterministic road of the config (``roads.<road>``, as the base config sets it), run for ``duration_s``."""

    road: str
    duration_s: float

    @property
    def label(self) -> str:
        return f"{self.road} ({self.duration_s:g} s)"


def episode_metrics(study, family: str, values: dict[str, float], road: TransientRoad) -> dict | None:
    """The metrics of the design simulated on ``road`` (``sim.suite.fast_episode``), None when it fails."""
    from sim.design.families import FAMILIES
    from sim.design.files import design_config
    from sim.suite.fast_episode import run_fast_episode

    config = design_config(study, family, values, road=road)
    result = run_fast_episode(config, FAMILIES[family].controller, road.road, config.run.seed,
                              vehicle=study.vehicle)
    return result.metrics if result.ok else None


def objective_values(metrics: dict, vehicle: str, config) -> dict[str, float | None]:
    """{objective: the quarter bus's metric, or the bus's worst corner's or seat's} (None: not settled)."""
    if vehicle == "quarter_bus":
        return {name: metrics[name] for name in OBJECTIVES}
    from models.bus import CORNERS
    from sim.analysis.seats import seat_positions_m

    out = {}
    for name, where in OBJECTIVES.items():
        keys = [f"seat_{s}_{name}" for s in seat_positions_m(config)] if where == "seat" \
            else [f"{c}_{name}" for c in CORNERS[vehicle]]
        values = [metrics[k] for k in keys]
        out[name] = None if any(v is None for v in values) else float(max(values))
    return out


def evaluate(study, family: str, values: dict[str, float]) -> dict[str, float] | None:
    """{objective: the worst over the study's deterministic roads, math.inf where not settled}, or None when an
    episode fails."""
    worst = {name: -math.inf for name in OBJECTIVES}
    for road in study.transient_roads:
        metrics = episode_metrics(study, family, values, road)
        if metrics is None:
            return None
        for name, value in objective_values(metrics, study.vehicle, study.config).items():
            worst[name] = max(worst[name], math.inf if value is None else float(value))
    return worst
