"""A config's vehicle: its parameters, its ``models.vehicle.Vehicle`` and its compiled model.

``compile_vehicle(config, vehicle)`` is the one door to a compiled model (``models.builder``, the
one MjSpec builder, of ``vehicle_of``: the ``Vehicle`` every per-station name and read comes from).
"""

from __future__ import annotations

import copy
import dataclasses

from models import builder
from models import bus as mb
from models.vehicle import Vehicle, from_bus, from_plant
from sim.analysis import nonlinear
from sim.config import Config
from sim.errors import ConfigError

BUS_VEHICLES = tuple(mb.CORNERS)


def bus_parameters(config: Config, vehicle: str | None = None) -> mb.BusParameters:
    """The ``models.bus.BusParameters`` of ``config``'s ``bus`` section for ``vehicle`` (default run.vehicle).

    The half bus is the left half of the configured bus: mass and inertias / 2,
    its wheels in one plane. A corner's null Table 1 value is ``plant``'s.

    Raises:
        ConfigError: naming the config and the key (the vehicle is not a bus, or a value is not allowed).
    """
    vehicle = vehicle or config.run.vehicle
    if vehicle not in mb.CORNERS:
        raise ConfigError(f"{config.source}: run.vehicle: {vehicle!r} is not a bus; choose one of "
                          f"{', '.join(mb.CORNERS)}")
    bus, plant = config.bus, config.plant
    corners = mb.CORNERS[vehicle]
    share = len(corners) / 4
    stations = {}
    for corner in corners:
        overrides = getattr(bus.corners, corner)
        stations[corner] = mb.CornerParameters(**{
            key: getattr(plant, key) if getattr(overrides, key) is None else getattr(overrides, key)
            for key in ("m2", "k1", "c1", "k2", "c2")})
    try:
        params = mb.BusParameters(vehicle=vehicle, mass_kg=bus.mass_kg * share,
                                  pitch_inertia_kg_m2=bus.pitch_inertia_kg_m2 * share,
                                  roll_inertia_kg_m2=bus.roll_inertia_kg_m2 * share,
                                  yaw_inertia_kg_m2=bus.yaw_inertia_kg_m2 * share, wheelbase_m=bus.wheelbase_m,
                                  track_m=bus.track_m, cg_x_m=bus.cg_x_m, cg_y_m=bus.cg_y_m, corners=stations)
    except ValueError as error:
        raise ConfigError(f"{config.source}: bus: {error} (run.vehicle {vehicle})") from None
    _check_static_loads(config, params)
    return params


def _check_static_loads(config: Config, params: mb.BusParameters) -> None:
    """Every corner carries the body at rest: a centre of mass far towards one corner (inside the
    wheelbase and track, the config's own check) leaves the diagonal one a load <= 0 on four
    springs, the body hanging from that wheel and its tyre pulling on the road. Such a rest state
    is no bus at all (with ``nonlinear.tyre_liftoff`` it could not even be one), so it is refused."""
    from sim.config import origin

    for corner, (suspension, tyre) in mb.static_spring_forces_n(params).items():
        if not suspension > 0:
            where = origin(config.source, config.overrides, ("bus.cg_x_m", "bus.cg_y_m", "bus.wheelbase_m", "bus.track_m"))
            raise ConfigError(f"{where}: bus.cg_x_m, bus.cg_y_m: ({config.bus.cg_x_m:g}, {config.bus.cg_y_m:g}) m "
                              f"leave corner {corner} a static load of {suspension:.0f} N at rest (its tyre "
                              f"{tyre:.0f} N, < 0 is a tyre in tension): the body would hang from that wheel; "
                              f"allowed: a centre of mass (and stations) that load every corner, > 0 N")


def compile_vehicle(config: Config, vehicle: str | None = None):
    """The compiled model of ``vehicle`` (default ``run.vehicle``) of ``config``: the one door every
    episode, scene and check goes through (``models.builder``, of ``vehicle_of``); MuJoCo's refusals
    become one ConfigError line naming the section of the values (``plant``, or ``bus``)."""
    vehicle = vehicle or config.run.vehicle
    simulation = config.simulation
    arguments = (vehicle_of(config, vehicle), simulation.timestep_s, simulation.integrator)
    add_ons = dict(tyre_liftoff=config.nonlinear.tyre_liftoff, bump_stops=nonlinear.bump_stops(config.nonlinear),
                   suspension=nonlinear.suspension_nonlinearity(config.nonlinear),
                   semi_active=nonlinear.semi_active_damper(config.nonlinear))
    # Compiling costs ~5 ms, a copy ~0.2 ms: each model is compiled once per process and copied
    # (mj_copyModel: the same model, every number), so that a caller that rewrites its model
    # rewrites its own. Keyed on the reprs (every number exactly, -0.0 apart from 0.0).
    key = repr((arguments, add_ons))
    compiled = _COMPILED.get(key)
    if compiled is None:
        try:
            compiled = builder.compile_model(*arguments, **add_ons)
        except ValueError as error:  # MuJoCo refuses the values, e.g. a mass below its minimum
            section = "plant" if vehicle == "quarter_bus" else "bus"
            raise ConfigError(f"{config.source}: {section}: MuJoCo cannot compile the model with these "
                              f"values: {' '.join(str(error).split())}") from None
        if len(_COMPILED) >= _COMPILED_MAX:
            _COMPILED.pop(next(iter(_COMPILED)), None)  # the oldest
        _COMPILED[key] = compiled
    return copy.copy(compiled)


# compile_vehicle's models, by the repr of their arguments (a sweep's plants each their own), oldest first.
_COMPILED: dict = {}
_COMPILED_MAX = 16


def compile_bus(config: Config, vehicle: str | None = None):
    """``compile_vehicle`` of ``config``'s bus (``vehicle`` a bus, default run.vehicle)."""
    vehicle = vehicle or config.run.vehicle
    if vehicle not in mb.CORNERS:
        bus_parameters(config, vehicle)  # its one line: the vehicle is not a bus
    return compile_vehicle(config, vehicle)


def vehicle_of(config: Config, vehicle: str | None = None) -> Vehicle:
    """The ``models.vehicle.Vehicle`` of ``vehicle`` (default ``run.vehicle``) of ``config``."""
    vehicle = vehicle or config.run.vehicle
    return from_plant(config.plant) if vehicle == "quarter_bus" else from_bus(bus_parameters(config, vehicle))


def with_vehicle(config: Config, vehicle: str) -> Config:
    """``config`` with ``run.vehicle`` set (no other check: the task factories check their own)."""
    return config.replace(run=dataclasses.replace(config.run, vehicle=vehicle))
