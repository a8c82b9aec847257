"""A vehicle: one rigid body on N wheel stations, the description every layer reads.

The field's own model: each station is the Table 1 mechanism (wheel mass m2 on the tyre spring
k2 and damper c2, under the suspension spring k1 and damper c1) at (x, y) from the body's centre
of mass (ISO 8855: x forward, y left; pitch positive nose down, roll positive left side up), and
the body has the degrees of freedom it needs:

    quarter bus   one station "",               body in heave
    half bus      stations fl, rl,              heave and pitch
    full bus      stations fl, fr, rl, rr,      heave, pitch and roll

A user's own vehicle (a three-axle coach) is another ``Vehicle``, not new code. The body point
above station s moves as ``heave - x_s pitch + y_s roll`` (``suspension_coefficients``).

Names are squeezed as python-control squeezes a SISO response: a one-station vehicle's columns
and metrics keep their unsuffixed names (``Y1``, ``F``), N stations suffix them (``Y1_fl``);
``column`` makes every such name, so a trace, a metric and an observation never disagree.
Units: SI (kg, kg m^2, N/m, N s/m, m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from models import bus as mb
from models import quarter_bus as qb

BODY_DOFS = ("heave", "pitch", "roll")
_BODY_DOFS_BY_STATIONS = {1: ("heave",), 2: ("heave", "pitch")}  # otherwise all three


@dataclass(frozen=True)
class Station:
    """One wheel station: its name, its place from the body's centre of mass, its Table 1 values.

    Attributes:
        name: "" for a one-station vehicle (its names stay unsuffixed), else e.g. "fl".
        x_m: ahead of the centre of mass, m.
        y_m: left of the centre of mass, m.
        m2, k1, c1, k2, c2: wheel mass (kg), suspension and tyre springs (N/m) and dampers (N s/m).
    """

    name: str
    x_m: float
    y_m: float
    m2: float
    k1: float
    c1: float
    k2: float
    c2: float


@dataclass(frozen=True)
class Vehicle:
    """A body with ``body_dofs`` on ``stations``.

    Attributes:
        name: the config's vehicle name (``quarter_bus``, ``half_bus``, ``full_bus``).
        stations: the wheel stations, in the order of every per-station column.
        body_dofs: a prefix of ``BODY_DOFS``: the body's joints.
        mass_kg: the body's (sprung) mass, kg (the quarter bus: m1).
        pitch_inertia_kg_m2, roll_inertia_kg_m2: about the centre of mass (0 where the dof is absent).
        cg_m: (x, y) of the centre of mass from the point the stations are laid out about (the
            wheelbase and track midpoint), m: where a body of its own stands in the world.
        body_inertia_kg_m2: (Ixx, Iyy, Izz) of a body of its own about its centre of mass, as the
            model holds it (MuJoCo wants all three, the dofs it lacks included), kg m^2; unused
            by a body in heave alone, which is its one station's own (``models.builder``).
    """

    name: str
    stations: tuple[Station, ...]
    body_dofs: tuple[str, ...]
    mass_kg: float
    pitch_inertia_kg_m2: float = 0.0
    roll_inertia_kg_m2: float = 0.0
    cg_m: tuple[float, float] = (0.0, 0.0)
    body_inertia_kg_m2: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self):
        if not self.stations:
            raise ValueError(f"vehicle {self.name!r}: expected at least one wheel station")
        names = [s.name for s in self.stations]
        if len(set(names)) != len(names) or (len(names) > 1 and "" in names):
            raise ValueError(f"vehicle {self.name!r}: stations {names} need distinct names "
                             f"(\"\" only for a one-station vehicle)")
        if self.body_dofs != BODY_DOFS[:len(self.body_dofs)] or not self.body_dofs:
            raise ValueError(f"vehicle {self.name!r}: body_dofs {self.body_dofs}: expected a prefix of {BODY_DOFS}")
        inertias = {"pitch": self.pitch_inertia_kg_m2, "roll": self.roll_inertia_kg_m2}
        for value, label in [(self.mass_kg, "mass_kg")] + [(inertias[d], f"{d}_inertia_kg_m2")
                                                            for d in self.body_dofs[1:]]:
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"vehicle {self.name!r}: {label} = {value!r}: expected a positive number")

    @property
    def station_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.stations)

    def column(self, base: str, station: str) -> str:
        """The name of ``base`` at ``station``: ``Y1`` on a one-station vehicle, ``Y1_fl`` otherwise."""
        return f"{base}_{station}" if station else base

    def columns(self, base: str) -> tuple[str, ...]:
        """``base`` at every station, in station order."""
        return tuple(self.column(base, s.name) for s in self.stations)

    def suspension_coefficients(self) -> dict[str, dict[str, float]]:
        """{station: {body dof: coefficient}} of the body point above it: heave - x pitch + y roll."""
        by_dof = {"heave": lambda s: 1.0, "pitch": lambda s: -s.x_m, "roll": lambda s: s.y_m}
        return {s.name: {d: by_dof[d](s) for d in self.body_dofs} for s in self.stations}


def from_plant(plant: qb.PlantParameters) -> Vehicle:
    """The quarter bus of Table 1: one station "" under the body m1, heave only."""
    station = Station(name="", x_m=0.0, y_m=0.0, m2=plant.m2, k1=plant.k1, c1=plant.c1, k2=plant.k2, c2=plant.c2)
    return Vehicle(name="quarter_bus", stations=(station,), body_dofs=("heave",), mass_kg=plant.m1)


def from_bus(params: mb.BusParameters) -> Vehicle:
    """The half or full bus of ``params``: its corners in ``models.bus.CORNERS`` order."""
    places = mb.corner_positions_m(params)
    stations = tuple(Station(name=c, x_m=places[c][0], y_m=places[c][1], m2=params.corners[c].m2,
                             k1=params.corners[c].k1, c1=params.corners[c].c1, k2=params.corners[c].k2,
                             c2=params.corners[c].c2) for c in mb.CORNERS[params.vehicle])
    dofs = _BODY_DOFS_BY_STATIONS.get(len(stations), BODY_DOFS)
    return Vehicle(name=params.vehicle, stations=stations, body_dofs=dofs, mass_kg=params.mass_kg,
                   pitch_inertia_kg_m2=params.pitch_inertia_kg_m2,
                   roll_inertia_kg_m2=params.roll_inertia_kg_m2 if "roll" in dofs else 0.0,
                   cg_m=(params.cg_x_m, params.cg_y_m),
                   body_inertia_kg_m2=(params.roll_inertia_kg_m2, params.pitch_inertia_kg_m2,
                                       params.yaw_inertia_kg_m2))
