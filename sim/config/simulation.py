"""The ``simulation`` section: the time base and integrator; an episode's periods whole, enough, bounded."""

from dataclasses import dataclass

from models.quarter_bus import INTEGRATOR_NAMES
from sim import limits
from sim.config.schema import checked, one_of, positive
from sim.errors import ConfigError

_MIN_TIMESTEP_S = 1e-6  # below 1 us a 5-s episode takes hours, and rounding dominates


def _timestep(value: float) -> str | None:
    return None if value >= _MIN_TIMESTEP_S else f"must be >= {_MIN_TIMESTEP_S:g} s"


@dataclass(frozen=True)
class SimulationConfig:
    """Time base: physics step, control period and episode length, all in s."""

    timestep_s: float = checked(_timestep)
    control_period_s: float = checked(positive)
    duration_s: float = checked(positive)
    integrator: str = checked(one_of(INTEGRATOR_NAMES))


def check_size(simulation: SimulationConfig, source: str) -> None:
    """Bounds what one episode would hold and take (``sim.limits``), before any work."""
    rows = simulation.duration_s / simulation.control_period_s
    memory, time_s = limits.episode_estimate(simulation.duration_s, simulation.timestep_s,
                                             simulation.control_period_s)
    limits.check(f"{source}: simulation.duration_s: {simulation.duration_s!r} s ({rows:,.0f} trace rows at "
                 f"{simulation.timestep_s:g}-s steps)", memory, time_s)


def check_time_base(simulation: SimulationConfig, source: str) -> None:
    ratio = simulation.control_period_s / simulation.timestep_s
    if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
        raise ConfigError(f"{source}: simulation.control_period_s: {simulation.control_period_s!r} must be a whole "
                          f"multiple of simulation.timestep_s ({simulation.timestep_s!r})")
    periods = simulation.duration_s / simulation.control_period_s
    if periods >= 1 and abs(periods - round(periods)) > 1e-9 * periods:
        raise ConfigError(f"{source}: simulation.duration_s: {simulation.duration_s!r} must be a whole multiple of "
                          f"simulation.control_period_s ({simulation.control_period_s!r})")
    check_enough_periods(simulation.duration_s, simulation.control_period_s, f"{source}: simulation.duration_s")


# Fewer rows than this and the metrics are artefacts of the sampling, not the response: one row
# has zero RMS values, "perfect" overshoot and settling and no actuator energy; the energy needs
# two rows; peaks and settling need rows on both sides of the event. Ten periods (10 ms at the
# 1 kHz control rate) is a floor against meaningless runs, not a recommendation.
MIN_CONTROL_PERIODS = 10


def check_enough_periods(duration_s: float, control_period_s: float, where: str) -> None:
    """Raises ConfigError when an episode of ``duration_s`` has fewer than MIN_CONTROL_PERIODS
    control periods of ``control_period_s``; ``where`` names the setting."""
    if duration_s < MIN_CONTROL_PERIODS * control_period_s * (1 - 1e-9):
        raise ConfigError(f"{where}: {duration_s!r} must be at least {MIN_CONTROL_PERIODS} control periods "
                          f"({MIN_CONTROL_PERIODS} x {control_period_s!r} s = "
                          f"{MIN_CONTROL_PERIODS * control_period_s:g} s): fewer rows give metrics that mean nothing")
