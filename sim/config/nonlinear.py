"""The ``nonlinear`` section: the plant beyond the paper's linear one (docs/nonlinear.md)."""

import dataclasses
from dataclasses import dataclass

from sim.config.schema import checked, in_range, non_negative, positive
from sim.errors import ConfigError


@dataclass(frozen=True)
class NonlinearConfig:
    """The plant beyond the paper's linear one (docs/nonlinear.md); all off: the paper's plant."""

    tyre_liftoff: bool  # the tyre pushes but cannot pull (models.quarter_bus.make_tyre_one_sided)
    bump_stops: bool    # the suspension travel ends in progressive rubber stops (models.quarter_bus.add_bump_stops)
    compression_travel_m: float = checked(lambda v: None if v > 0 else (
        "must be > 0: the compression stop lies inside the static deflection, the suspension would rest on it "
        "(travel is measured from the rest state)"))
    rebound_travel_m: float = checked(lambda v: None if v > 0 else (
        "must be > 0: the rest state already violates this rebound limit (travel is measured from the rest state)"))
    stop_stiffness_n_m: list[float] = checked(lambda v: None if v and all(k > 0 for k in v) else (
        "must be a non-empty list of rates > 0 (N/m), one per stage"))
    stop_stage_spacing_m: float = checked(positive)
    stop_stiffness_source: str  # where the rates come from (cite it)
    spring_hardening: bool      # the suspension spring k1 (s + eps s^3), tabled (models.quarter_bus.SuspensionNonlinearity)
    spring_epsilon_1_m2: float = checked(positive)
    spring_table_start_m: float = checked(positive)
    spring_table_step_m: float = checked(positive)
    spring_table_stages: int = checked(in_range(1, 1000))
    damper_asymmetric: bool     # rebound damping damper_rebound_ratio x c1, compression c1
    damper_rebound_ratio: float = checked(lambda v: None if v >= 1 else (
        "must be >= 1: rebound damping is at least the compression damping c1 (an asymmetric damper)"))
    # -- issue 14 items 3 and 4 (docs/nonlinear.md): the quadratic damper, the semi-active damper --
    damper_quadratic: bool      # true: the damper adds c_q s'|s'| to c1 s' (orifice flow), tabled inside the model
    damper_quadratic_n_s2_m2: float = checked(positive)
    damper_quadratic_table_step_m_s: float = checked(positive)
    damper_quadratic_table_stages: int = checked(in_range(1, 200))
    semi_active: bool           # true: the actuator is a continuously variable damper, F = -c s', c in [c_min, c_max]
    semi_active_c_min_n_s_m: float = checked(non_negative)
    semi_active_c_max_n_s_m: float = checked(positive)
    semi_active_response_time_s: float = checked(positive)


def check_semi_active(config: "Config", source: str) -> None:
    """The semi-active damper's range is ordered and its valve is not faster than the ECU commands it;
    its own response time replaces the actuator's lag and rate limit, which must then be null."""
    n = config.nonlinear
    if not n.semi_active:
        return
    if n.semi_active_c_min_n_s_m > n.semi_active_c_max_n_s_m:
        raise ConfigError(f"{source}: nonlinear.semi_active_c_min_n_s_m: {n.semi_active_c_min_n_s_m!r} must be "
                          f"<= nonlinear.semi_active_c_max_n_s_m ({n.semi_active_c_max_n_s_m!r})")
    period = config.simulation.control_period_s
    if n.semi_active_response_time_s < period * (1 - 1e-9):
        raise ConfigError(f"{source}: nonlinear.semi_active_response_time_s: {n.semi_active_response_time_s!r} "
                          f"must be >= simulation.control_period_s ({period!r}): the coefficient is commanded "
                          "once a period, a faster valve is not resolved")
    for key in ("bandwidth_hz", "rate_limit_n_s"):
        if getattr(config.actuator, key) is not None:
            raise ConfigError(f"{source}: actuator.{key}: {getattr(config.actuator, key)!r} must be null with "
                              "nonlinear.semi_active on: the damper's response time is its lag "
                              f"(--set actuator.{key}=null)")


def nonlinear_switches(config: "Config") -> list[str]:
    """The ``nonlinear.*`` switches of the config that are on (the plant beyond the paper's linear one)."""
    section = getattr(config, "nonlinear", None)
    if section is None:
        return []
    return [f.name for f in dataclasses.fields(section) if getattr(section, f.name) is True]
