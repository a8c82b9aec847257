"""The drawn road: each track's profile as blocks of concrete, stripes where it changes.

The vehicle stays at x = 0 and the world scrolls past it at the road's speed: the profile of a
track at distance s ahead of the front wheels at t = 0 is W_front(s / v), so the road under every
wheel, scrolled by v t, is exactly the W of the trace (a rear wheel meets it wheelbase / speed
later). Scrolling (rather than driving the vehicle along a long road) keeps the sun's shadow map
small and sharp around it.

Where a vehicle's left and right tracks differ (a pothole, a kerb) each track's own profile is
drawn from just inboard of its wheels to the road's edge and the middle takes the flatter of the
two, so that a pothole under the left wheels is a hole in the road, with walls, seen beside the
bus. Stripes mark where a profile changes (in the bus's world a pothole is dark); a road that
changes along most of its length (a measured one) may keep the slabs' colours, its shape shown by
the light (``render.worlds.World.rough_fraction``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from render import meshes

TRACK_INNER_M = 0.4  # a track's own strip, where the tracks differ: from this far inboard of its wheels
_ROAD_BOTTOM_M = -0.35  # below the floor (z = -0.3)
_SLAB_M = 3.0  # concrete slabs in two shades: the road's own motion cue
_STRIPE_M = 0.45  # yellow/black stripes where the road changes
_LEVEL_M = 1e-9


@dataclass(frozen=True)
class TravelledRoad:
    """A road driven at one speed: its tracks' roads as the front wheels meet them.

    Attributes:
        speed_m_s: the forward speed, m/s.
        tracks: {"left": Road} or {"left": Road, "right": Road} (``sim.roads.base.Road``: height(t) in m).
        front_x_m: the front wheels' x in the world at t = 0, m.
        half_track_m: half the distance between the tracks' wheels, m (0: one track).
    """

    speed_m_s: float
    tracks: dict
    front_x_m: float = 0.0
    half_track_m: float = 0.0


def profile(track_road, s: np.ndarray, speed_m_s: float, level_behind: bool) -> np.ndarray:
    """Height of a track at distance ``s`` ahead of the front wheels at t = 0, m (``level_behind``: 0 for s <= 0)."""
    if not level_behind:
        return np.asarray(track_road.height(s / speed_m_s), dtype=float)
    heights = np.asarray(track_road.height(np.maximum(s, 0.0) / speed_m_s), dtype=float)
    return np.where(s > 0.0, np.broadcast_to(heights, s.shape), 0.0)


def _strips(heights: dict, half_width_m: float, half_track_m: float) -> list:
    """(y0, y1, profile name) across the road, right to left; profile 'base' is the flatter track."""
    if len(heights) == 1 or "right" not in heights:
        return [(-half_width_m, half_width_m, "left")]
    inner = half_track_m - TRACK_INNER_M
    return [(-half_width_m, -inner, "right"), (-inner, inner, "base"), (inner, half_width_m, "left")]


def road_parts(road: TravelledRoad, length_m: float, world) -> dict:
    """{mesh name: shape} of the road's blocks by colour, in world x at t = 0, built ``length_m`` ahead.

    ``world`` (``render.worlds.World``) gives the road's width, extent, resolution and colour rules.
    """
    s = np.arange(world.road_range_m[0], length_m + world.road_range_m[1], world.road_sample_m)
    heights = {name: profile(r, s, road.speed_m_s, world.level_behind) for name, r in road.tracks.items()}
    if len(heights) == 2 and np.max(np.abs(heights["left"] - heights["right"])) <= _LEVEL_M:
        heights = {"left": heights["left"]}  # one road across the width
    changing = np.zeros(len(s) - 1, bool)
    for h in heights.values():
        changing |= np.abs(np.diff(h)) > _LEVEL_M
    rough_road = world.rough_fraction is not None and changing.mean() > world.rough_fraction
    if len(heights) == 2:
        left, right = heights["left"], heights["right"]
        # Between the tracks: the flatter of the two (a pothole or kerb stays in its own track).
        flatter = np.where(np.abs(left) <= np.abs(right), left, right)
        heights["base"] = 0.5 * (left + right) if rough_road else flatter
    strips = _strips(heights, world.road_half_width_m, road.half_track_m)
    # Keep the slab joints and every sample where some strip is not level.
    keep = np.abs(np.remainder(s + 1e-9, _SLAB_M)) < world.road_sample_m / 2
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
                if world.pothole_colour and min(h[i], h[i + 1]) < -_LEVEL_M and max(h[i], h[i + 1]) <= _LEVEL_M:
                    colour = "pothole_dark"
                else:
                    colour = ("bump_yellow", "bump_black")[int(math.floor(middle / _STRIPE_M)) % 2]
            else:
                colour = ("slab_light", "slab_dark")[int(math.floor(middle / _SLAB_M)) % 2]
            parts.setdefault(colour, []).append(meshes.block(
                road.front_x_m + s[i], road.front_x_m + s[i + 1], y0, y1, _ROAD_BOTTOM_M, (h[i], h[i + 1])))
    return {f"road_{name}": meshes.merge(p) for name, p in parts.items()}
