"""The half and the full bus: one rigid body on the quarter bus's wheel stations, built with MjSpec.

Each corner c is a copy of ``models/quarter_bus.xml`` attached with the prefix
``c_`` (road plate, wheel, tyre tendon, road drive and the wheel's sensors, as
the quarter bus has them). The copy's own ``bus_body`` is deleted (MjSpec then
deletes what refers to it: the suspension tendon, the active force and the body
sensors), and the suspension is made again on the one bus body as the fixed
tendon

    c_suspension = body_heave - x_c body_pitch + y_c body_roll - c_wheel_heave,

the deflection Y1_c - Y2_c of ISO 8855 (x forward, y left, z up; pitch positive
nose down, roll positive left side up), so that the spring, damper and active
forces are exactly those of the linear 7-DOF (half bus: 4-DOF) model. The body's
joints pass through its centre of mass, so gravity gives no moment; the spring
preloads make q = 0 the static equilibrium (``static_spring_forces_n``).
Units: SI (kg, N/m, N s/m, m, s, rad).
"""

from __future__ import annotations

import math
import pathlib
from collections.abc import Mapping
from dataclasses import dataclass, field

import mujoco
import numpy as np

from models import quarter_bus as qb

QUARTER_BUS_PATH = pathlib.Path(__file__).with_name("quarter_bus.xml")
SCENE_PATH = pathlib.Path(__file__).with_name("bus_scene.xml")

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
# The quarter bus's body: deleted from every attached station; its height above the road is the
# bus's centre-of-mass height (no effect on the linear dynamics: the body's joints pass through it).
_QUARTER_BODY = "bus_body"
# Parts of the quarter bus's own body shell that the whole bus replaces with its own.
_QUARTER_SHELL_GEOMS = ("body_shell", "window_band")
# Rotation of a right-hand corner's station by 180 degrees about z, so that its strut stands
# inboard like the left one's.
_RIGHT_SIDE_QUAT = (0.0, 0.0, 0.0, 1.0)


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
    """{c: (suspension force, tyre force)} that hold the bus at rest under gravity, N (compression > 0).

    Four corners on one body are statically indeterminate, so the split is not guessed:
    the bus is let down onto its springs, K q = f (K the stiffness matrix of body and
    wheels with the road fixed, f their weights), and the forces are those of the springs
    at that equilibrium. Any split that balances the body gives the same motion about it.
    """
    corners = CORNERS[params.vehicle]
    body = body_dofs(params.vehicle)
    size = len(body) + len(corners)
    stiffness = np.zeros((size, size))
    weight = np.zeros(size)
    weight[0] = -params.mass_kg * gravity_m_s2
    rows = {}
    coefficients = suspension_coefficients(params)
    for i, c in enumerate(corners):
        wheel = len(body) + i
        row = np.zeros(size)
        row[:len(body)] = [coefficients[c][joint] for joint in body]
        row[wheel] = -1.0
        rows[c] = row
        stiffness += params.corners[c].k1 * np.outer(row, row)
        stiffness[wheel, wheel] += params.corners[c].k2
        weight[wheel] = -params.corners[c].m2 * gravity_m_s2
    rest = np.linalg.solve(stiffness, weight)
    forces = {}
    for c in corners:
        suspension = -params.corners[c].k1 * float(rows[c] @ rest)
        # The wheel's own balance, exact in floating point rather than from the solve.
        forces[c] = (suspension, suspension + params.corners[c].m2 * gravity_m_s2)
    return forces


def static_corner_loads_n(params: BusParameters, gravity_m_s2: float = qb.STANDARD_GRAVITY_M_S2
                          ) -> dict[str, float]:
    """{c: the body's static load on corner c's suspension, N} (``static_spring_forces_n``)."""
    return {c: forces[0] for c, forces in static_spring_forces_n(params, gravity_m_s2).items()}


def build_spec(params: BusParameters, timestep_s: float, integrator: str = "RK4",
               gravity_m_s2: float = qb.STANDARD_GRAVITY_M_S2, tyre_liftoff: bool = False,
               bump_stops: qb.BumpStops | None = None,
               suspension: qb.SuspensionNonlinearity | None = None,
               semi_active: qb.SemiActiveDamper | None = None) -> mujoco.MjSpec:
    """Returns the bus scene's spec: the body, one attached wheel station per corner, preloads set.

    ``tyre_liftoff``: every corner's tyre pushes but cannot pull, the quarter bus's
    mechanism (``models.quarter_bus.make_tyre_one_sided``) on each corner's tyre tendon;
    ``bump_stops``: every corner's suspension travel ends in the quarter bus's stops
    (``models.quarter_bus.add_bump_stops`` over the corner's suspension coefficients).
    """
    if integrator not in qb.INTEGRATOR_NAMES:
        raise ValueError(f"integrator {integrator!r}: expected one of {qb.INTEGRATOR_NAMES}")
    spec = mujoco.MjSpec.from_file(str(SCENE_PATH))
    spec.modelname = params.vehicle
    spec.option.timestep = timestep_s
    spec.option.integrator = qb.INTEGRATORS[integrator]
    spec.option.gravity = [0.0, 0.0, -gravity_m_s2]

    station = mujoco.MjSpec.from_file(str(QUARTER_BUS_PATH))
    quarter_body = station.body(_QUARTER_BODY)
    height = float(quarter_body.pos[2])
    body = _add_body(spec, params, height)
    coefficients = suspension_coefficients(params)
    forces = static_spring_forces_n(params, gravity_m_s2)
    geometry = corner_geometry_m(params)
    for c in CORNERS[params.vehicle]:
        x, y = geometry[c]
        right = y < 0
        frame = spec.worldbody.add_frame(pos=[x, y, 0.0], quat=list(_RIGHT_SIDE_QUAT) if right else [1, 0, 0, 0])
        spec.attach(mujoco.MjSpec.from_file(str(QUARTER_BUS_PATH)), prefix=f"{c}_", frame=frame)
        # Deleting the copy's body deletes what refers to it: its suspension tendon, the
        # active force and the body sensors. They are made again on the bus body below.
        spec.delete(spec.body(corner_name(c, _QUARTER_BODY)))
        spec.delete(spec.key(corner_name(c, "rest")))
        mount = body.add_frame(pos=[x - params.cg_x_m, y - params.cg_y_m, 0.0],
                               quat=list(_RIGHT_SIDE_QUAT) if right else [1, 0, 0, 0])
        _copy_body_parts(quarter_body, mount, c)
        _make_suspension(spec, station, c, coefficients[c])
        _set_station(spec, c, params.corners[c], forces[c])
        if tyre_liftoff:
            station_params = params.corners[c]
            qb.make_tyre_one_sided(spec, f"{c}_", station_params.k2, station_params.c2,
                                   forces[c][1] / station_params.k2)
        if bump_stops is not None:
            qb.add_bump_stops(spec, f"{c}_", coefficients[c], bump_stops)
        if suspension is not None:
            qb.add_suspension_nonlinearity(spec, f"{c}_", coefficients[c], params.corners[c].k1,
                                           params.corners[c].c1, suspension)
        if semi_active is not None:
            qb.make_damper_semi_active(spec, f"{c}_", semi_active, integrator)
    _add_body_sensors(spec)
    nq = len(body_dofs(params.vehicle)) + 2 * len(CORNERS[params.vehicle])
    spec.add_key(name="rest", qpos=[0.0] * nq, qvel=[0.0] * nq, ctrl=[0.0] * len(spec.actuators),
                 act=[semi_active.c_min_n_s_m] * len(CORNERS[params.vehicle]) if semi_active is not None else [])
    return spec


def compile_model(params: BusParameters, timestep_s: float, integrator: str = "RK4",
                  gravity_m_s2: float = qb.STANDARD_GRAVITY_M_S2, tyre_liftoff: bool = False,
                  bump_stops: qb.BumpStops | None = None,
                  suspension: qb.SuspensionNonlinearity | None = None,
                  semi_active: qb.SemiActiveDamper | None = None) -> mujoco.MjModel:
    """Compiles ``build_spec``."""
    return build_spec(params, timestep_s, integrator, gravity_m_s2, tyre_liftoff, bump_stops, suspension,
                      semi_active).compile()


def _add_body(spec: mujoco.MjSpec, params: BusParameters, height: float) -> mujoco.MjsBody:
    spec.add_material(name="body_paint", rgba=[0.85, 0.55, 0.1, 1])
    spec.add_material(name="glass", rgba=[0.12, 0.18, 0.25, 1], specular=0.8, shininess=0.8)
    body = spec.worldbody.add_body(name=BODY, pos=[params.cg_x_m, params.cg_y_m, height])
    body.mass = params.mass_kg
    body.ipos = [0.0, 0.0, 0.0]
    body.inertia = [params.roll_inertia_kg_m2, params.pitch_inertia_kg_m2, params.yaw_inertia_kg_m2]
    body.explicitinertial = True
    # All three through the centre of mass (the body's origin): gravity gives no moment.
    axes = {HEAVE_JOINT: (mujoco.mjtJoint.mjJNT_SLIDE, [0, 0, 1]),
            PITCH_JOINT: (mujoco.mjtJoint.mjJNT_HINGE, [0, 1, 0]),  # positive nose down
            ROLL_JOINT: (mujoco.mjtJoint.mjJNT_HINGE, [1, 0, 0])}   # positive left side up
    for joint in body_dofs(params.vehicle):
        kind, axis = axes[joint]
        body.add_joint(name=joint, type=kind, axis=axis, pos=[0, 0, 0], limited=mujoco.mjtLimited.mjLIMITED_FALSE,
                       damping=[0.0], armature=0.0)
    body.add_site(name="body_imu", pos=[0, 0, 0], size=[0.05, 0.05, 0.05])
    _add_shell(body, params, height)
    return body


def _add_shell(body: mujoco.MjsBody, params: BusParameters, height: float) -> None:
    """Drawing only (no mass, no contact): a box-like 12 m x 2.55 m x 3 m body with wheel arches."""
    length, width, _ = BOX_SIZE_M
    floor_z, roof_z, skirt_z = 1.2 - height, 3.35 - height, 0.35 - height
    centre = [-params.cg_x_m, -params.cg_y_m]
    visual = dict(contype=0, conaffinity=0, group=1, density=0.0, type=mujoco.mjtGeom.mjGEOM_BOX)
    body.add_geom(name="body_shell", size=[length / 2, width / 2, (roof_z - floor_z) / 2],
                  pos=[centre[0], centre[1], (roof_z + floor_z) / 2], material="body_paint", **visual)
    half = params.wheelbase_m / 2
    arch = 0.65  # half length of a wheel arch, m
    spans = ((-length / 2, -half - arch), (-half + arch, half - arch), (half + arch, length / 2))
    for i, (start, end) in enumerate(spans):
        body.add_geom(name=f"body_skirt_{i}", size=[(end - start) / 2, width / 2, (floor_z - skirt_z) / 2],
                      pos=[centre[0] + (start + end) / 2, centre[1], (floor_z + skirt_z) / 2],
                      material="body_paint", **visual)
    for side, sign in (("left", 1), ("right", -1)):
        body.add_geom(name=f"window_band_{side}", size=[length / 2 - 0.4, 0.005, 0.45],
                      pos=[centre[0], centre[1] + sign * width / 2, roof_z - 0.7], material="glass", **visual)


def _copy_body_parts(quarter_body, mount: mujoco.MjsFrame, corner: str) -> None:
    """The strut's upper parts and sites of the quarter bus's body, at the corner, on the bus body."""
    for geom in quarter_body.geoms:
        if geom.name in _QUARTER_SHELL_GEOMS:
            continue
        copy = mount.add_geom(name=corner_name(corner, geom.name), type=geom.type, size=geom.size,
                              pos=geom.pos, quat=geom.quat, material=corner_name(corner, geom.material),
                              contype=geom.contype, conaffinity=geom.conaffinity, group=geom.group,
                              density=geom.density, rgba=geom.rgba)
        if not math.isnan(geom.fromto[0]):
            copy.fromto = geom.fromto
    for site in quarter_body.sites:
        mount.add_site(name=corner_name(corner, site.name), pos=site.pos, quat=site.quat, size=site.size,
                       group=site.group, type=site.type, rgba=site.rgba)


def _make_suspension(spec: mujoco.MjSpec, station: mujoco.MjSpec, corner: str, coefs: dict) -> None:
    """The corner's suspension tendon on the bus body, its active force and its sensors, as in the station."""
    tendon = spec.add_tendon(name=corner_name(corner, qb.SUSPENSION_TENDON))
    for joint, coef in coefs.items():
        tendon.wrap_joint(joint, coef)
    source = station.actuator(qb.ACTIVE_FORCE)
    spec.add_actuator(name=corner_name(corner, qb.ACTIVE_FORCE), target=tendon.name, trntype=source.trntype,
                      gear=source.gear, gaintype=source.gaintype, gainprm=source.gainprm,
                      biastype=source.biastype, biasprm=source.biasprm, dyntype=source.dyntype,
                      ctrllimited=source.ctrllimited, ctrlrange=source.ctrlrange)
    for sensor in station.sensors:
        if sensor.objtype == mujoco.mjtObj.mjOBJ_TENDON and sensor.objname == qb.SUSPENSION_TENDON:
            spec.add_sensor(name=corner_name(corner, sensor.name), type=sensor.type, objtype=sensor.objtype,
                            objname=tendon.name)
        elif sensor.objtype == mujoco.mjtObj.mjOBJ_SITE and sensor.objname == "body_imu":
            # The body's accelerometer and velocimeter, above this corner.
            spec.add_sensor(name=corner_name(corner, sensor.name), type=sensor.type, objtype=sensor.objtype,
                            objname=corner_name(corner, "body_imu"))


def _add_body_sensors(spec: mujoco.MjSpec) -> None:
    """The body's own accelerometer (at the centre of mass) and gyro."""
    spec.add_sensor(name="body_accelerometer", type=mujoco.mjtSensor.mjSENS_ACCELEROMETER,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname="body_imu")
    spec.add_sensor(name="body_gyro", type=mujoco.mjtSensor.mjSENS_GYRO,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname="body_imu")


def _set_station(spec: mujoco.MjSpec, corner: str, station: CornerParameters, forces: tuple[float, float]) -> None:
    spec.body(corner_name(corner, "wheel")).mass = station.m2
    for name, stiffness, damping, force in (
        (qb.SUSPENSION_TENDON, station.k1, station.c1, forces[0]),
        (qb.TYRE_TENDON, station.k2, station.c2, forces[1]),
    ):
        tendon = spec.tendon(corner_name(corner, name))
        tendon.stiffness = [stiffness, 0.0, 0.0]
        tendon.damping = [damping, 0.0, 0.0]
        # Length zero at rest: the spring, preloaded by its static force, holds the weight above it.
        preload = force / stiffness
        tendon.springlength = [preload, preload]
