"""The half and the full bus's parameters: one rigid body on the quarter bus's wheel stations.

``BusParameters`` holds the body (mass, inertias, centre of mass) and each corner's Table 1
values; the corners stand at the ends of the wheelbase and track (``corner_geometry_m``), ISO
8855 (x forward, y left, z up; pitch positive nose down, roll positive left side up). The
model is ``models.builder``'s, of ``models.vehicle.from_bus(params)``: one station per corner
under a body in heave, pitch (and roll), the preloads making q = 0 the static equilibrium
(``static_spring_forces_n``). Units: SI (kg, N/m, N s/m, m, s, rad).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import mujoco
import numpy as np

from models import quarter_bus as qb

VEHICLES = ("quarter_bus", "half_bus", "full_bus")
CORNERS = {"half_bus": ("fl", "rl"), "full_bus": ("fl", "fr", "rl", "rr")}

BODY = "bus_body"
HEAVE_JOINT = "body_heave"
PITCH_JOINT = "body_pitch"
ROLL_JOINT = "body_roll"

# The uniform box whose inertia is the default (the choice): length, width, height, m.
BOX_SIZE_M = (12.0, 2.55, 3.0)
DEFAULT_WHEELBASE_M = 6.0  # a = b = 3.0 m, typical of a 12 m two-axle city bus (the choice)
DEFAULT_TRACK_M = 2.1

def corner_name(corner: str, element: str) -> str:
    """The compiled name of a corner's element, e.g. ``corner_name("fl", "wheel") == "fl_wheel"``."""
    return f"{corner}_{element}"


@dataclass(frozen=True)
class CornerParameters:
    """A wheel station's Table 1 parameters (the sprung load comes from the body), SI units.

    Attributes:
        m2: suspension (wheel) mass, kg.
        k1: suspension spring constant, N/m.
        c1: suspension damping constant, N s/m.
        k2: wheel and tyre spring constant, N/m.
        c2: wheel and tyre damping constant, N s/m.
    """

    m2: float
    k1: float
    c1: float
    k2: float
    c2: float


@dataclass(frozen=True)
class BusParameters:
    """The whole bus, SI units.

    Attributes:
        vehicle: ``half_bus`` or ``full_bus``.
        mass_kg: body (sprung) mass M, kg.
        pitch_inertia_kg_m2: Iyy about the centre of mass, kg m^2.
        roll_inertia_kg_m2: Ixx about the centre of mass, kg m^2 (unused by the half bus's dynamics).
        yaw_inertia_kg_m2: Izz about the centre of mass, kg m^2 (no yaw joint; enters at second order).
        wheelbase_m: front to rear axle, m.
        track_m: left to right wheel, m (the half bus's wheels lie in one plane: unused).
        cg_x_m: centre of mass ahead of the wheelbase midpoint, m.
        cg_y_m: centre of mass left of the track midpoint, m (0 for the half bus).
        corners: corner name -> its ``CornerParameters``, for every corner of ``CORNERS[vehicle]``.
    """

    vehicle: str
    mass_kg: float
    pitch_inertia_kg_m2: float
    roll_inertia_kg_m2: float
    yaw_inertia_kg_m2: float
    wheelbase_m: float
    track_m: float
    cg_x_m: float
    cg_y_m: float
    corners: Mapping[str, CornerParameters] = field(default_factory=dict)

    def __post_init__(self):
        _validate(self)


def _validate(params: BusParameters) -> None:
    if params.vehicle not in CORNERS:
        raise ValueError(f"vehicle {params.vehicle!r}: expected one of {tuple(CORNERS)}")
    for name in ("mass_kg", "pitch_inertia_kg_m2", "roll_inertia_kg_m2", "yaw_inertia_kg_m2",
                 "wheelbase_m", "track_m"):
        value = getattr(params, name)
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r}: expected a positive number")
    if not abs(params.cg_x_m) < params.wheelbase_m / 2:
        raise ValueError(f"cg_x_m = {params.cg_x_m!r}: expected within the wheelbase, "
                         f"|cg_x_m| < {params.wheelbase_m / 2:g} m")
    if params.vehicle == "half_bus" and params.cg_y_m != 0:
        raise ValueError(f"cg_y_m = {params.cg_y_m!r}: the half bus has no roll, expected 0")
    if not abs(params.cg_y_m) < params.track_m / 2:
        raise ValueError(f"cg_y_m = {params.cg_y_m!r}: expected within the track, "
                         f"|cg_y_m| < {params.track_m / 2:g} m")
    expected = CORNERS[params.vehicle]
    if tuple(sorted(params.corners)) != tuple(sorted(expected)):
        raise ValueError(f"corners {tuple(params.corners)}: the {params.vehicle} has {expected}")
    for corner, values in params.corners.items():
        for name in ("m2", "k1", "c1", "k2", "c2"):
            value = getattr(values, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"corner {corner} {name} = {value!r}: expected a positive number")


def box_inertias_kg_m2(mass_kg: float, size_m=BOX_SIZE_M) -> tuple[float, float, float]:
    """(Ixx, Iyy, Izz) of a uniform box of ``mass_kg`` and (length, width, height) ``size_m``."""
    length, width, height = size_m
    return (mass_kg * (width**2 + height**2) / 12, mass_kg * (length**2 + height**2) / 12,
            mass_kg * (length**2 + width**2) / 12)


def default_parameters(vehicle: str, plant: qb.PlantParameters) -> BusParameters:
    """The issue's default bus from the quarter bus's Table 1 ``plant``.

    Every corner carries Table 1 (m2, k1, c1, k2, c2) and the static sprung load m1, so
    the full bus's body mass is M = 4 m1 (the half bus, its left half: 2 m1); the inertias
    are those of a uniform 12 m x 2.55 m x 3 m box of that mass; wheelbase 6.0 m, track
    2.1 m, centre of mass midway between the axles and the wheels.
    """
    if vehicle not in CORNERS:
        raise ValueError(f"vehicle {vehicle!r}: expected one of {tuple(CORNERS)} "
                         f"(the quarter bus is models.quarter_bus)")
    corners = CORNERS[vehicle]
    mass = len(corners) * plant.m1
    # The full bus's box inertias; the half bus is its left half (M/2, Iyy/2, ...).
    ixx, iyy, izz = (value * len(corners) / 4 for value in box_inertias_kg_m2(4 * plant.m1))
    station = CornerParameters(m2=plant.m2, k1=plant.k1, c1=plant.c1, k2=plant.k2, c2=plant.c2)
    return BusParameters(vehicle=vehicle, mass_kg=mass, pitch_inertia_kg_m2=iyy, roll_inertia_kg_m2=ixx,
                         yaw_inertia_kg_m2=izz, wheelbase_m=DEFAULT_WHEELBASE_M, track_m=DEFAULT_TRACK_M,
                         cg_x_m=0.0, cg_y_m=0.0, corners={c: station for c in corners})


def corner_geometry_m(params: BusParameters) -> dict[str, tuple[float, float]]:
    """{c: (x, y)} of each wheel from the wheelbase and track midpoint, m (the half bus: y = 0)."""
    half_track = params.track_m / 2 if params.vehicle == "full_bus" else 0.0
    places = {"fl": (1, 1), "fr": (1, -1), "rl": (-1, 1), "rr": (-1, -1)}
    return {c: (places[c][0] * params.wheelbase_m / 2, places[c][1] * half_track)
            for c in CORNERS[params.vehicle]}


def corner_positions_m(params: BusParameters) -> dict[str, tuple[float, float]]:
    """{c: (x_c, y_c)} of each wheel from the centre of mass, m: Y1_c = Z - x_c theta + y_c phi."""
    return {c: (x - params.cg_x_m, y - params.cg_y_m) for c, (x, y) in corner_geometry_m(params).items()}


def body_dofs(vehicle: str) -> tuple[str, ...]:
    """The body's joints: heave and pitch, and roll for the full bus."""
    return (HEAVE_JOINT, PITCH_JOINT, ROLL_JOINT) if vehicle == "full_bus" else (HEAVE_JOINT, PITCH_JOINT)


def suspension_coefficients(params: BusParameters) -> dict[str, dict[str, float]]:
    """{c: {joint: coef}} of each corner's suspension tendon Y1_c - Y2_c."""
    coefficients = {}
    for c, (x, y) in corner_positions_m(params).items():
        coefs = {HEAVE_JOINT: 1.0, PITCH_JOINT: -x}
        if params.vehicle == "full_bus":
            coefs[ROLL_JOINT] = y
        coefs[corner_name(c, qb.WHEEL_JOINT)] = -1.0
        coefficients[c] = coefs
    return coefficients


def static_spring_forces_n(params: BusParameters, gravity_m_s2: float = qb.STANDARD_GRAVITY_M_S2
                           ) -> dict[str, tuple[float, float]]:
    """{c: (suspension force, tyre force)} that hold the bus at rest, N (``models.builder.static_spring_forces_n``)."""
    from models import builder  # below models.vehicle, which reads this module
    from models.vehicle import from_bus

    return builder.static_spring_forces_n(from_bus(params), gravity_m_s2)


def static_corner_loads_n(params: BusParameters, gravity_m_s2: float = qb.STANDARD_GRAVITY_M_S2
                          ) -> dict[str, float]:
    """{c: the body's static load on corner c's suspension, N} (``static_spring_forces_n``)."""
    return {c: forces[0] for c, forces in static_spring_forces_n(params, gravity_m_s2).items()}


def build_spec(params: BusParameters, timestep_s: float, integrator: str = "RK4",
               gravity_m_s2: float = qb.STANDARD_GRAVITY_M_S2, **add_ons) -> mujoco.MjSpec:
    """The spec of the bus of ``params``: ``models.builder.build_spec`` of ``models.vehicle.from_bus(params)``
    (the bus's door, for the callers that hold its ``BusParameters``; ``add_ons`` as that function's)."""
    from models import builder  # below models.vehicle, which reads this module
    from models.vehicle import from_bus

    return builder.build_spec(from_bus(params), timestep_s, integrator, gravity_m_s2, **add_ons)


def compile_model(params: BusParameters, timestep_s: float, integrator: str = "RK4",
                  gravity_m_s2: float = qb.STANDARD_GRAVITY_M_S2, **add_ons) -> mujoco.MjModel:
    """Compiles ``build_spec``."""
    return build_spec(params, timestep_s, integrator, gravity_m_s2, **add_ons).compile()
