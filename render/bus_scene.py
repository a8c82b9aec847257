"""The render model of the half and the full bus: models/bus.py's bus plus a two-track road and the world.

As for the quarter bus (render/scene.py), the bus stays put and the world
scrolls past it. A road is drawn when it is a travelled road: each corner's
road is its track's road, the rear wheels meeting it wheelbase / speed later
(``sim.roads.tracks.track_road``). The profile of a track at distance s ahead
of the front axle at t = 0 is then W_front(s / v), so the road under every
wheel, scrolled by v t, is exactly the W_c of the trace. The two tracks are
drawn as strips of their own: where the left and the right track differ (a
pothole, a kerb) each track's own profile is drawn from just inboard of its
wheels to the road's edge and the middle takes the flatter of the two, so that
a pothole under the left wheels is a hole in the road, with walls, seen beside
the bus. Stripes mark where a profile changes (a pothole is dark); a road that
changes along most of its length (a measured one) keeps the slabs' colours,
its shape shown by the light. A road that is not
travelled (the in-phase four-post rig) is drawn as the wheel stations' own
road plates, each moving with its W_c, on ground that does not move.

The struts are drawn outboard of the tyres (the quarter bus's scene draws its
strut in front of the tyre for the same reason): inboard, every spring and
damper would hide behind a tyre and the body. Drawing only: the suspension
acts at the corner in the physics, whichever side of the tyre it is drawn on.
The cameras and the sun are models/bus_scene.xml's (framed for the render: on
the left, the side of the left track, where the pothole is).

Everything added is one mesh geom per colour or per part (see render/scene.py
for why: llvmpipe spends time per geom per pass).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from models import bus
from render.scene import (HIDDEN_GROUP, ROAD_SURFACE_GEOM, TYRE_RADIUS_M, _box, _tyre_marks, _block, _coil, _has_geom,
                          _merge, _transform, _add_mesh_geom, _COLOURS)

LANE_HALF_WIDTH_M = 2.2  # a 3.5 m lane and its shoulders: the 2.55 m bus and a margin
TRACK_INNER_M = 0.4  # a track's own strip, where the tracks differ: from this far inboard of its wheels
# to the road's edge (a pothole at the edge of the road, seen beside the bus, not only under it)
_ROAD_BOTTOM_M = -0.35
_ROAD_SAMPLE_M = 0.1
_SLAB_M = 3.0
_STRIPE_M = 0.45
_GROUND_Z_M = -0.3  # the floor of models/bus_scene.xml, which the ground's two meshes replace
_BAND_PERIOD_M = 4.0  # a dark band 2 m wide every 4 m
_BAND_HALF_LENGTH_M = 40.0
_GROUND_HALF_LENGTH_M = 84.0  # as far as the floor reaches (80 m), and a period more to scroll
_GROUND_Y_M = (-80.0, 30.0)
_POST_PERIOD_M = 8.0
_POST_Y_M = -(LANE_HALF_WIDTH_M + 0.8)  # on the far side of the lane from the cameras
_TYRE_FACE_Y_M = 0.166  # outboard face, in the wheel's frame (outboard is +y for every corner)
_LEVEL_M = 1e-9
_CYLINDER_STACKS = 2
_ROUGH_FRACTION = 0.3

# Parts of a wheel station's strut, drawn outboard: mirrored y in their frame.
_WHEEL_STRUT_GEOMS = ("axle_stub", "axle_beam", "damper_tube")
_WHEEL_STRUT_SITES = ("spring_lower", "damper_lower")
_BODY_STRUT_GEOMS = ("strut_mount", "damper_rod")
_BODY_STRUT_SITES = ("spring_upper", "damper_upper")

_BUS_COLOURS = {**_COLOURS, "pothole_dark": (0.07, 0.06, 0.05, 1), "trim_white": (0.92, 0.92, 0.9, 1),
                "trim_dark": (0.1, 0.1, 0.11, 1), "skirt_paint": (0.55, 0.33, 0.05, 1)}

SHADOW_CASTERS = ("body_shell", "body_skirt_0", "body_skirt_1", "body_skirt_2", "posts")
_SCROLLING_PERIOD = {"ground_light": _BAND_PERIOD_M, "ground_dark": _BAND_PERIOD_M, "posts": _POST_PERIOD_M,
                     "post_reflectors": _POST_PERIOD_M}


def travelled_road(road, corners, geometry):
    """The road's speed and its tracks' front-wheel roads, or None when it is not a travelled road.

    A travelled road: the front corners carry each track's road and every rear
    corner that same road ``wheelbase / speed`` later (``sim.roads.tracks.DelayedRoad``).

    Args:
        road: a ``sim.roads.tracks.VehicleRoad``.
        corners: the vehicle's corners, in order.
        geometry: {c: (x, y)} of each wheel, m (``models.bus.corner_geometry_m``).

    Returns:
        (speed m/s, {track: Road}) or None.
    """
    from sim.roads.tracks import FRONT_CORNERS, TRACK_OF_CORNER, DelayedRoad

    fronts = {TRACK_OF_CORNER[c]: road.corner(c) for c in corners if c in FRONT_CORNERS}
    speeds = []
    for c in corners:
        if c in FRONT_CORNERS:
            continue
        rear = road.corner(c)
        front = fronts.get(TRACK_OF_CORNER[c])
        if not isinstance(rear, DelayedRoad) or front is None or rear.road is not front:
            return None
        front_x = max(x for k, (x, _) in geometry.items() if k in FRONT_CORNERS)
        speeds.append((front_x - geometry[c][0]) / rear.delay_s)
    if not speeds or max(speeds) - min(speeds) > 1e-9 * max(speeds):
        return None
    return speeds[0], fronts


def _profile(track_road, s: np.ndarray, speed_m_s: float) -> np.ndarray:
    """Height of a track at distance ``s`` ahead of the front axle at t = 0: level behind it."""
    heights = np.asarray(track_road.height(np.maximum(s, 0.0) / speed_m_s), dtype=float)
    return np.where(s > 0.0, np.broadcast_to(heights, s.shape), 0.0)


def _strips(tracks: dict, half_track_m: float) -> list:
    """(y0, y1, profile name) across the road, right to left; profile 'base' is the flatter track."""
    if len(tracks) == 1 or "right" not in tracks:
        return [(-LANE_HALF_WIDTH_M, LANE_HALF_WIDTH_M, "left")]
    inner = half_track_m - TRACK_INNER_M
    return [(-LANE_HALF_WIDTH_M, -inner, "right"), (-inner, inner, "base"), (inner, LANE_HALF_WIDTH_M, "left")]


def _road_parts(tracks: dict, speed_m_s: float, front_x_m: float, half_track_m: float, length_m: float) -> dict:
    """The road's blocks by colour, in world x at t = 0 (the front axle at ``front_x_m``)."""
    s = np.arange(-30.0, length_m + 40.0, _ROAD_SAMPLE_M)
    heights = {name: _profile(road, s, speed_m_s) for name, road in tracks.items()}
    if len(heights) == 2 and np.max(np.abs(heights["left"] - heights["right"])) <= _LEVEL_M:
        heights = {"left": heights["left"]}  # one road across the width
    changing = np.zeros(len(s) - 1, bool)
    for h in heights.values():
        changing |= np.abs(np.diff(h)) > _LEVEL_M
    # A road that changes along most of its length (a measured profile) is a rough road, not a road
    # with a few features: it is drawn in the slabs' colours, its shape shown by the light alone.
    rough_road = changing.mean() > _ROUGH_FRACTION
    if len(heights) == 2:
        left, right = heights["left"], heights["right"]
        # Between the tracks: the flatter of the two (a pothole or kerb stays in its own track).
        flatter = np.where(np.abs(left) <= np.abs(right), left, right)
        heights["base"] = 0.5 * (left + right) if rough_road else flatter
    strips = _strips(heights, half_track_m)
    # Keep the slab joints and every sample where some strip is not level.
    keep = np.abs(np.remainder(s + 1e-9, _SLAB_M)) < _ROAD_SAMPLE_M / 2
    keep[[0, -1]] = True
    keep[:-1] |= changing
    keep[1:] |= changing
    s = s[keep]
    heights = {name: h[keep] for name, h in heights.items()}
    parts: dict[str, list] = {}
    for y0, y1, name in strips:
        h = heights[name]
        for i in range(len(s) - 1):
            middle = 0.5 * (s[i] + s[i + 1])
            if abs(h[i + 1] - h[i]) > _LEVEL_M and not rough_road:
                if min(h[i], h[i + 1]) < -_LEVEL_M and max(h[i], h[i + 1]) <= _LEVEL_M:
                    colour = "pothole_dark"
                else:
                    colour = ("bump_yellow", "bump_black")[int(math.floor(middle / _STRIPE_M)) % 2]
            else:
                colour = ("slab_light", "slab_dark")[int(math.floor(middle / _SLAB_M)) % 2]
            parts.setdefault(colour, []).append(
                _block(front_x_m + s[i], front_x_m + s[i + 1], y0, y1, _ROAD_BOTTOM_M, (h[i], h[i + 1])))
    return {f"road_{name}": _merge(p) for name, p in parts.items()}


def _quad(x0, x1, y0, y1, z):
    """An upward-facing rectangle."""
    return np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]]), np.array([(0, 1, 2), (0, 2, 3)])


def _ground(road_half_width_m: float | None) -> dict:
    """The ground in light and dark bands, each pixel drawn once: no floor under it, no ground under the road.

    (The floor plane with bands laid on it drew the banded half of the ground twice in every pass.)
    """
    ys = [_GROUND_Y_M] if road_half_width_m is None else [(_GROUND_Y_M[0], -road_half_width_m),
                                                           (road_half_width_m, _GROUND_Y_M[1])]
    starts = np.arange(-_GROUND_HALF_LENGTH_M, _GROUND_HALF_LENGTH_M, _BAND_PERIOD_M)
    half = _BAND_PERIOD_M / 2
    return {name: _merge([_quad(x + offset, x + offset + half, y0, y1, _GROUND_Z_M) for x in starts for y0, y1 in ys])
            for name, offset in (("ground_light", 0.0), ("ground_dark", half))}


def _periodic(period: float, make) -> tuple:
    return _merge([make(x) for x in np.arange(-_BAND_HALF_LENGTH_M, _BAND_HALF_LENGTH_M + period, period)])


def _cylinder(radius: float, half_length: float, sides: int = 16):
    """A closed cylinder along z, centred at 0: shared side vertices (smooth), caps of their own."""
    a = 2 * math.pi * np.arange(sides) / sides
    ring = np.column_stack([radius * np.cos(a), radius * np.sin(a)])
    low = np.column_stack([ring, np.full(sides, -half_length)])
    high = np.column_stack([ring, np.full(sides, half_length)])
    vertices = [low, high, low, high, [[0, 0, -half_length], [0, 0, half_length]]]
    faces = []
    for i in range(sides):
        j = (i + 1) % sides
        faces += [(i, j, sides + j), (i, sides + j, sides + i)]  # side, outward
        faces += [(4 * sides, 2 * sides + j, 2 * sides + i),  # bottom cap, facing -z
                  (4 * sides + 1, 3 * sides + i, 3 * sides + j)]  # top cap, facing +z
    return np.concatenate(vertices), np.array(faces)


def _primitive(model, geom_id: int):
    """A box or cylinder geom of ``model`` as a mesh in its body's frame."""
    size = model.geom_size[geom_id]
    kind = int(model.geom_type[geom_id])
    if kind == int(mujoco.mjtGeom.mjGEOM_BOX):
        vertices, faces = _box(-size, size)
    elif kind == int(mujoco.mjtGeom.mjGEOM_CYLINDER):
        vertices, faces = _cylinder(size[0], size[1])
    else:
        raise ValueError(f"geom {model.geom(geom_id).name}: only boxes and cylinders are merged")
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, model.geom_quat[geom_id])
    return vertices @ rotation.reshape(3, 3).T + model.geom_pos[geom_id], faces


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
            hidden = model.geom_group[k] == HIDDEN_GROUP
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
                spec.geom(model.geom(k).name).group = HIDDEN_GROUP
            vertices, faces = _merge([_primitive(model, k) for k in ids])
            name = f"merged_{model.geom(ids[0]).name}"
            _add_mesh_geom(spec, spec.body(body_name), name, vertices, faces, model.mat(model.geom_matid[ids[0]]).name)
            merged_into.update({model.geom(k).name: name for k in ids})
    return merged_into


def _mirror_y(element) -> None:
    pos = list(element.pos)
    element.pos = [pos[0], -pos[1], pos[2]]
    fromto = getattr(element, "fromto", None)
    if fromto is not None and not math.isnan(fromto[0]):
        f = list(fromto)
        element.fromto = [f[0], -f[1], f[2], f[3], -f[4], f[5]]


def _trim(params, body_z_m: float) -> dict:
    """Drawing only: windscreen, rear window, doors (right side), a white waist band and bumpers.

    In the body's frame (origin at the centre of mass, ``body_z_m`` above the road); x, y, z in m.
    """
    length, width, _ = bus.BOX_SIZE_M
    x0, y0 = -params.cg_x_m, -params.cg_y_m  # the box's centre in the body's frame
    front, rear, side = x0 + length / 2, x0 - length / 2, width / 2
    z = lambda world: world - body_z_m
    e = 0.006
    glass = [_box((front, y0 - side + 0.12, z(1.55)), (front + e, y0 + side - 0.12, z(3.15))),
             _box((rear - e, y0 - side + 0.2, z(2.3)), (rear, y0 + side - 0.2, z(3.1)))]
    for door_x in (front - 1.45, x0):  # front door and middle door on the kerb side (right, -y)
        glass.append(_box((door_x - 0.6, y0 - side - e, z(0.45)), (door_x + 0.6, y0 - side, z(3.05))))
    white = [_box((rear + 0.1, y0 + sign * side - (e if sign < 0 else 0), z(1.95)),
                  (front - 0.1, y0 + sign * side + (e if sign > 0 else 0), z(2.08))) for sign in (1, -1)]
    dark = [_box((front, y0 - side, z(0.35)), (front + 2 * e, y0 + side, z(0.65))),
            _box((rear - 2 * e, y0 - side, z(0.35)), (rear, y0 + side, z(0.65)))]
    return {"trim_glass": (_merge(glass), "glass"), "trim_white": (_merge(white), "trim_white"),
            "trim_dark": (_merge(dark), "trim_dark")}


class BusScene:
    """A compiled render model of a half or full bus, and what a frame needs to move in it.

    Args:
        params: the bus (``models.bus.BusParameters``).
        width, height: the largest frame drawn, pixels.
        road: the episode's ``sim.roads.tracks.VehicleRoad``.
        duration_s: length of the episode, s (the road is built as far as the bus drives in it).

    Attributes:
        model: the compiled render model (its physics is never stepped).
        speed_m_s: the road's speed; None when the road is drawn as road plates (the rig).
    """

    def __init__(self, params, width: int, height: int, road, duration_s: float):
        self.params = params
        self.corners = bus.CORNERS[params.vehicle]
        geometry = bus.corner_geometry_m(params)
        travelled = travelled_road(road, self.corners, geometry)
        self.speed_m_s = None if travelled is None else travelled[0]
        spec = bus.build_spec(params, timestep_s=0.001)
        spec.visual.global_.offwidth = max(width, spec.visual.global_.offwidth)
        spec.visual.global_.offheight = max(height, spec.visual.global_.offheight)
        # MuJoCo draws a cylinder in numstacks bands along its axis (16 by default) and its caps in as
        # many rings: for the tyres, hubs and damper tubes that is vertex work in every pass with no
        # change to the picture (2 draws the same pixels; there is no sphere in the scene).
        spec.visual.quality.numstacks = _CYLINDER_STACKS
        for name, rgba in _BUS_COLOURS.items():
            spec.add_material(name=name, rgba=rgba)
        for geom in spec.geoms:
            if geom.name.startswith("body_skirt"):
                geom.material = "skirt_paint"
        body = spec.body(bus.BODY)
        for name, ((vertices, faces), material) in _trim(params, float(body.pos[2])).items():
            _add_mesh_geom(spec, body, name, vertices, faces, material)
        for c in self.corners:
            for name in _WHEEL_STRUT_GEOMS + _BODY_STRUT_GEOMS:
                _mirror_y(spec.geom(bus.corner_name(c, name)))
            for name in _WHEEL_STRUT_SITES + _BODY_STRUT_SITES:
                _mirror_y(spec.site(bus.corner_name(c, name)))

        meshes = {}
        if travelled is not None:
            for c in self.corners:
                spec.geom(bus.corner_name(c, ROAD_SURFACE_GEOM)).group = HIDDEN_GROUP
            front_x = max(x for x, _ in geometry.values())
            half_track = params.track_m / 2 if params.vehicle == "full_bus" else 0.0
            meshes.update(_road_parts(travelled[1], self.speed_m_s, front_x, half_track,
                                      self.speed_m_s * duration_s))
        spec.geom("floor").group = HIDDEN_GROUP
        meshes.update(_ground(None if travelled is None else LANE_HALF_WIDTH_M))
        meshes["posts"] = _periodic(_POST_PERIOD_M, lambda x: _box(
            (x - 0.06, _POST_Y_M - 0.06, -0.3), (x + 0.06, _POST_Y_M + 0.06, 0.8)))
        meshes["post_reflectors"] = _periodic(_POST_PERIOD_M, lambda x: _box(
            (x - 0.062, _POST_Y_M - 0.062, 0.8), (x + 0.062, _POST_Y_M + 0.062, 0.95)))
        material = {"ground_light": "ground", "ground_dark": "ground_band", "posts": "post_white",
                    "post_reflectors": "post_reflector"}
        for name, (vertices, faces) in meshes.items():
            _add_mesh_geom(spec, spec.worldbody, name, vertices, faces,
                           material.get(name, name.replace("road_", "")))

        # The coils are built at their rest length, from the compiled bus at rest.
        rest = spec.compile()
        rest_data = mujoco.MjData(rest)
        mujoco.mj_kinematics(rest, rest_data)
        self.rest_lengths_m = {}
        for c in self.corners:
            lower = rest_data.site_xpos[rest.site(bus.corner_name(c, "spring_lower")).id]
            upper = rest_data.site_xpos[rest.site(bus.corner_name(c, "spring_upper")).id]
            self.rest_lengths_m[c] = float(upper[2] - lower[2])
            wheel = spec.body(bus.corner_name(c, "wheel"))
            vertices, faces = _coil(self.rest_lengths_m[c])
            site = np.array(spec.site(bus.corner_name(c, "spring_lower")).pos, dtype=float)
            _add_mesh_geom(spec, wheel, bus.corner_name(c, "spring_coil"), vertices + site, faces, "spring_paint")
            vertices, faces = _tyre_marks(_TYRE_FACE_Y_M)
            _add_mesh_geom(spec, wheel, bus.corner_name(c, "tyre_marks"), vertices, faces, "tyre_mark")
        bodies = [bus.BODY] + [bus.corner_name(c, "wheel") for c in self.corners]
        self.merged_into = _merge_static_parts(spec, rest, bodies)
        self.model = spec.compile()
        self.animator = BusAnimator(self)


class BusAnimator:
    """Moves the added geoms of a ``BusScene`` in an ``MjvScene`` for one frame."""

    def __init__(self, scene: BusScene):
        model = scene.model
        self.speed_m_s = scene.speed_m_s
        self._scrolling = {}
        for k in range(model.ngeom):
            name = model.geom(k).name
            if name.startswith("road_") and not name.endswith(ROAD_SURFACE_GEOM):
                self._scrolling[k] = None
            elif name in _SCROLLING_PERIOD:
                self._scrolling[k] = _SCROLLING_PERIOD[name]
        # Every caster is drawn once more, into the shadow map: only the shapes whose shadows show cast
        # (the body, the tyres, the posts; the rig's plates). A strut's or a coil's shadow would be a texel
        # or two of the map, and falls in the body's shadow anyway.
        casters = list(SHADOW_CASTERS) + [bus.corner_name(c, "tyre_geom") for c in scene.corners]
        if scene.speed_m_s is None:  # the rig: the plates move with the road
            casters += [bus.corner_name(c, ROAD_SURFACE_GEOM) for c in scene.corners]
        self.casts = np.zeros(model.ngeom, bool)
        for name in casters:
            name = scene.merged_into.get(name, name)
            if _has_geom(model, name):
                self.casts[model.geom(name).id] = True
        self._coils = {}
        self._marks = {}
        for c in scene.corners:
            self._coils[model.geom(bus.corner_name(c, "spring_coil")).id] = (
                model.site(bus.corner_name(c, "spring_lower")).id, model.site(bus.corner_name(c, "spring_upper")).id,
                scene.rest_lengths_m[c])
            self._marks[model.geom(bus.corner_name(c, "tyre_marks")).id] = model.body(bus.corner_name(c, "wheel")).id

    def animate(self, scene: mujoco.MjvScene, data: mujoco.MjData, t: float) -> None:
        """Scrolls the world for time ``t``, turns the tyre marks, stretches each coil between its seats."""
        driven = 0.0 if self.speed_m_s is None else self.speed_m_s * t
        for k in range(scene.ngeom):
            geom = scene.geoms[k]
            if geom.objtype != mujoco.mjtObj.mjOBJ_GEOM:
                continue
            geom.castshadow = int(self.casts[geom.objid])
            if geom.objid in self._scrolling:
                if self.speed_m_s is not None:
                    period = self._scrolling[geom.objid]
                    geom.pos[0] -= driven if period is None else math.fmod(driven, period)
            elif geom.objid in self._coils:
                lower_id, upper_id, rest = self._coils[geom.objid]
                lower, upper = data.site_xpos[lower_id], data.site_xpos[upper_id]
                # The coil's axis goes from its lower seat to its upper one: a shear and a stretch.
                axis = (upper - lower) / rest
                linear = np.array([[1.0, 0.0, axis[0]], [0.0, 1.0, axis[1]], [0.0, 0.0, axis[2]]])
                _transform(geom, linear, lower)
            elif geom.objid in self._marks:
                a = -driven / TYRE_RADIUS_M  # rolling forward: clockwise seen from -y
                c, s = math.cos(a), math.sin(a)
                _transform(geom, np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]]), data.xpos[self._marks[geom.objid]])
