"""The render model: the scene plus the road, ground bands, posts, spring coil and tyre marks.

The bus stays at x = 0 and the world scrolls past it at the road's speed: the
road profile ahead of the wheel is W(t + x / v), so the road under the tyre is
exactly the W of the trace. Scrolling (rather than driving the bus along a long
road) keeps the sun's shadow map small and sharp around the bus.

Everything added is a mesh geom (group 1, no mass, no contact) built once; a
frame only moves, turns or stretches those geoms in the ``MjvScene``. On a CPU
renderer (Mesa llvmpipe) each geom drawn costs tens of microseconds per pass
whatever its size, so a road of 60 boxes is one mesh per colour, not 60 geoms.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from models import quarter_bus as qb

ROAD_SURFACE_GEOM = "road_surface"  # the plate under the tyre: the scrolling road replaces it
TYRE_RADIUS_M = 0.5  # tyre_geom of quarter_bus.xml
HIDDEN_GROUP = 3  # geom group left out of the render (mjvOption.geomgroup)

_ROAD_RANGE_M = (-20.0, 30.0)  # road built this far behind the start and ahead of the end
_ROAD_SAMPLE_M = 0.15  # profile resolution where the road is not flat
_SLAB_M = 3.0  # concrete slabs in two shades: the road's own motion cue
_STRIPE_M = 0.45  # yellow/black stripes on a bump
_ROAD_HALF_WIDTH_M = 1.4
_ROAD_BOTTOM_M = -0.35  # below the floor (z = -0.3 in scene.xml)
_BAND_PERIOD_M = 2.0  # dark ground band 1 m wide every 2 m
_BAND_X_M = 20.0
_BAND_Y_M = (-4.0, 30.0)
_GROUND_Z_M = -0.299
_POST_PERIOD_M = 5.0
_POST_Y_M = 1.9
_SPRING_TURNS = 7
_SPRING_RADIUS_M = 0.075
_SPRING_WIRE_M = 0.012
_TYRE_MARKS = 8
_TYRE_MARK_RADIUS_M = 0.41
_TYRE_FACE_Y_M = -0.166

_COLOURS = {  # material name -> rgba
    "slab_light": (0.34, 0.34, 0.36, 1), "slab_dark": (0.27, 0.27, 0.29, 1),
    "bump_yellow": (0.95, 0.75, 0.1, 1), "bump_black": (0.12, 0.12, 0.12, 1),
    "ground_band": (0.33, 0.46, 0.28, 1), "post_white": (0.92, 0.92, 0.9, 1),
    "post_reflector": (0.85, 0.1, 0.05, 1), "spring_paint": (0.15, 0.65, 0.25, 1),
    "tyre_mark": (0.85, 0.85, 0.85, 1),
}
# Geoms that scroll with the road, and the period after which each repeats (None: never).
_SCROLLING = {"road_slab_light": None, "road_slab_dark": None, "road_bump_yellow": None,
              "road_bump_black": None, "ground_bands": _BAND_PERIOD_M,
              "posts": _POST_PERIOD_M, "post_reflectors": _POST_PERIOD_M}
_CASTS_SHADOW = ("posts", "post_reflectors")  # besides every geom of the bus and the wheel


def _box(lo, hi):
    """Vertices and faces of an axis-aligned box from corner ``lo`` to corner ``hi``."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    return _block(x0, x1, y0, y1, z0, (z1, z1))


def _block(x0, x1, y0, y1, bottom, top):
    """A block over [x0, x1] x [y0, y1] from z = ``bottom`` up to a top sloping from top[0] to top[1].

    Four vertices per face, so that each face is shaded flat.
    """
    corners = np.array([[x0, y0, bottom], [x1, y0, bottom], [x1, y1, bottom], [x0, y1, bottom],
                        [x0, y0, top[0]], [x1, y0, top[1]], [x1, y1, top[1]], [x0, y1, top[0]]])
    quads = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (2, 3, 7, 6), (1, 2, 6, 5), (3, 0, 4, 7)]
    vertices, faces = [], []
    for quad in quads:
        base = len(vertices)
        vertices.extend(corners[list(quad)])
        faces.extend([(base, base + 1, base + 2), (base, base + 2, base + 3)])
    return np.array(vertices), np.array(faces)


def _merge(parts):
    vertices, faces, offset = [], [], 0
    for v, f in parts:
        vertices.append(v)
        faces.append(f + offset)
        offset += len(v)
    return np.concatenate(vertices), np.concatenate(faces)


def _road_parts(road, speed_m_s: float, length_m: float) -> dict:
    """The road's blocks by colour; s is the distance along the road, W(s / v) its height."""
    s = np.arange(_ROAD_RANGE_M[0], length_m + _ROAD_RANGE_M[1], _ROAD_SAMPLE_M)
    h = np.asarray(road.height(s / speed_m_s), dtype=float)
    rough = np.abs(np.diff(h)) > 1e-9
    keep = np.abs(np.remainder(s + 1e-9, _SLAB_M)) < _ROAD_SAMPLE_M / 2
    keep[[0, -1]] = True
    keep[:-1] |= rough
    keep[1:] |= rough
    s, h = s[keep], h[keep]
    parts = {name: [] for name in ("slab_light", "slab_dark", "bump_yellow", "bump_black")}
    for i in range(len(s) - 1):
        middle = 0.5 * (s[i] + s[i + 1])
        if abs(h[i + 1] - h[i]) > 1e-9:
            name = ("bump_yellow", "bump_black")[int(math.floor(middle / _STRIPE_M)) % 2]
        else:
            name = ("slab_light", "slab_dark")[int(math.floor(middle / _SLAB_M)) % 2]
        parts[name].append(_block(s[i], s[i + 1], -_ROAD_HALF_WIDTH_M, _ROAD_HALF_WIDTH_M,
                                  _ROAD_BOTTOM_M, (h[i], h[i + 1])))
    return {f"road_{name}": _merge(p) for name, p in parts.items() if p}


def _coil(length_m: float):
    """A coil of ``_SPRING_TURNS`` from z = 0 to ``length_m``: a square tube along a helix."""
    n = _SPRING_TURNS * 12
    u = np.linspace(0.0, 1.0, n + 1)
    angle = 2 * math.pi * _SPRING_TURNS * u
    centre = np.column_stack([_SPRING_RADIUS_M * np.cos(angle), _SPRING_RADIUS_M * np.sin(angle), length_m * u])
    radial = np.column_stack([np.cos(angle), np.sin(angle), np.zeros_like(u)])
    up = np.array([0.0, 0.0, 1.0])
    r = _SPRING_WIRE_M
    ring = [centre + r * radial, centre + r * up, centre - r * radial, centre - r * up]
    vertices = np.concatenate(ring)  # vertex (k, i) at k * (n + 1) + i
    faces = []
    for k in range(4):
        a, b = k * (n + 1), ((k + 1) % 4) * (n + 1)
        for i in range(n):
            faces.extend([(a + i, b + i, b + i + 1), (a + i, b + i + 1, a + i + 1)])
    return vertices, np.array(faces)


def _tyre_marks(face_y_m: float = _TYRE_FACE_Y_M):
    """Marks on the tyre's face at y = ``face_y_m`` in the wheel's frame (the bus's face outboard, +y)."""
    parts = []
    for k in range(_TYRE_MARKS):
        a = 2 * math.pi * k / _TYRE_MARKS
        c, s = math.cos(a), math.sin(a)
        v, f = _box((-0.05, -0.004, -0.014), (0.05, 0.004, 0.014))
        rotation = np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]])
        parts.append((v @ rotation.T + [_TYRE_MARK_RADIUS_M * c, face_y_m, _TYRE_MARK_RADIUS_M * s], f))
    return _merge(parts)


def _periodic(period: float, make) -> tuple:
    return _merge([make(x) for x in np.arange(-_BAND_X_M, _BAND_X_M + period, period)])


def build_render_model(plant, width: int, height: int, road, speed_m_s: float, length_m: float):
    """Compiles the scene for drawing ``road`` driven at ``speed_m_s`` over ``length_m``.

    The physics of this copy is never stepped; the trace's W, Y1 and Y2 are set
    as its joint positions frame by frame. Returns the model and the rest length
    of the spring coil, m.
    """
    spec = qb.build_spec(plant, timestep_s=0.001)
    spec.visual.global_.offwidth = max(width, spec.visual.global_.offwidth)
    spec.visual.global_.offheight = max(height, spec.visual.global_.offheight)
    spec.geom(ROAD_SURFACE_GEOM).group = HIDDEN_GROUP
    for name, rgba in _COLOURS.items():
        spec.add_material(name=name, rgba=rgba)

    meshes = dict(_road_parts(road, speed_m_s, length_m))
    meshes["ground_bands"] = _periodic(_BAND_PERIOD_M, lambda x: _box(
        (x, _BAND_Y_M[0], _GROUND_Z_M - 0.001), (x + 0.5 * _BAND_PERIOD_M, _BAND_Y_M[1], _GROUND_Z_M)))
    meshes["posts"] = _periodic(_POST_PERIOD_M, lambda x: _box(
        (x - 0.05, _POST_Y_M - 0.05, -0.3), (x + 0.05, _POST_Y_M + 0.05, 0.56)))
    meshes["post_reflectors"] = _periodic(_POST_PERIOD_M, lambda x: _box(
        (x - 0.052, _POST_Y_M - 0.052, 0.56), (x + 0.052, _POST_Y_M + 0.052, 0.68)))
    material = {"ground_bands": "ground_band", "posts": "post_white", "post_reflectors": "post_reflector"}
    for name, (vertices, faces) in meshes.items():
        _add_mesh_geom(spec, spec.worldbody, name, vertices, faces,
                       material.get(name, name.replace("road_", "")))

    lower = np.array(spec.site("spring_lower").pos, dtype=float)
    upper = np.array(spec.site("spring_upper").pos, dtype=float)
    rest_length = float(upper[2] + spec.body("bus_body").pos[2] - lower[2] - spec.body("wheel").pos[2])
    vertices, faces = _coil(rest_length)
    _add_mesh_geom(spec, spec.body("wheel"), "spring_coil", vertices + lower, faces, "spring_paint")
    vertices, faces = _tyre_marks()
    _add_mesh_geom(spec, spec.body("wheel"), "tyre_marks", vertices, faces, "tyre_mark")
    return spec.compile(), rest_length


def _add_mesh_geom(spec, body, name, vertices, faces, material) -> None:
    spec.add_mesh(name=name, uservert=np.asarray(vertices, float).ravel().tolist(),
                  userface=np.asarray(faces, int).ravel().tolist(),
                  inertia=mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL)
    body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name, material=material,
                  contype=0, conaffinity=0, group=1, density=0)


class Animator:
    """Moves the added geoms in an ``MjvScene`` for one frame.

    Args:
        model: the render model (``build_render_model``).
        rest_length_m: the spring coil's length as built, m.
    """

    def __init__(self, model: mujoco.MjModel, rest_length_m: float):
        self.rest_length_m = rest_length_m
        ids = {model.geom(name).id: name for name in list(_SCROLLING) + ["spring_coil", "tyre_marks", "floor"]
               if _has_geom(model, name)}
        self._names = ids
        self._shadow_ids = {model.geom(n).id for n in _CASTS_SHADOW if _has_geom(model, n)}
        self._body_ids = {model.body("bus_body").id, model.body("wheel").id}
        self._lower = model.site("spring_lower").id
        self._upper = model.site("spring_upper").id
        self._wheel = model.body("wheel").id
        self._geom_body = model.geom_bodyid.copy()

    def animate(self, scene: mujoco.MjvScene, data: mujoco.MjData, driven_m: float) -> None:
        """Scrolls the road by ``driven_m``, turns the tyre marks, stretches the coil to Y1 - Y2."""
        for k in range(scene.ngeom):
            geom = scene.geoms[k]
            if geom.objtype != mujoco.mjtObj.mjOBJ_GEOM:
                continue
            # Only the bus casts shadows: every caster is drawn once more into the shadow map.
            geom.castshadow = int(self._geom_body[geom.objid] in self._body_ids or geom.objid in self._shadow_ids)
            name = self._names.get(geom.objid)
            if name is None or name == "floor":
                continue
            if name == "spring_coil":
                lower, upper = data.site_xpos[self._lower], data.site_xpos[self._upper]
                scale = np.diag([1.0, 1.0, (upper[2] - lower[2]) / self.rest_length_m])
                _transform(geom, scale, lower)
            elif name == "tyre_marks":
                a = -driven_m / TYRE_RADIUS_M  # rolling forward: clockwise seen from -y
                c, s = math.cos(a), math.sin(a)
                _transform(geom, np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]]), data.xpos[self._wheel])
            else:
                period = _SCROLLING[name]
                shift = driven_m if period is None else math.fmod(driven_m, period)
                geom.pos[0] -= shift


def _has_geom(model, name: str) -> bool:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name) >= 0


def _transform(geom, linear: np.ndarray, about: np.ndarray) -> None:
    """Applies the world-frame map x -> about + linear (x - about) to a scene geom."""
    pos = np.array(geom.pos, dtype=float)
    geom.pos[:] = about + linear @ (pos - about)
    geom.mat[:] = linear @ np.array(geom.mat, dtype=float).reshape(3, 3)
