"""How the world around a vehicle is drawn: the road's look, the ground, the posts, what casts shadows.

Two worlds, as data for the one scene builder (``render.scene``): the quarter bus's (its strut in
front of the tyre, a 2.8 m road on the floor of models/scene.xml) and the half and full bus's (a
4.4 m lane, ground of its own, struts drawn outboard, models/bus_scene.xml's cameras framed for
16:9). They differ only in numbers and in which of the scene's steps they take, so a picture of
either is what it was when each had a scene module of its own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from render import meshes


@dataclass(frozen=True)
class World:
    """The drawing of a vehicle's world (lengths in m).

    Attributes:
        road_half_width_m: the road's (or lane's) half width.
        road_range_m: the road is built this far behind the start and ahead of the end.
        road_sample_m: profile resolution where the road is not flat.
        level_behind: a track is level behind the front wheels at t = 0 (else its profile W(s / v) there).
        rough_fraction: a road that changes along more than this fraction of its length is drawn in the
            slabs' colours, its shape shown by the light (None: never).
        pothole_colour: a dip below the level is dark, not striped.
        ground_half_length_m, ground_y_m: the ground tiles' extent (``tiled_ground``), or None: bands on the floor.
        band_period_m: the ground's light and dark bands, each half of it.
        post_period_m, post_y_m, post_half_m, post_top_m, reflector_half_m, reflector_top_m: the posts.
        posts_half_length_m: the posts (and the floor's bands) are built from -this to +this.
        tyre_face_y_m: where the tyre marks are, in the wheel's frame.
        shadow_from_bodies: every geom of the body and the wheels casts a shadow (else only ``shadow_geoms``
            and each station's ``shadow_station_geoms``).
        outboard_struts: the struts are drawn outboard of the tyres (mirrored in y).
        trim: the body gets windows, doors, a waist band and bumpers (``render.scene.trim``).
        merge_static: each body's boxes and cylinders of one look are drawn as one mesh.
        cylinder_stacks: MuJoCo's numstacks (None: the model's).
        framed_aspect: the cameras' framing; a narrower frame widens the field of view (None: never).
    """

    road_half_width_m: float
    road_range_m: tuple[float, float]
    road_sample_m: float
    level_behind: bool
    rough_fraction: float | None
    pothole_colour: bool
    ground_half_length_m: float | None
    ground_y_m: tuple[float, float]
    band_period_m: float
    post_period_m: float
    post_y_m: float
    post_half_m: float
    post_top_m: float
    reflector_half_m: float
    reflector_top_m: float
    posts_half_length_m: float
    tyre_face_y_m: float
    shadow_from_bodies: bool
    shadow_geoms: tuple[str, ...]
    shadow_station_geoms: tuple[str, ...]
    outboard_struts: bool
    trim: bool
    merge_static: bool
    cylinder_stacks: int | None
    framed_aspect: float | None

    def ground(self, travelled: bool) -> dict:
        """{mesh name: shape} of the ground; ``travelled``: a road runs through it."""
        if self.ground_half_length_m is None:
            return {"ground_bands": banded_floor(self)}
        return tiled_ground(self, self.road_half_width_m if travelled else None)

    def posts(self) -> dict:
        """{mesh name: shape} of the posts beside the road and their reflectors."""
        y, half, r = self.post_y_m, self.post_half_m, self.reflector_half_m
        return {"posts": meshes.periodic(self.post_period_m, self.posts_half_length_m, lambda x: meshes.box(
                    (x - half, y - half, -0.3), (x + half, y + half, self.post_top_m))),
                "post_reflectors": meshes.periodic(self.post_period_m, self.posts_half_length_m, lambda x: meshes.box(
                    (x - r, y - r, self.post_top_m), (x + r, y + r, self.reflector_top_m)))}

    def scroll_periods(self) -> dict:
        """{mesh name: period after which it repeats, m} of what scrolls and is not the road."""
        ground = ("ground_bands",) if self.ground_half_length_m is None else ("ground_light", "ground_dark")
        return {**{name: self.band_period_m for name in ground},
                "posts": self.post_period_m, "post_reflectors": self.post_period_m}


MATERIALS = {"ground_bands": "ground_band", "ground_light": "ground", "ground_dark": "ground_band",
             "posts": "post_white", "post_reflectors": "post_reflector"}  # mesh -> material; roads: their colour
_FLOOR_Z_M = -0.3  # the floor of models/scene.xml and models/bus_scene.xml
_BAND_Z_M = -0.299  # bands laid on that floor


def banded_floor(world: World):
    """Dark bands laid on the floor, half of every ``band_period_m``."""
    return meshes.periodic(world.band_period_m, world.posts_half_length_m, lambda x: meshes.box(
        (x, world.ground_y_m[0], _BAND_Z_M - 0.001), (x + 0.5 * world.band_period_m, world.ground_y_m[1], _BAND_Z_M)))


def tiled_ground(world: World, road_half_width_m: float | None) -> dict:
    """The ground in light and dark bands, each pixel drawn once: no floor under it, no ground under the road.

    (The floor plane with bands laid on it drew the banded half of the ground twice in every pass.)
    """
    y0, y1 = world.ground_y_m
    ys = [(y0, y1)] if road_half_width_m is None else [(y0, -road_half_width_m), (road_half_width_m, y1)]
    starts = np.arange(-world.ground_half_length_m, world.ground_half_length_m, world.band_period_m)
    half = world.band_period_m / 2
    return {name: meshes.merge([meshes.quad(x + offset, x + offset + half, a, b, _FLOOR_Z_M)
                                for x in starts for a, b in ys])
            for name, offset in (("ground_light", 0.0), ("ground_dark", half))}


QUARTER_BUS_WORLD = World(
    road_half_width_m=1.4, road_range_m=(-20.0, 30.0), road_sample_m=0.15, level_behind=False,
    rough_fraction=None, pothole_colour=False, ground_half_length_m=None, ground_y_m=(-4.0, 30.0),
    band_period_m=2.0, post_period_m=5.0, post_y_m=1.9, post_half_m=0.05, post_top_m=0.56,
    reflector_half_m=0.052, reflector_top_m=0.68, posts_half_length_m=20.0, tyre_face_y_m=-0.166,
    shadow_from_bodies=True, shadow_geoms=("posts", "post_reflectors"), shadow_station_geoms=(),
    outboard_struts=False, trim=False, merge_static=False, cylinder_stacks=None, framed_aspect=None)

LANE_HALF_WIDTH_M = 2.2  # a 3.5 m lane and its shoulders: the 2.55 m bus and a margin
BUS_WORLD = World(
    road_half_width_m=LANE_HALF_WIDTH_M, road_range_m=(-30.0, 40.0), road_sample_m=0.1, level_behind=True,
    rough_fraction=0.3, pothole_colour=True, ground_half_length_m=84.0,  # the floor's 80 m, and a period to scroll
    ground_y_m=(-80.0, 30.0), band_period_m=4.0, post_period_m=8.0,
    post_y_m=-(LANE_HALF_WIDTH_M + 0.8),  # on the far side of the lane from the cameras
    post_half_m=0.06, post_top_m=0.8, reflector_half_m=0.062, reflector_top_m=0.95, posts_half_length_m=40.0,
    tyre_face_y_m=0.166,  # outboard face (outboard is +y in every corner's wheel frame)
    # Every caster is drawn once more, into the shadow map: only the shapes whose shadows show cast.
    # A strut's or a coil's shadow would be a texel or two of the map, and falls in the body's anyway.
    shadow_from_bodies=False, shadow_geoms=("body_shell", "body_skirt_0", "body_skirt_1", "body_skirt_2", "posts"),
    shadow_station_geoms=("tyre_geom",), outboard_struts=True, trim=True, merge_static=True,
    # MuJoCo draws a cylinder in numstacks bands along its axis (16 by default) and its caps in as many
    # rings: vertex work in every pass with no change to the picture (there is no sphere in the scene).
    cylinder_stacks=2, framed_aspect=16 / 9)
