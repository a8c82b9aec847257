"""The nonlinear MuJoCo model against its independent reference (``python -m sim.validate``).

The quarter bus with the one-sided tyre (``nonlinear.tyre_liftoff``) on the
paper's 0.1 m road step, which lifts the wheel off the road, against
``sim.analysis.nonlinear.simulate_liftoff`` (scipy, lift-off and landing located
by events): the largest error of Y1 - Y2 over the peak |Y1 - Y2|, and the
flights of both.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from sim.analysis import nonlinear
from sim.config import Config
from sim.suite.episode import build_controller
from sim.suite.fast_episode import run_fast_episode
from sim.suite.tasks import TASKS


@dataclass(frozen=True)
class LiftoffCase:
    road: str
    controller: str
    timestep_s: float
    relative_error: float      # max |error of Y1 - Y2| / peak |Y1 - Y2|
    peak_deflection_m: float
    reference_airborne_s: float  # total flight time, from the reference's located events
    reference_flights: int
    model_airborne_s: float    # the run's airborne_time_s metric (rows, so to one control period)
    model_flights: int
    plant: str = "tyre lift-off"  # which nonlinearities are on
    stop_hits: int = 0         # the run's stop_hits metric (0 without stops)
    peak_stop_force_n: float = 0.0


# plant -> (tyre_liftoff, bump_stops, spring_hardening, damper_asymmetric, damper_quadratic, semi_active)
PLANTS = {"tyre lift-off": (True, False, False, False, False, False),
          "bump stops": (False, True, False, False, False, False),
          "lift-off + stops": (True, True, False, False, False, False),
          "spring + damper": (False, False, True, True, False, False),
          "all four": (True, True, True, True, False, False),
          "quadratic damper": (False, False, False, False, True, False),
          "all five": (True, True, True, True, True, False),
          "semi-active damper": (False, False, False, False, False, True),
          "all five + semi-active": (True, True, True, True, True, True)}


def with_liftoff(config: Config, on: bool = True) -> Config:
    return config.replace(nonlinear=replace(config.nonlinear, tyre_liftoff=on))


def with_plant(config: Config, plant: str) -> Config:
    tyre, stops, spring, damper, quadratic, semi_active = PLANTS[plant]
    return config.replace(nonlinear=replace(config.nonlinear, tyre_liftoff=tyre, bump_stops=stops,
                                            spring_hardening=spring, damper_asymmetric=damper,
                                            damper_quadratic=quadratic, semi_active=semi_active))


def reference(config: Config, road: str, controller: str) -> dict[str, np.ndarray]:
    steps = round(config.simulation.duration_s / config.simulation.control_period_s)
    law = None if controller == "passive" else build_controller(config, controller)
    return nonlinear.simulate_nonlinear(config.plant, TASKS[road](config).task.road,
                                        config.simulation.control_period_s, steps, law,
                                        config.actuator.force_limit_n, tyre_liftoff=config.nonlinear.tyre_liftoff,
                                        stops=nonlinear.bump_stops(config.nonlinear),
                                        suspension=nonlinear.suspension_nonlinearity(config.nonlinear),
                                        semi_active=nonlinear.semi_active_damper(config.nonlinear))


def flights(events: np.ndarray, duration_s: float) -> tuple[float, int]:
    """(total airborne time s, number of lift-offs) from the reference's events."""
    airborne, count, left = 0.0, 0, None
    for time, landing in events:
        if landing == 0.0:
            left, count = time, count + 1
        elif left is not None:
            airborne, left = airborne + time - left, None
    if left is not None:
        airborne += duration_s - left
    return airborne, count


def case(config: Config, road: str, controller: str, plant: str, expected: dict | None = None) -> LiftoffCase:
    """The run of ``config`` with ``plant``'s nonlinearities against the reference (``expected``: reuse one)."""
    config = with_plant(config, plant)
    expected = reference(config, road, controller) if expected is None else expected
    airborne, count = flights(expected["events"], config.simulation.duration_s)
    deflection = expected["Y1"] - expected["Y2"]
    peak = float(np.max(np.abs(deflection)))
    result = run_fast_episode(config, controller, road)
    if not result.ok:
        raise RuntimeError(f"{controller} on {road} with {plant} failed: {result.message}")
    error = float(np.max(np.abs(result.trace.deflection - deflection))) / peak
    metrics = result.metrics
    return LiftoffCase(road, controller, config.simulation.timestep_s, error, peak, airborne, count,
                       metrics["airborne_time_s"], int(metrics["airborne_count"]), plant,
                       int(metrics.get("stop_hits", 0)), float(metrics.get("peak_stop_force_n", 0.0)))


# The rows of the table: (plant, controller, with a run at a ``refinement`` times smaller step too).
ROWS = (("tyre lift-off", "passive", True), ("tyre lift-off", "pd", False),
        ("bump stops", "passive", True), ("lift-off + stops", "passive", False),
        ("spring + damper", "passive", True), ("all four", "passive", False),
        ("all four", "pd", False), ("quadratic damper", "passive", True),
        ("all five", "passive", False), ("semi-active damper", "sa_skyhook", True),
        ("all five + semi-active", "pd", False))


def error_table(config: Config, refinement: int = 10, rows=ROWS, on_case=None) -> list[LiftoffCase]:
    """Each row of ``rows`` (as ``ROWS``) on the road step; ``on_case(case)`` after each run."""
    fine = config.replace(simulation=replace(config.simulation, timestep_s=config.simulation.timestep_s / refinement))
    cases = []
    for plant, controller, refine in rows:
        expected = reference(with_plant(config, plant), "step", controller)
        for current in ((config, fine) if refine else (config,)):
            cases.append(case(current, "step", controller, plant, expected))
            if on_case is not None:
                on_case(cases[-1])
    return cases
