"""Roads for a vehicle: each wheel station gets its own road W_c(t), with its exact rate W_c'(t).

A half or full bus stands on a left and a right track (the half bus, the left
half of the bus, on the left track only). The front wheels meet the road at
the time the track's profile says; the rear wheels meet the same point
``wheelbase / speed`` later. Every corner's road is a quarter-bus ``Road``
(``sim.roads.base``, ``sim.roads.profiles``), so W' stays the closed-form
derivative of W everywhere; a delayed road is the same road shifted in time,
and its rate is the same rate shifted in time.

At t = 0 the bus stands at rest on level road: a rear wheel sees W = 0 until it
reaches the point where the front wheel stood at t = 0 (for the profiles of
the tasks, W(t) = 0 for t <= 0 anyway; for a CSV profile started at
``start_m``, this is the level road the bus came from).

A ``VehicleRoad`` answers ``at(t) -> (heights, rates)``, two arrays in the
vehicle's corner order (``models.bus.CORNERS``), the call the road plates make
every physics step (``sim.suite.physics.drive_road_plates``), and ``height_m``,
the reference height of the metrics.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from sim.errors import UserError
from sim.roads.base import Road

# The track each corner runs on, and the corners that meet the road first.
TRACK_OF_CORNER = {"fl": "left", "fr": "right", "rl": "left", "rr": "right"}
FRONT_CORNERS = ("fl", "fr")
_LEVEL_M = 1e-12  # a CSV spline taken relative to its start height is 0 there to rounding
ARRIVAL_ROUNDING_S = 1e-9  # a summed clock's error at a delayed wheel's arrival (DelayedRoad); far below any step


class LevelRoad(Road):
    """W = 0, W' = 0: a track with nothing on it."""

    @property
    def height_m(self) -> float:
        return 0.0

    def heights_and_rates(self, t):
        t = np.asarray(t, dtype=float)
        return np.zeros_like(t)[()], np.zeros_like(t)[()]

    def at(self, t: float) -> tuple[float, float]:
        return 0.0, 0.0

    def at_times(self, times) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros(len(times)), np.zeros(len(times))


class DelayedRoad(Road):
    """``road`` met ``delay_s`` later: W(t) = road(t - delay_s) from t = delay_s on, level (0) before.

    At the arrival the wheel takes the road's right limit (its rate there, the rate of the step that starts
    then), and a time within ``ARRIVAL_ROUNDING_S`` before it counts as the arrival: MuJoCo's clock, summed
    step by step, reaches 0.6 s as 0.59999999999995 at 0.1 ms. A road whose rate starts at 0 (every task's
    but the sine's and the chirp's) has the same value on both sides.

    Args:
        road: the road the front wheel meets; it must start level, W(0) = 0.
        delay_s: the delay, s (> 0): wheelbase / speed for a rear wheel.
    """

    def __init__(self, road: Road, delay_s: float):
        if not (math.isfinite(delay_s) and delay_s > 0):
            raise ValueError(f"delay_s must be a finite number > 0, got {delay_s!r}")
        start_height = road.at(0.0)[0]
        if abs(start_height) > _LEVEL_M:
            raise ValueError(f"the road must start level, W(0) = 0, got W(0) = {start_height!r} m")
        self.road, self.delay_s = road, float(delay_s)

    @property
    def height_m(self) -> float:
        return self.road.height_m

    def heights_and_rates(self, t):
        late = np.asarray(t, dtype=float) - self.delay_s
        heights, rates = self.road.heights_and_rates(np.maximum(late, 0.0))
        arrived = late > -ARRIVAL_ROUNDING_S
        return np.where(arrived, heights, 0.0)[()], np.where(arrived, rates, 0.0)[()]

    def at(self, t: float) -> tuple[float, float]:
        late = t - self.delay_s
        if late <= -ARRIVAL_ROUNDING_S:
            return 0.0, 0.0
        return self.road.at(max(late, 0.0))

    def at_times(self, times) -> tuple[np.ndarray, np.ndarray]:  # at's branches, on arrays
        late = np.asarray(times, dtype=float) - self.delay_s
        heights, rates = self.road.at_times(np.maximum(late, 0.0))
        arrived = late > -ARRIVAL_ROUNDING_S
        return np.where(arrived, heights, 0.0), np.where(arrived, rates, 0.0)


class VehicleRoad:
    """One road per corner of a vehicle.

    Args:
        corners: the vehicle's corner names, in its order (``models.bus.CORNERS``).
        roads: each corner's road, in the same order.
        reference_height_m: the road's reference height for overshoot and settling, m (> 0).
        name: the task's name, for messages.
    """

    def __init__(self, corners: Sequence[str], roads: Sequence[Road], reference_height_m: float, name: str = ""):
        if len(corners) != len(roads) or not corners:
            raise ValueError(f"need one road per corner: {len(corners)} corners, {len(roads)} roads")
        if not (math.isfinite(reference_height_m) and reference_height_m > 0):
            raise ValueError(f"reference_height_m must be a finite number > 0, got {reference_height_m!r}")
        self.corners, self.roads, self.name = tuple(corners), tuple(roads), name
        self._height_m = float(reference_height_m)
        self._last_t, self._last = None, None
        self._values_t, self._values = None, None

    @property
    def height_m(self) -> float:
        """The reference height of the metrics, m (the step height, the hump's crest, the pothole's depth)."""
        return self._height_m

    def corner(self, corner: str) -> Road:
        """The road under ``corner``."""
        return self.roads[self.corners.index(corner)]

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(W_c(t), W_c'(t)) of every corner, m and m/s, in corner order (read-only arrays).

        The last answer is kept: the road plates ask for t + h at one step and for the
        same t at the next (``sim.suite.physics.drive_road_plates``).
        """
        if t == self._last_t:
            return self._last
        heights, rates = (np.array(values) for values in self.values(t))
        heights.flags.writeable = rates.flags.writeable = False
        self._last_t, self._last = t, (heights, rates)
        return self._last

    def values(self, t: float) -> tuple[list[float], list[float]]:
        """``at(t)`` as two lists of the numbers each road's ``at`` gives: the bus's road plates do
        their few operations per corner on floats, cheaper than numpy calls on four numbers.

        The last answer is kept, as ``at``'s is (do not modify the lists).
        """
        if t == self._values_t:
            return self._values
        heights, rates = [], []
        for road in self.roads:
            height, rate = road.at(t)
            heights.append(height)
            rates.append(rate)
        self._values_t, self._values = t, (heights, rates)
        return self._values

    def height(self, t) -> np.ndarray:
        """W_c(t) for an array of t: shape (len(t), corners), m."""
        return np.stack([np.broadcast_to(road.height(t), np.shape(t)) for road in self.roads], axis=-1)

    def rate(self, t) -> np.ndarray:
        """W_c'(t) for an array of t: shape (len(t), corners), m/s."""
        return np.stack([np.broadcast_to(road.rate(t), np.shape(t)) for road in self.roads], axis=-1)


def _reference(*roads: Road) -> float:
    return max(road.height_m for road in roads)


def track_road(corners: Sequence[str], tracks: Mapping[str, Road], wheelbase_m: float, speed_m_s: float,
               name: str = "", reference_height_m: float | None = None) -> VehicleRoad:
    """Each corner on its track's road; the rear corners meet it ``wheelbase_m / speed_m_s`` later.

    Args:
        corners: the vehicle's corners (fl, rl for the half bus; fl, fr, rl, rr for the full bus).
        tracks: ``left`` (and ``right`` when a corner runs on it) -> the road the front wheel meets.
        wheelbase_m: distance from the front to the rear axle, m (> 0).
        speed_m_s: forward speed, m/s (> 0).
        name: the task's name, for messages.
        reference_height_m: the metrics' reference height, m; None: the largest of the tracks'.

    Raises:
        ValueError: a corner's track is missing, or the speed or wheelbase is not > 0.
    """
    if not (math.isfinite(speed_m_s) and speed_m_s > 0 and math.isfinite(wheelbase_m) and wheelbase_m > 0):
        raise ValueError(f"speed_m_s and wheelbase_m must be finite numbers > 0, got {speed_m_s!r}, {wheelbase_m!r}")
    delay_s = wheelbase_m / speed_m_s
    roads = []
    for corner in corners:
        track = TRACK_OF_CORNER[corner]
        if track not in tracks:
            raise ValueError(f"corner {corner} runs on the {track} track, which has no road")
        road = tracks[track]
        roads.append(road if corner in FRONT_CORNERS else DelayedRoad(road, delay_s))
    used = [tracks[TRACK_OF_CORNER[c]] for c in corners]
    return VehicleRoad(corners, roads, _reference(*used) if reference_height_m is None else reference_height_m,
                       name)


def rig_road(corners: Sequence[str], road: Road, name: str = "rig") -> VehicleRoad:
    """The in-phase four-post rig: the same ``road`` under every wheel at once, no delay."""
    return VehicleRoad(corners, [road] * len(corners), road.height_m, name)


def csv_tracks(path, corners: Sequence[str], speed_m_s: float, start_m: float, wheelbase_m: float,
               duration_s: float | None = None) -> VehicleRoad:
    """A measured two-track road (or one track for the half bus) read from a CSV file.

    Columns: ``distance_m,left_m,right_m`` when a corner runs on the right track
    (the full bus), or ``distance_m,height_m``, one profile under both tracks;
    ``distance_m,height_m`` when only the left one is used (the half bus: the
    quarter bus's own file format). Each track is a spline as in
    ``sim.roads.profiles.csv_road``, relative to its height at ``start_m``; a
    flat track is allowed when the other one is not. A header line, when there
    is one, must name the columns as these do (so that left and right are never
    swapped unseen).

    Raises:
        UserError: one line naming the file, the line and the columns allowed
            (a file with the wrong number of tracks is refused here).
    """
    from sim.roads.profiles import is_number, check_profile_length, profile_road, read_profile_csv

    names = tuple(dict.fromkeys(TRACK_OF_CORNER[c] for c in corners))
    single = ("distance_m", "height_m")
    columns = single if names == ("left",) else ("distance_m", *(f"{n}_m" for n in names))
    allowed = [columns] if columns == single else [columns, single]
    first = _first_row(path)
    if first is not None and len(allowed) > 1:
        widths = [len(c) for c in allowed]
        if len(first[1]) not in widths:
            raise UserError(f"{path}: line {first[0]}: {len(first[1])} columns {first[1]!r}; allowed: rows of "
                            f"'{','.join(columns)}' (one height per track) or '{','.join(single)}' (one "
                            "profile under both tracks)")
        columns = allowed[widths.index(len(first[1]))]
    if first is not None and not any(is_number(cell) for cell in first[1]) and len(first[1]) == len(columns) \
            and [cell.strip() for cell in first[1]] != list(columns):
        raise UserError(f"{path}: line {first[0]}: header {','.join(first[1])!r} does not name the columns; "
                        f"allowed: {' or '.join(repr(','.join(c)) for c in allowed)}")
    distances, heights = read_profile_csv(path, columns)
    heights = heights.reshape(len(distances), -1)
    if heights.shape[1] < len(names):  # one profile under both tracks
        heights = np.repeat(heights, len(names), axis=1)
    flat = [bool(np.all(heights[:, i] == heights[0, i])) for i in range(len(names))]
    if all(flat):
        raise UserError(f"{path}: every height is the same; allowed: a profile that is not flat")
    tracks = {track: LevelRoad() if flat[i] else profile_road(path, distances, heights[:, i], speed_m_s, start_m)
              for i, track in enumerate(names)}
    if duration_s is not None:  # the front wheels drive farthest; the rear ones wheelbase behind them
        check_profile_length(path, distances, speed_m_s, start_m, duration_s)
    return track_road(corners, tracks, wheelbase_m, speed_m_s, "csv")


def _first_row(path) -> tuple[int, list[str]] | None:
    """(line number, cells) of the file's first line that is not blank or a comment; None when the
    file cannot be read as text (``read_profile_csv`` then says why, in one line)."""
    import csv
    import pathlib

    from sim import inputs, limits
    from sim.errors import ConfigError

    try:
        inputs.check_regular_file(pathlib.Path(path), "road profile", limits.MAX_CSV_BYTES)
        text = pathlib.Path(path).read_text()
    except (ConfigError, OSError, UnicodeDecodeError, ValueError):
        return None
    try:
        for number, row in enumerate(csv.reader(text.splitlines()), start=1):
            if row and "".join(row).strip() and not row[0].lstrip().startswith("#"):
                return number, row
    except csv.Error:
        return None
    return None
