"""The shapes a render model adds to a vehicle's spec: boxes, blocks, a coil, tyre marks, cylinders.

Everything added is a mesh geom (group 1, no mass, no contact) built once; a frame only moves,
turns or stretches those geoms in the ``MjvScene`` (``transform``). On a CPU renderer (Mesa
llvmpipe) each geom drawn costs tens of microseconds per pass whatever its size, so a road of 60
boxes is one mesh per colour, not 60 geoms. A shape is a (vertices, faces) pair of arrays, m.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

ROAD_SURFACE_GEOM = "road_surface"  # a station's plate under the tyre: the scrolling road replaces it
TYRE_RADIUS_M = 0.5  # tyre_geom of models/quarter_bus.xml
HIDDEN_GROUP = 3  # geom group left out of the render (mjvOption.geomgroup)

COLOURS = {  # material name -> rgba
    "slab_light": (0.34, 0.34, 0.36, 1), "slab_dark": (0.27, 0.27, 0.29, 1),
    "bump_yellow": (0.95, 0.75, 0.1, 1), "bump_black": (0.12, 0.12, 0.12, 1),
    "ground_band": (0.33, 0.46, 0.28, 1), "post_white": (0.92, 0.92, 0.9, 1),
    "post_reflector": (0.85, 0.1, 0.05, 1), "spring_paint": (0.15, 0.65, 0.25, 1),
    "tyre_mark": (0.85, 0.85, 0.85, 1),
    "pothole_dark": (0.07, 0.06, 0.05, 1), "trim_white": (0.92, 0.92, 0.9, 1),
    "trim_dark": (0.1, 0.1, 0.11, 1), "skirt_paint": (0.55, 0.33, 0.05, 1),
}

_SPRING_TURNS = 7
_SPRING_RADIUS_M = 0.075
_SPRING_WIRE_M = 0.012
_TYRE_MARKS = 8
_TYRE_MARK_RADIUS_M = 0.41


def box(lo, hi):
    """An axis-aligned box from corner ``lo`` to corner ``hi``."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    return block(x0, x1, y0, y1, z0, (z1, z1))


def block(x0, x1, y0, y1, bottom, top):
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


def quad(x0, x1, y0, y1, z):
    """An upward-facing rectangle."""
    return np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]]), np.array([(0, 1, 2), (0, 2, 3)])


def merge(parts):
    """One shape of several."""
    vertices, faces, offset = [], [], 0
    for v, f in parts:
        vertices.append(v)
        faces.append(f + offset)
        offset += len(v)
    return np.concatenate(vertices), np.concatenate(faces)


def periodic(period_m: float, half_length_m: float, make):
    """``make(x)`` for x every ``period_m`` from -``half_length_m`` to ``half_length_m`` and one more, merged."""
    return merge([make(x) for x in np.arange(-half_length_m, half_length_m + period_m, period_m)])


def coil(length_m: float):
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


def tyre_marks(face_y_m: float):
    """Marks on the tyre's face at y = ``face_y_m`` in the wheel's frame."""
    parts = []
    for k in range(_TYRE_MARKS):
        a = 2 * math.pi * k / _TYRE_MARKS
        v, f = box((-0.05, -0.004, -0.014), (0.05, 0.004, 0.014))
        parts.append((v @ about_y(a).T + [_TYRE_MARK_RADIUS_M * math.cos(a), face_y_m,
                                          _TYRE_MARK_RADIUS_M * math.sin(a)], f))
    return merge(parts)


def about_y(angle_rad: float) -> np.ndarray:
    """The rotation matrix of a wheel turning by ``angle_rad`` (x towards z)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]])


def cylinder(radius: float, half_length: float, sides: int = 16):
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


def primitive(model, geom_id: int):
    """A box or cylinder geom of ``model`` as a mesh in its body's frame."""
    size = model.geom_size[geom_id]
    kind = int(model.geom_type[geom_id])
    if kind == int(mujoco.mjtGeom.mjGEOM_BOX):
        vertices, faces = box(-size, size)
    elif kind == int(mujoco.mjtGeom.mjGEOM_CYLINDER):
        vertices, faces = cylinder(size[0], size[1])
    else:
        raise ValueError(f"geom {model.geom(geom_id).name}: only boxes and cylinders are merged")
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, model.geom_quat[geom_id])
    return vertices @ rotation.reshape(3, 3).T + model.geom_pos[geom_id], faces


def add_mesh_geom(spec, body, name, vertices, faces, material) -> None:
    """Adds the shape as mesh ``name`` and a drawn-only geom of it on ``body``."""
    spec.add_mesh(name=name, uservert=np.asarray(vertices, float).ravel().tolist(),
                  userface=np.asarray(faces, int).ravel().tolist(),
                  inertia=mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL)
    body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name, material=material,
                  contype=0, conaffinity=0, group=1, density=0)


def has_geom(model, name: str) -> bool:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name) >= 0


def transform(geom, linear: np.ndarray, about: np.ndarray) -> None:
    """Applies the world-frame map x -> about + linear (x - about) to a scene geom."""
    pos = np.array(geom.pos, dtype=float)
    geom.pos[:] = about + linear @ (pos - about)
    geom.mat[:] = linear @ np.array(geom.mat, dtype=float).reshape(3, 3)
