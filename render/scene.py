"""The render model of any vehicle: its spec, the road under its stations, the world, coils and tyre marks.

One builder for the quarter, half and full bus: a ``models.vehicle.Vehicle`` is N wheel stations
under one body, and every station gets the same drawing (its spring coil stretched between its
seats, marks on its tyre that turn as it rolls, its road plate replaced by the scrolling road,
``render.road_meshes``). The world around it (``render.worlds``) is the quarter bus's or the
bus's. The physics of this copy is never stepped: a frame sets its joints from a trace or a live
state. Everything added is one mesh geom per colour or per part (``render.meshes`` says why).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from models import builder, bus
from models import vehicle as mv
from render import meshes
from render.road_meshes import road_parts
from render.worlds import BUS_WORLD, MATERIALS, QUARTER_BUS_WORLD

# Parts of a wheel station's strut, drawn outboard (World.outboard_struts): mirrored y in their frame.
_WHEEL_STRUT_GEOMS = ("axle_stub", "axle_beam", "damper_tube")
_WHEEL_STRUT_SITES = ("spring_lower", "damper_lower")
_BODY_STRUT_GEOMS = ("strut_mount", "damper_rod")
_BODY_STRUT_SITES = ("spring_upper", "damper_upper")


def element(station: str, name: str) -> str:
    """The model's name of a station's element: ``wheel`` on a one-station vehicle, ``fl_wheel`` otherwise."""
    return builder.element_name(station, name)


def vehicle_spec(params):
    """(``Vehicle``, its ``MjSpec`` in its world, that world's ``World``) of ``params``.

    ``params``: a ``models.bus.BusParameters`` (the half or full bus), else the quarter bus's plant.
    """
    if isinstance(params, bus.BusParameters):
        vehicle, world = mv.from_bus(params), BUS_WORLD
    else:
        vehicle, world = mv.from_plant(params), QUARTER_BUS_WORLD
    return vehicle, builder.build_spec(vehicle, timestep_s=0.001), world


class Scene:
    """A compiled render model of a vehicle, and what a frame needs to move in it.

    Args:
        params: the vehicle's parameters (``vehicle_spec``).
        width, height: the largest frame drawn, pixels.
        road: the ``render.road_meshes.TravelledRoad`` drawn; None: each station's road plate moves with
            its own W (the four-post rig).
        duration_s: length of the episode, s (the road is built as far as the vehicle drives in it).

    Attributes:
        vehicle, world: the ``Vehicle`` and the ``World`` it is drawn in.
        model: the compiled render model (its physics is never stepped).
        speed_m_s: the road's speed; None when the road is drawn as road plates.
        animator: the ``Animator`` of its frames.
    """

    def __init__(self, params, width: int, height: int, road, duration_s: float):
        self.vehicle, spec, world = vehicle_spec(params)
        self.world = world
        self.speed_m_s = None if road is None else road.speed_m_s
        stations = self.vehicle.station_names
        spec.visual.global_.offwidth = max(width, spec.visual.global_.offwidth)
        spec.visual.global_.offheight = max(height, spec.visual.global_.offheight)
        if world.cylinder_stacks is not None:
            spec.visual.quality.numstacks = world.cylinder_stacks
        for name, rgba in meshes.COLOURS.items():
            spec.add_material(name=name, rgba=rgba)
        for geom in spec.geoms:
            if geom.name.startswith("body_skirt"):
                geom.material = "skirt_paint"
        body = spec.body(bus.BODY)
        if world.trim:
            for name, ((vertices, faces), material) in trim(spec).items():
                meshes.add_mesh_geom(spec, body, name, vertices, faces, material)
        if world.outboard_struts:
            for s in stations:
                for name in _WHEEL_STRUT_GEOMS + _BODY_STRUT_GEOMS:
                    _mirror_y(spec.geom(element(s, name)))
                for name in _WHEEL_STRUT_SITES + _BODY_STRUT_SITES:
                    _mirror_y(spec.site(element(s, name)))

        parts = {}
        if road is not None:
            for s in stations:
                spec.geom(element(s, meshes.ROAD_SURFACE_GEOM)).group = meshes.HIDDEN_GROUP
            parts.update(road_parts(road, road.speed_m_s * duration_s, world))
        if world.ground_half_length_m is not None:  # the ground's tiles replace the floor
            spec.geom("floor").group = meshes.HIDDEN_GROUP
        parts.update(world.ground(travelled=road is not None))
        parts.update(world.posts())
        for name, (vertices, faces) in parts.items():
            meshes.add_mesh_geom(spec, spec.worldbody, name, vertices, faces,
                                 MATERIALS.get(name, name.replace("road_", "")))

        # The coils are built at their rest length, from the compiled vehicle at rest.
        rest = spec.compile()
        rest_data = mujoco.MjData(rest)
        mujoco.mj_kinematics(rest, rest_data)
        self.rest_lengths_m = {}
        for s in stations:
            lower = rest_data.site_xpos[rest.site(element(s, "spring_lower")).id]
            upper = rest_data.site_xpos[rest.site(element(s, "spring_upper")).id]
            self.rest_lengths_m[s] = float(upper[2] - lower[2])
            wheel = spec.body(element(s, "wheel"))
            vertices, faces = meshes.coil(self.rest_lengths_m[s])
            seat = np.array(spec.site(element(s, "spring_lower")).pos, dtype=float)
            meshes.add_mesh_geom(spec, wheel, element(s, "spring_coil"), vertices + seat, faces, "spring_paint")
            vertices, faces = meshes.tyre_marks(world.tyre_face_y_m)
            meshes.add_mesh_geom(spec, wheel, element(s, "tyre_marks"), vertices, faces, "tyre_mark")
        self.bodies = [bus.BODY] + [element(s, "wheel") for s in stations]
        self.merged_into = _merge_static_parts(spec, rest, self.bodies) if world.merge_static else {}
        self.model = spec.compile()
        self.animator = Animator(self)


def _merge_static_parts(spec, model, body_names) -> dict:
    """Each body's box and cylinder geoms of one look become one mesh geom (their originals hidden).

    llvmpipe spends time per geom and per pass whatever the geom's size: the 4 struts' mounts and rods,
    the window bands, the skirts and each wheel's axle pieces drawn as one geom per material.
    Returns {original geom name: the merged geom's name}.
    """
    merged_into = {}
    primitive = (int(mujoco.mjtGeom.mjGEOM_BOX), int(mujoco.mjtGeom.mjGEOM_CYLINDER))
    for body_name in body_names:
        body_id = model.body(body_name).id
        groups: dict[tuple, list[int]] = {}
        for k in np.where(model.geom_bodyid == body_id)[0]:
            hidden = model.geom_group[k] == meshes.HIDDEN_GROUP
            if int(model.geom_type[k]) not in primitive or hidden or model.geom_matid[k] < 0:
                continue
            m = model.geom_matid[k]
            look = (tuple(model.mat_rgba[m]), float(model.mat_specular[m]), float(model.mat_shininess[m]),
                    float(model.mat_reflectance[m]), float(model.mat_emission[m]), tuple(model.geom_rgba[k]))
            groups.setdefault(look, []).append(int(k))
        for ids in groups.values():
            if len(ids) < 2:
                continue
            for k in ids:
                spec.geom(model.geom(k).name).group = meshes.HIDDEN_GROUP
            vertices, faces = meshes.merge([meshes.primitive(model, k) for k in ids])
            name = f"merged_{model.geom(ids[0]).name}"
            meshes.add_mesh_geom(spec, spec.body(body_name), name, vertices, faces,
                                 model.mat(model.geom_matid[ids[0]]).name)
            merged_into.update({model.geom(k).name: name for k in ids})
    return merged_into


def _mirror_y(element_spec) -> None:
    pos = list(element_spec.pos)
    element_spec.pos = [pos[0], -pos[1], pos[2]]
    fromto = getattr(element_spec, "fromto", None)
    if fromto is not None and not math.isnan(fromto[0]):
        f = list(fromto)
        element_spec.fromto = [f[0], -f[1], f[2], f[3], -f[4], f[5]]


def trim(spec) -> dict:
    """Drawing only: windscreen, rear window, doors (right side), a white waist band and bumpers.

    On the body's box (``models.bus.BOX_SIZE_M``, centred where its ``body_shell`` is), in the body's frame
    (origin at the centre of mass); x, y, z in m. Returns {mesh name: (shape, material)}.
    """
    length, width, _ = bus.BOX_SIZE_M
    body_z_m = float(spec.body(bus.BODY).pos[2])  # the centre of mass above the road
    x0, y0 = (float(v) for v in spec.geom("body_shell").pos[:2])  # the box's centre in the body's frame
    front, rear, side = x0 + length / 2, x0 - length / 2, width / 2
    z = lambda world: world - body_z_m  # noqa: E731
    e = 0.006
    box = meshes.box
    glass = [box((front, y0 - side + 0.12, z(1.55)), (front + e, y0 + side - 0.12, z(3.15))),
             box((rear - e, y0 - side + 0.2, z(2.3)), (rear, y0 + side - 0.2, z(3.1)))]
    for door_x in (front - 1.45, x0):  # front door and middle door on the kerb side (right, -y)
        glass.append(box((door_x - 0.6, y0 - side - e, z(0.45)), (door_x + 0.6, y0 - side, z(3.05))))
    white = [box((rear + 0.1, y0 + sign * side - (e if sign < 0 else 0), z(1.95)),
                 (front - 0.1, y0 + sign * side + (e if sign > 0 else 0), z(2.08))) for sign in (1, -1)]
    dark = [box((front, y0 - side, z(0.35)), (front + 2 * e, y0 + side, z(0.65))),
            box((rear - 2 * e, y0 - side, z(0.35)), (rear, y0 + side, z(0.65)))]
    return {"trim_glass": (meshes.merge(glass), "glass"), "trim_white": (meshes.merge(white), "trim_white"),
            "trim_dark": (meshes.merge(dark), "trim_dark")}


class Animator:
    """Moves the added geoms of a ``Scene`` in an ``MjvScene`` for one frame."""

    def __init__(self, scene: Scene):
        model, world, stations = scene.model, scene.world, scene.vehicle.station_names
        self.speed_m_s = scene.speed_m_s
        periods = world.scroll_periods()
        self._scrolling = {}
        for k in range(model.ngeom):
            name = model.geom(k).name
            if name.startswith("road_") and not name.endswith(meshes.ROAD_SURFACE_GEOM):
                self._scrolling[k] = None  # the road: built as long as the drive
            elif name in periods:
                self._scrolling[k] = periods[name]
        casters = list(world.shadow_geoms) + [element(s, g) for s in stations for g in world.shadow_station_geoms]
        if scene.speed_m_s is None:  # the rig: the plates move with the road
            casters += [element(s, meshes.ROAD_SURFACE_GEOM) for s in stations]
        self.casts = np.zeros(model.ngeom, bool)
        if world.shadow_from_bodies:
            for name in scene.bodies:
                self.casts[model.geom_bodyid == model.body(name).id] = True
        for name in casters:
            name = scene.merged_into.get(name, name)
            if meshes.has_geom(model, name):
                self.casts[model.geom(name).id] = True
        self._coils = {}
        self._marks = {}
        for s in stations:
            self._coils[model.geom(element(s, "spring_coil")).id] = (
                model.site(element(s, "spring_lower")).id, model.site(element(s, "spring_upper")).id,
                scene.rest_lengths_m[s])
            self._marks[model.geom(element(s, "tyre_marks")).id] = model.body(element(s, "wheel")).id

    def animate(self, scene: mujoco.MjvScene, data: mujoco.MjData, driven_m: float) -> None:
        """Scrolls the world by ``driven_m``, turns the tyre marks, stretches each coil between its seats."""
        for k in range(scene.ngeom):
            geom = scene.geoms[k]
            if geom.objtype != mujoco.mjtObj.mjOBJ_GEOM:
                continue
            geom.castshadow = int(self.casts[geom.objid])
            if geom.objid in self._scrolling:
                if self.speed_m_s is not None:
                    period = self._scrolling[geom.objid]
                    geom.pos[0] -= driven_m if period is None else math.fmod(driven_m, period)
            elif geom.objid in self._coils:
                lower_id, upper_id, rest = self._coils[geom.objid]
                lower, upper = data.site_xpos[lower_id], data.site_xpos[upper_id]
                # The coil's axis goes from its lower seat to its upper one: a shear and a stretch.
                axis = (upper - lower) / rest
                linear = np.array([[1.0, 0.0, axis[0]], [0.0, 1.0, axis[1]], [0.0, 0.0, axis[2]]])
                meshes.transform(geom, linear, lower)
            elif geom.objid in self._marks:
                a = -driven_m / meshes.TYRE_RADIUS_M  # rolling forward: clockwise seen from -y
                meshes.transform(geom, meshes.about_y(a), data.xpos[self._marks[geom.objid]])
