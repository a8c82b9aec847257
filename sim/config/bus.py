"""The ``bus`` section: the body of the half and full bus, its corners and its passengers' seats."""

import dataclasses
from dataclasses import dataclass

from sim.config.schema import checked, positive
from sim.errors import ConfigError


@dataclass(frozen=True)
class CornerConfig:
    """One wheel station's own Table 1 values; null takes ``plant.*``."""

    m2: float | None = checked(positive)
    k1: float | None = checked(positive)
    c1: float | None = checked(positive)
    k2: float | None = checked(positive)
    c2: float | None = checked(positive)


@dataclass(frozen=True)
class BusCornersConfig:
    """Per-corner overrides: front left, front right, rear left, rear right."""

    fl: CornerConfig
    fr: CornerConfig
    rl: CornerConfig
    rr: CornerConfig


@dataclass(frozen=True)
class SeatConfig:
    """A passenger's seat (``sim.analysis.seats``): its place on the floor from the wheelbase and track
    midpoint, x forward, y left, m; it must lie inside the body (``SEAT_BODY_HALF_SIZE_M``)."""

    name: str = checked(lambda v: None if v.isidentifier() else "must be a word of letters, digits and _")
    x_m: float
    y_m: float


# Half the length and width of the bus body (models.bus.BOX_SIZE_M: 12 m x 2.55 m), m.
SEAT_BODY_HALF_SIZE_M = (6.0, 1.275)


@dataclass(frozen=True)
class BusConfig:
    """The full bus (``models.bus.BusParameters``); the half bus is its left half (mass and inertias / 2).

    ``cg_x_m`` and ``cg_y_m`` place the centre of mass from the wheelbase and track
    midpoint (x forward, y left); it must lie inside the wheelbase and the track.
    """

    mass_kg: float = checked(positive)
    pitch_inertia_kg_m2: float = checked(positive)
    roll_inertia_kg_m2: float = checked(positive)
    yaw_inertia_kg_m2: float = checked(positive)
    wheelbase_m: float = checked(positive)
    track_m: float = checked(positive)
    cg_x_m: float
    cg_y_m: float
    corners: BusCornersConfig
    seats: list[SeatConfig]  # the passengers' seats (sim.analysis.seats, docs/ride.md)


def check_bus(bus: BusConfig, vehicle: str, source: str) -> None:
    """The centre of mass lies inside the wheelbase and track (the half bus's: on its plane, no right
    corners), every seat has its own name and lies inside the body."""
    for key, value, span, name in (("cg_x_m", bus.cg_x_m, bus.wheelbase_m, "wheelbase_m"),
                                   ("cg_y_m", bus.cg_y_m, bus.track_m, "track_m")):
        if not abs(value) < span / 2:
            raise ConfigError(f"{source}: bus.{key}: {value!r} must lie inside the bus: "
                              f"|{key}| < bus.{name} / 2 = {span / 2:g} m")
    if vehicle == "half_bus":
        if bus.cg_y_m != 0:
            raise ConfigError(f"{source}: bus.cg_y_m: {bus.cg_y_m!r} must be 0 for run.vehicle half_bus "
                              "(the half bus has no roll: run the full_bus for a one-sided load)")
        for corner in ("fr", "rr"):
            values = dataclasses.asdict(getattr(bus.corners, corner))
            for key, value in values.items():
                if value is not None:
                    raise ConfigError(f"{source}: bus.corners.{corner}.{key}: {value!r} must be null for "
                                      f"run.vehicle half_bus (its corners are fl and rl)")
    names = [seat.name for seat in bus.seats]
    for i, seat in enumerate(bus.seats):
        if names.index(seat.name) != i:
            raise ConfigError(f"{source}: bus.seats[{i}].name: {seat.name!r} is the name of bus.seats"
                              f"[{names.index(seat.name)}] too; every seat needs its own name")
        for key, value, half in (("x_m", seat.x_m, SEAT_BODY_HALF_SIZE_M[0]), ("y_m", seat.y_m,
                                                                             SEAT_BODY_HALF_SIZE_M[1])):
            if not abs(value) < half:
                raise ConfigError(f"{source}: bus.seats[{i}].{key}: {value!r} puts seat {seat.name} outside the "
                                  f"body: |{key}| < {half:g} m (the body is 12 m x 2.55 m about the wheelbase "
                                  "and track midpoint)")
