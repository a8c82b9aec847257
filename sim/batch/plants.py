"""The plants of a sweep: what ``sim.batch.sweep`` perturbs, per vehicle (docs/batch.md).

``plant_space(base, vehicle)`` is what the sweep draws its plants from: the names of the
parameters, their nominal values, how a plant is made from drawn values and applied to a config,
and why a plant cannot be built.

A quarter-bus sweep perturbs the ``plant`` section, Table 1's ``PLANT_PARAMETERS`` (relative by
default), each > 0.

A bus sweep (``vehicle: half_bus`` or ``full_bus``) perturbs the ``bus``
section of its base config. Its parameter names:

- the body: ``mass_kg``, ``pitch_inertia_kg_m2``, ``roll_inertia_kg_m2``,
  ``yaw_inertia_kg_m2`` (relative by default, as the quarter bus's ``m1``; the
  principal inertias of a body satisfy A + B >= C, which MuJoCo checks: a pitch
  inertia raised alone beyond roll + yaw is refused), and the centre of mass
  ``cg_x_m`` (a loaded rear: negative), ``cg_y_m`` (a crowd on the left:
  positive), always absolute, in m from the wheelbase and track midpoint
  (a relative change of a position at 0 would mean nothing);
- every corner at once: ``m2``, ``k1``, ``c1``, ``k2``, ``c2``, relative to each
  corner's own nominal value (one factor for all), or absolute (the same value
  at every corner);
- one corner: ``fl.c1`` (a worn damper at the front left), ``rr.k2``, ... .

The half bus has no roll: ``cg_y_m``, ``roll_inertia_kg_m2`` and the right-hand
corners are not its parameters. A plant is the base config with its ``bus``
section changed; its centre of mass must stay inside the wheelbase and the
track (checked per draw, with the group and draw named).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

from models import bus as mb
from sim.config import Config, PlantConfig
from sim.errors import ConfigError

PLANT_PARAMETERS = ("m1", "m2", "k1", "k2", "c1", "c2")  # the quarter bus's
BODY_PARAMETERS = ("mass_kg", "pitch_inertia_kg_m2", "roll_inertia_kg_m2", "yaw_inertia_kg_m2", "cg_x_m", "cg_y_m")
INERTIAS = ("roll_inertia_kg_m2", "pitch_inertia_kg_m2", "yaw_inertia_kg_m2")
CORNER_PARAMETERS = ("m2", "k1", "c1", "k2", "c2")
POSITIONS = ("cg_x_m", "cg_y_m")  # absolute only
_NOT_HALF_BUS = ("roll_inertia_kg_m2", "cg_y_m")


def parameter_names(vehicle: str) -> tuple[str, ...]:
    """Every perturbable parameter of ``vehicle``, in the canonical order of the draws."""
    corners = mb.CORNERS[vehicle]
    body = [p for p in BODY_PARAMETERS if vehicle == "full_bus" or p not in _NOT_HALF_BUS]
    return (*body, *CORNER_PARAMETERS, *(f"{c}.{p}" for c in corners for p in CORNER_PARAMETERS))


def column_names(vehicle: str) -> tuple[str, ...]:
    """The plant's columns of a results table: the body's values and every corner's resolved ones."""
    corners = mb.CORNERS[vehicle]
    body = [p for p in BODY_PARAMETERS if vehicle == "full_bus" or p not in _NOT_HALF_BUS]
    return (*body, *(f"{c}.{p}" for c in corners for p in CORNER_PARAMETERS))


def corner_values(config: Config, vehicle: str) -> dict[str, dict[str, float]]:
    """Each corner's resolved Table 1 values (its override, else ``plant.*``)."""
    values = {}
    for corner in mb.CORNERS[vehicle]:
        overrides = getattr(config.bus.corners, corner)
        values[corner] = {p: getattr(config.plant, p) if getattr(overrides, p) is None else getattr(overrides, p)
                          for p in CORNER_PARAMETERS}
    return values


def plant_space(base: Config, vehicle: str):
    """The plant space of a sweep of ``vehicle`` on the ``base`` config."""
    return QuarterBusPlantSpace(base.plant) if vehicle == "quarter_bus" else BusPlantSpace(base, vehicle)


class QuarterBusPlantSpace:
    """The quarter bus's plant parameters (``PLANT_PARAMETERS``) as ``sim.batch.sweep`` draws them."""

    names = PLANT_PARAMETERS

    def __init__(self, base: PlantConfig):
        self.base = base

    def relative_default(self, name: str) -> bool:
        return True

    def check_relative(self, name: str, relative: bool) -> str | None:
        return None

    def nominal(self, name: str) -> float:
        return getattr(self.base, name)

    def make(self, values: Mapping[str, float], relative: Mapping[str, bool]) -> PlantConfig:
        return dataclasses.replace(self.base, **values)

    @staticmethod
    def apply(config: Config, plant: PlantConfig) -> Config:
        return config.replace(plant=plant)

    def problem(self, plant: PlantConfig):
        for parameter in PLANT_PARAMETERS:
            value = getattr(plant, parameter)
            if not (math.isfinite(value) and value > 0):
                return parameter, value, "must be > 0"
        return None


class BusPlantSpace:
    """What ``sim.batch.sweep`` needs to draw the plants of a bus sweep from its base config."""

    def __init__(self, base: Config, vehicle: str):
        self.base, self.vehicle = base, vehicle
        self.names = parameter_names(vehicle)
        self._corners = corner_values(base, vehicle)

    def relative_default(self, name: str) -> bool:
        return name not in POSITIONS

    def check_relative(self, name: str, relative: bool) -> str | None:
        """Why ``relative`` is refused for ``name`` (a problem text), or None."""
        if relative and name in POSITIONS:
            return "must be false: the centre of mass is given as a position, m from the midpoint"
        return None

    def nominal(self, name: str) -> float:
        """The value a relative perturbation multiplies: the body's value, a corner's, or 1 (every
        corner: a factor applied to each corner's own value)."""
        if name in BODY_PARAMETERS:
            return float(getattr(self.base.bus, name))
        if "." in name:
            corner, parameter = name.split(".")
            return float(self._corners[corner][parameter])
        return 1.0

    def make(self, values: Mapping[str, float], relative: Mapping[str, bool]):
        """The base config's ``bus`` section with ``values`` (absolute, or a factor for every corner)."""
        bus = self.base.bus
        body = {name: values[name] for name in BODY_PARAMETERS if name in values}
        corners = {c: dict(self._corners[c]) for c in self._corners}
        touched: dict[str, set] = {c: set() for c in corners}
        for name, value in values.items():
            if name in CORNER_PARAMETERS:  # every corner
                for corner in corners:
                    corners[corner][name] = corners[corner][name] * value if relative[name] else value
                    touched[corner].add(name)
            elif "." in name:
                corner, parameter = name.split(".")
                corners[corner][parameter] = value
                touched[corner].add(parameter)
        new_corners = {}
        for corner in ("fl", "fr", "rl", "rr"):
            section = getattr(bus.corners, corner)
            if touched.get(corner):
                section = dataclasses.replace(section, **{p: corners[corner][p] for p in touched[corner]})
            new_corners[corner] = section
        return dataclasses.replace(bus, **body, corners=dataclasses.replace(bus.corners, **new_corners))

    @staticmethod
    def apply(config: Config, section) -> Config:
        """``config`` with the plant ``section`` (a ``bus`` section of ``make``)."""
        return config.replace(bus=section)

    def problem(self, section) -> tuple[str, float, str] | None:
        """(parameter, value, what is wrong) for a plant that cannot be built, or None."""
        config = self.apply(self.base, section)
        bus = config.bus
        for name in BODY_PARAMETERS:
            value = getattr(bus, name)
            if name in POSITIONS:
                span, what = (bus.wheelbase_m, "wheelbase_m") if name == "cg_x_m" else (bus.track_m, "track_m")
                if not (math.isfinite(value) and abs(value) < span / 2):
                    return name, value, (f"puts the centre of mass outside the bus: |{name}| < bus.{what} / 2 "
                                         f"= {span / 2:g} m")
            elif not (math.isfinite(value) and value > 0):
                return name, value, "must be > 0"
        inertias = [float(getattr(bus, name)) for name in INERTIAS]
        for i, name in enumerate(INERTIAS):  # A + B >= C of every rigid body (MuJoCo refuses the model)
            others = [n for n in INERTIAS if n != name]
            if inertias[i] > sum(inertias) - inertias[i]:
                return name, inertias[i], (f"exceeds {others[0]} + {others[1]} = {sum(inertias) - inertias[i]:g} "
                                           "kg m^2, which no rigid body does (A + B >= C); perturb the others with it")
        for corner, values in corner_values(config, self.vehicle).items():
            for parameter, value in values.items():
                if not (math.isfinite(value) and value > 0):
                    return f"{corner}.{parameter}", value, "must be > 0"
        from sim.suite.vehicles import compile_bus

        try:  # anything else MuJoCo refuses (12 ms a plant): refused here, not as failed runs
            compile_bus(config, self.vehicle)
        except ConfigError as error:
            return "bus", float("nan"), str(error)
        return None


def plant_columns(config: Config, vehicle: str) -> dict[str, float]:
    """The run's plant columns (``column_names``), absolute, SI."""
    row = {name: float(getattr(config.bus, name)) for name in column_names(vehicle) if "." not in name}
    for corner, values in corner_values(config, vehicle).items():
        row.update({f"{corner}.{p}": float(v) for p, v in values.items()})
    return row
