"""The one model builder: a ``models.vehicle.Vehicle`` compiled through MjSpec, every vehicle alike.

Each wheel station is the Table 1 mechanism of ``models/quarter_bus.xml`` (road plate, wheel, tyre
tendon, road drive, the wheel's sensors), once per station: a named station ``s`` is attached
with the prefix ``s_`` in the bus's world (``models/bus_scene.xml``); the one unnamed station of a
vehicle whose body moves in heave alone (the quarter bus) is the one ``models/scene.xml`` includes,
and its own ``bus_body`` is the vehicle's body, so that its names and its order of dofs
(road, wheel, body) are those of the mechanism itself. A body that pitches (and rolls) is one
rigid body of its own: each attached station's ``bus_body`` is deleted (MjSpec then deletes what
refers to it: the suspension tendon, the active force and the body sensors), and the suspension
is made again on the vehicle's body as the fixed tendon

    s_suspension = body_heave - x_s body_pitch + y_s body_roll - s_wheel_heave,

the deflection Y1_s - Y2_s of ISO 8855 (x forward, y left, z up; pitch positive nose down, roll
positive left side up), so that the spring, damper and active forces are exactly those of the
linear 7-DOF (half bus: 4-DOF) model. The body's joints pass through its centre of mass, so
gravity gives no moment. Every station then gets its parameters and its spring preloads (``q = 0``
is the static equilibrium, ``static_preloads_m``) and the same add-ons, through the same code:
the one-sided tyre, bump stops, the hardening spring and asymmetric or quadratic damper, the
semi-active damper (``models.quarter_bus``'s mechanisms, over the station's suspension joints).
Units: SI (kg, N/m, N s/m, m, s, rad).
"""

from __future__ import annotations

import math
import pathlib

import mujoco
import numpy as np

from models import quarter_bus as qb
from models.bus import BOX_SIZE_M  # the box a body of its own is drawn as
from models.vehicle import Vehicle

STATION_PATH = pathlib.Path(__file__).with_name("quarter_bus.xml")
ONE_STATION_SCENE_PATH = pathlib.Path(__file__).with_name("scene.xml")  # the world, the station included
BUS_SCENE_PATH = pathlib.Path(__file__).with_name("bus_scene.xml")  # the world of a body on named stations

BODY = "bus_body"
BODY_JOINTS = {"heave": "body_heave", "pitch": "body_pitch", "roll": "body_roll"}
# Parts of the station's own body shell that a body of its own replaces with its own.
_STATION_SHELL_GEOMS = ("body_shell", "window_band")
# Rotation of a right-hand station by 180 degrees about z, so that its strut stands inboard like the left one's.
_RIGHT_SIDE_QUAT = (0.0, 0.0, 0.0, 1.0)


def element_name(station: str, element: str) -> str:
    """The compiled name of a station's element: ``wheel`` on an unnamed station, ``fl_wheel``."""
    return f"{station}_{element}" if station else element


def _own_body(vehicle: Vehicle) -> bool:
    """True when the body is the one station's own (it moves in heave alone)."""
    if vehicle.body_dofs != ("heave",):
        return False
    if len(vehicle.stations) != 1 or vehicle.stations[0].name:
        raise ValueError(f"vehicle {vehicle.name!r}: a body in heave alone carries one unnamed station, "
                         f"got {vehicle.station_names}")
    return True


def suspension_joints(vehicle: Vehicle) -> dict[str, dict[str, float]]:
    """{station: {joint: coef}} of each station's suspension tendon Y1_s - Y2_s (body joints, then the wheel)."""
    coefficients = {}
    for station, coefs in vehicle.suspension_coefficients().items():
        joints = {BODY_JOINTS[dof]: coef for dof, coef in coefs.items()}
        joints[element_name(station, qb.WHEEL_JOINT)] = -1.0
        coefficients[station] = joints
    return coefficients


def static_spring_forces_n(vehicle: Vehicle, gravity_m_s2: float = qb.STANDARD_GRAVITY_M_S2
                           ) -> dict[str, tuple[float, float]]:
    """{s: (suspension force, tyre force)} that hold the vehicle at rest under gravity, N (compression > 0).

    Several stations on one body are statically indeterminate, so the split is not guessed:
    the body is let down onto its springs, K q = f (K the stiffness matrix of body and
    wheels with the road fixed, f their weights), and the forces are those of the springs
    at that equilibrium. Any split that balances the body gives the same motion about it.
    """
    stations, body = vehicle.stations, vehicle.body_dofs
    size = len(body) + len(stations)
    stiffness = np.zeros((size, size))
    weight = np.zeros(size)
    weight[0] = -vehicle.mass_kg * gravity_m_s2
    rows = {}
    coefficients = vehicle.suspension_coefficients()
    for i, s in enumerate(stations):
        wheel = len(body) + i
        row = np.zeros(size)
        row[:len(body)] = [coefficients[s.name][dof] for dof in body]
        row[wheel] = -1.0
        rows[s.name] = row
        stiffness += s.k1 * np.outer(row, row)
        stiffness[wheel, wheel] += s.k2
        weight[wheel] = -s.m2 * gravity_m_s2
    rest = np.linalg.solve(stiffness, weight)
    forces = {}
    for s in stations:
        suspension = -s.k1 * float(rows[s.name] @ rest)
        # The wheel's own balance, exact in floating point rather than from the solve.
        forces[s.name] = (suspension, suspension + s.m2 * gravity_m_s2)
    return forces


def static_preloads_m(vehicle: Vehicle, gravity_m_s2: float = qb.STANDARD_GRAVITY_M_S2
                      ) -> dict[str, tuple[float, float]]:
    """{s: (suspension, tyre)}: how far each spring is compressed at rest, m. One station carries the
    whole body, and its preloads are Appendix A's closed form (``quarter_bus.static_deflections_m``)."""
    if len(vehicle.stations) == 1 and vehicle.body_dofs == ("heave",):
        s = vehicle.stations[0]
        plant = qb.PlantParameters(m1=vehicle.mass_kg, m2=s.m2, k1=s.k1, k2=s.k2, c1=s.c1, c2=s.c2)
        return {s.name: qb.static_deflections_m(plant, gravity_m_s2)}
    stations = {s.name: s for s in vehicle.stations}
    return {name: (suspension / stations[name].k1, tyre / stations[name].k2)
            for name, (suspension, tyre) in static_spring_forces_n(vehicle, gravity_m_s2).items()}


def build_spec(vehicle: Vehicle, timestep_s: float, integrator: str = "RK4",
               gravity_m_s2: float = qb.STANDARD_GRAVITY_M_S2, tyre_liftoff: bool = False,
               bump_stops: qb.BumpStops | None = None, suspension: qb.SuspensionNonlinearity | None = None,
               semi_active: qb.SemiActiveDamper | None = None) -> mujoco.MjSpec:
    """Returns the spec of ``vehicle`` in its world, its parameters and preloads set (module text).

    ``tyre_liftoff``: every tyre pushes but cannot pull (``quarter_bus.make_tyre_one_sided``);
    ``bump_stops``: every suspension's travel ends in the stops (``quarter_bus.add_bump_stops``);
    ``suspension``: the hardening spring and asymmetric damper (``add_suspension_nonlinearity``);
    ``semi_active``: every active force is a semi-active damper (``make_damper_semi_active``).
    """
    if integrator not in qb.INTEGRATOR_NAMES:
        raise ValueError(f"integrator {integrator!r}: expected one of {qb.INTEGRATOR_NAMES}")
    own = _own_body(vehicle)
    spec = mujoco.MjSpec.from_file(str(ONE_STATION_SCENE_PATH if own else BUS_SCENE_PATH))
    if not own:
        spec.modelname = vehicle.name
    spec.option.timestep = timestep_s
    spec.option.integrator = qb.INTEGRATORS[integrator]
    spec.option.gravity = [0.0, 0.0, -gravity_m_s2]
    mechanism = mujoco.MjSpec.from_file(str(STATION_PATH))
    station_body = mechanism.body(BODY)
    body = spec.body(BODY) if own else _add_body(spec, vehicle, float(station_body.pos[2]))
    body.mass = vehicle.mass_kg
    coefficients = suspension_joints(vehicle)
    preloads = static_preloads_m(vehicle, gravity_m_s2)
    cg_x, cg_y = vehicle.cg_m
    for station in vehicle.stations:
        name = station.name
        prefix = element_name(name, "")
        if not own:
            right = station.y_m + cg_y < 0
            quat = list(_RIGHT_SIDE_QUAT) if right else [1, 0, 0, 0]
            frame = spec.worldbody.add_frame(pos=[station.x_m + cg_x, station.y_m + cg_y, 0.0], quat=quat)
            spec.attach(mujoco.MjSpec.from_file(str(STATION_PATH)), prefix=prefix, frame=frame)
            # Deleting the copy's body deletes what refers to it: its suspension tendon, the
            # active force and the body sensors. They are made again on the vehicle's body.
            spec.delete(spec.body(prefix + BODY))
            spec.delete(spec.key(prefix + "rest"))
            mount = body.add_frame(pos=[station.x_m, station.y_m, 0.0], quat=quat)
            _copy_body_parts(station_body, mount, prefix)
            _make_suspension(spec, mechanism, prefix, coefficients[name])
        _set_station(spec, prefix, station, preloads[name])
        if tyre_liftoff:
            qb.make_tyre_one_sided(spec, prefix, station.k2, station.c2, preloads[name][1])
        if bump_stops is not None:
            qb.add_bump_stops(spec, prefix, coefficients[name], bump_stops)
        if suspension is not None:
            qb.add_suspension_nonlinearity(spec, prefix, coefficients[name], station.k1, station.c1, suspension)
        if semi_active is not None:
            qb.make_damper_semi_active(spec, prefix, semi_active, integrator)
    act = [semi_active.c_min_n_s_m] * len(vehicle.stations) if semi_active is not None else []
    if own:  # the mechanism's own rest key
        if act:
            spec.key("rest").act = act
        return spec
    _add_body_sensors(spec)
    nq = len(vehicle.body_dofs) + 2 * len(vehicle.stations)
    spec.add_key(name="rest", qpos=[0.0] * nq, qvel=[0.0] * nq, ctrl=[0.0] * len(spec.actuators), act=act)
    return spec


def compile_model(vehicle: Vehicle, timestep_s: float, integrator: str = "RK4",
                  gravity_m_s2: float = qb.STANDARD_GRAVITY_M_S2, **add_ons) -> mujoco.MjModel:
    """Compiles ``build_spec`` (``add_ons``: its ``tyre_liftoff``, ``bump_stops``, ``suspension``, ``semi_active``)."""
    return build_spec(vehicle, timestep_s, integrator, gravity_m_s2, **add_ons).compile()


def _set_station(spec: mujoco.MjSpec, prefix: str, station, preloads: tuple[float, float]) -> None:
    spec.body(prefix + "wheel").mass = station.m2
    for name, stiffness, damping, preload in (
        (qb.SUSPENSION_TENDON, station.k1, station.c1, preloads[0]),
        (qb.TYRE_TENDON, station.k2, station.c2, preloads[1]),
    ):
        tendon = spec.tendon(prefix + name)
        tendon.stiffness = [stiffness, 0.0, 0.0]
        tendon.damping = [damping, 0.0, 0.0]
        # Length is zero at rest, so a spring preloaded by its static load holds
        # the weight above it and the deviation dynamics are those of Appendix A.
        tendon.springlength = [preload, preload]


def _add_body(spec: mujoco.MjSpec, vehicle: Vehicle, height: float) -> mujoco.MjsBody:
    spec.add_material(name="body_paint", rgba=[0.85, 0.55, 0.1, 1])
    spec.add_material(name="glass", rgba=[0.12, 0.18, 0.25, 1], specular=0.8, shininess=0.8)
    cg_x, cg_y = vehicle.cg_m
    body = spec.worldbody.add_body(name=BODY, pos=[cg_x, cg_y, height])
    body.ipos = [0.0, 0.0, 0.0]
    body.inertia = list(vehicle.body_inertia_kg_m2)
    body.explicitinertial = True
    # All three through the centre of mass (the body's origin): gravity gives no moment.
    axes = {"heave": (mujoco.mjtJoint.mjJNT_SLIDE, [0, 0, 1]),
            "pitch": (mujoco.mjtJoint.mjJNT_HINGE, [0, 1, 0]),  # positive nose down
            "roll": (mujoco.mjtJoint.mjJNT_HINGE, [1, 0, 0])}   # positive left side up
    for dof in vehicle.body_dofs:
        kind, axis = axes[dof]
        body.add_joint(name=BODY_JOINTS[dof], type=kind, axis=axis, pos=[0, 0, 0],
                       limited=mujoco.mjtLimited.mjLIMITED_FALSE, damping=[0.0], armature=0.0)
    body.add_site(name="body_imu", pos=[0, 0, 0], size=[0.05, 0.05, 0.05])
    _add_shell(body, vehicle, height)
    return body


def _add_shell(body: mujoco.MjsBody, vehicle: Vehicle, height: float) -> None:
    """Drawing only (no mass, no contact): a box-like 12 m x 2.55 m x 3 m body with an arch over each axle."""
    length, width, _ = BOX_SIZE_M
    floor_z, roof_z, skirt_z = 1.2 - height, 3.35 - height, 0.35 - height
    cg_x, cg_y = vehicle.cg_m
    centre = [-cg_x, -cg_y]
    visual = dict(contype=0, conaffinity=0, group=1, density=0.0, type=mujoco.mjtGeom.mjGEOM_BOX)
    body.add_geom(name="body_shell", size=[length / 2, width / 2, (roof_z - floor_z) / 2],
                  pos=[centre[0], centre[1], (roof_z + floor_z) / 2], material="body_paint", **visual)
    arch = 0.65  # half length of a wheel arch, m
    axles = sorted({s.x_m + cg_x for s in vehicle.stations})  # from the rear, from the reference point
    edges = [-length / 2] + [e for x in axles for e in (x - arch, x + arch)] + [length / 2]
    for i, (start, end) in enumerate(zip(edges[::2], edges[1::2])):
        body.add_geom(name=f"body_skirt_{i}", size=[(end - start) / 2, width / 2, (floor_z - skirt_z) / 2],
                      pos=[centre[0] + (start + end) / 2, centre[1], (floor_z + skirt_z) / 2],
                      material="body_paint", **visual)
    for side, sign in (("left", 1), ("right", -1)):
        body.add_geom(name=f"window_band_{side}", size=[length / 2 - 0.4, 0.005, 0.45],
                      pos=[centre[0], centre[1] + sign * width / 2, roof_z - 0.7], material="glass", **visual)


def _copy_body_parts(station_body, mount: mujoco.MjsFrame, prefix: str) -> None:
    """The strut's upper parts and sites of the station's own body, at the station, on the vehicle's body."""
    for geom in station_body.geoms:
        if geom.name in _STATION_SHELL_GEOMS:
            continue
        copy = mount.add_geom(name=prefix + geom.name, type=geom.type, size=geom.size,
                              pos=geom.pos, quat=geom.quat, material=prefix + geom.material,
                              contype=geom.contype, conaffinity=geom.conaffinity, group=geom.group,
                              density=geom.density, rgba=geom.rgba)
        if not math.isnan(geom.fromto[0]):
            copy.fromto = geom.fromto
    for site in station_body.sites:
        mount.add_site(name=prefix + site.name, pos=site.pos, quat=site.quat, size=site.size,
                       group=site.group, type=site.type, rgba=site.rgba)


def _make_suspension(spec: mujoco.MjSpec, mechanism: mujoco.MjSpec, prefix: str, coefs: dict) -> None:
    """The station's suspension tendon on the vehicle's body, its active force and its sensors, as in the mechanism."""
    tendon = spec.add_tendon(name=prefix + qb.SUSPENSION_TENDON)
    for joint, coef in coefs.items():
        tendon.wrap_joint(joint, coef)
    source = mechanism.actuator(qb.ACTIVE_FORCE)
    spec.add_actuator(name=prefix + qb.ACTIVE_FORCE, target=tendon.name, trntype=source.trntype,
                      gear=source.gear, gaintype=source.gaintype, gainprm=source.gainprm,
                      biastype=source.biastype, biasprm=source.biasprm, dyntype=source.dyntype,
                      ctrllimited=source.ctrllimited, ctrlrange=source.ctrlrange)
    for sensor in mechanism.sensors:
        if sensor.objtype == mujoco.mjtObj.mjOBJ_TENDON and sensor.objname == qb.SUSPENSION_TENDON:
            spec.add_sensor(name=prefix + sensor.name, type=sensor.type, objtype=sensor.objtype,
                            objname=tendon.name)
        elif sensor.objtype == mujoco.mjtObj.mjOBJ_SITE and sensor.objname == "body_imu":
            # The body's accelerometer and velocimeter, above this station.
            spec.add_sensor(name=prefix + sensor.name, type=sensor.type, objtype=sensor.objtype,
                            objname=prefix + "body_imu")


def _add_body_sensors(spec: mujoco.MjSpec) -> None:
    """The body's own accelerometer (at the centre of mass) and gyro."""
    spec.add_sensor(name="body_accelerometer", type=mujoco.mjtSensor.mjSENS_ACCELEROMETER,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname="body_imu")
    spec.add_sensor(name="body_gyro", type=mujoco.mjtSensor.mjSENS_GYRO,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname="body_imu")
