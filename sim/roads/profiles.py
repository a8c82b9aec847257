"""Roads beyond the paper's step and bump: sine, chirp, a sequence of bumps, a CSV profile.

Every road here gives W(t) in m and W'(t) in m/s in closed form, or as the
value and the exact derivative of one C1 piecewise cubic (``PiecewiseCubic``),
so that W' is always the derivative of the W the simulator follows, never a
finite difference. ISO 8608 random roads are in ``sim.roads.iso8608``; they are
``SampledRoad`` s, a piecewise cubic in distance crossed at constant speed.
"""

from __future__ import annotations

import bisect
import csv
import math
import pathlib
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from sim.errors import UserError
from sim.roads.base import Road


class PiecewiseCubic:
    """p(x) = ((c3 s + c2) s + c1) s + c0 with s = x - x_i on [x_i, x_(i+1)], and its slope.

    ``value_slope`` (one float) and ``values_slopes`` (arrays) do the same floating-point operations in the
    same order, so they agree bit for bit. Outside [x_0, x_n] the profile either repeats (``periodic``) or
    holds its end values with zero slope (the end intervals must then have zero end slopes to stay C1).

    Args:
        breaks: x_0 < ... < x_n, m.
        coefficients: array (4, n), rows c3, c2, c1, c0 (scipy ``PPoly.c`` order).
        periodic: repeat with period x_n - x_0.
    """

    def __init__(self, breaks: np.ndarray, coefficients: np.ndarray, periodic: bool = False):
        breaks = np.asarray(breaks, dtype=float)
        coefficients = np.asarray(coefficients, dtype=float)
        if coefficients.shape != (4, len(breaks) - 1):
            raise ValueError(f"coefficients must have shape (4, {len(breaks) - 1}), got {coefficients.shape}")
        self.breaks, self.periodic = breaks, periodic
        self.start, self.end = float(breaks[0]), float(breaks[-1])
        self.period = self.end - self.start
        steps = np.diff(breaks)
        # A uniform grid (np.allclose(steps, steps[0], rtol=1e-9, atol=0)'s test) by division, else by bisection.
        first = steps[0]
        self.uniform_step = float(first) if bool((np.abs(steps - first) <= 1e-9 * abs(first)).all()) else None
        self.c3, self.c2, self.c1, self.c0 = (row.copy() for row in coefficients)
        self.d3, self.d2 = 3.0 * self.c3, 2.0 * self.c2  # slope coefficients
        self.end_value = float(((self.c3[-1] * steps[-1] + self.c2[-1]) * steps[-1] + self.c1[-1]) * steps[-1]
                               + self.c0[-1])
        self.__setstate__({})

    def __getstate__(self) -> dict:  # a memoryview does not pickle: rebuilt from the arrays
        return {k: v for k, v in self.__dict__.items() if not isinstance(v, memoryview)}

    def __setstate__(self, state: dict) -> None:  # value_slope's memoryviews: an element read as a Python float
        self.__dict__.update(state)  # (both IEEE doubles: a numpy scalar's numbers and results, a few times cheaper)
        self._c3, self._c2, self._c1, self._c0, self._d3, self._d2, self._break_list = map(memoryview, (
            self.c3, self.c2, self.c1, self.c0, self.d3, self.d2, self.breaks))

    def value_slope(self, x: float) -> tuple[float, float]:
        """(p(x), p'(x)) for one x, m and m/m."""
        if self.periodic:
            x = self.start + (x - self.start) % self.period
        elif x <= self.start:
            return float(self.c0[0]), 0.0
        elif x >= self.end:
            return self.end_value, 0.0
        i = int((x - self.start) / self.uniform_step) if self.uniform_step is not None else \
            bisect.bisect_right(self._break_list, x) - 1
        i = min(max(i, 0), len(self._break_list) - 2)
        s = x - self._break_list[i]
        c1 = self._c1[i]
        return (float(((self._c3[i] * s + self._c2[i]) * s + c1) * s + self._c0[i]),
                float((self._d3[i] * s + self._d2[i]) * s + c1))

    def values_slopes(self, x) -> tuple[np.ndarray, np.ndarray]:
        """(p(x), p'(x)) for an array of x."""
        x = np.asarray(x, dtype=float)
        if self.periodic:
            x = self.start + (x - self.start) % self.period
        n = len(self.c0)
        if self.uniform_step is not None:
            i = np.clip(((x - self.start) / self.uniform_step).astype(np.int64), 0, n - 1)
        else:
            i = np.clip(np.searchsorted(self.breaks, x, side="right") - 1, 0, n - 1)
        s = x - self.breaks[i]
        c1 = self.c1[i]
        value = ((self.c3[i] * s + self.c2[i]) * s + c1) * s + self.c0[i]
        slope = (self.d3[i] * s + self.d2[i]) * s + c1
        if not self.periodic:
            before, after = x <= self.start, x >= self.end
            value = np.where(before, self.c0[0], np.where(after, self.end_value, value))
            slope = np.where(before | after, 0.0, slope)
        return value, slope


class SampledRoad(Road):
    """A profile p(x) of distance x crossed at constant speed: W(t) = p(v t + x0), W' = v p'(v t + x0).

    Args:
        profile: the profile in distance, m (a ``PiecewiseCubic``).
        speed_m_s: forward speed, m/s (> 0).
        start_m: the distance under the tyre at t = 0, m.
        reference_height_m: the road's reference height for overshoot and settling, m (> 0).
    """

    def __init__(self, profile: PiecewiseCubic, speed_m_s: float, start_m: float, reference_height_m: float):
        if not speed_m_s > 0:
            raise ValueError(f"speed_m_s must be > 0, got {speed_m_s!r}")
        self.profile, self.speed_m_s, self.start_m = profile, float(speed_m_s), float(start_m)
        self._height_m = float(reference_height_m)

    @property
    def height_m(self) -> float:
        return self._height_m

    def heights_and_rates(self, t):  # one evaluation of the profile for both
        value, slope = self.profile.values_slopes(self.speed_m_s * np.asarray(t, dtype=float) + self.start_m)
        return value[()], (self.speed_m_s * slope)[()]

    def at(self, t: float) -> tuple[float, float]:
        value, slope = self.profile.value_slope(self.speed_m_s * t + self.start_m)
        return value, self.speed_m_s * slope

    def at_times(self, times) -> tuple[np.ndarray, np.ndarray]:  # values_slopes: value_slope's operations
        heights, rates = self.heights_and_rates(np.asarray(times, dtype=float))
        return np.array(heights, dtype=float, ndmin=1), np.array(rates, dtype=float, ndmin=1)


@dataclass(frozen=True)
class SineRoad(Road):
    """W = A sin(2 pi f t): a single frequency, e.g. a wavelength L crossed at speed v (f = v / L).

    Attributes:
        amplitude_m: A, m (> 0).
        frequency_hz: f, Hz (> 0).
    """

    amplitude_m: float
    frequency_hz: float

    @property
    def height_m(self) -> float:
        return abs(self.amplitude_m)

    def heights_and_rates(self, t):
        omega, t = 2.0 * math.pi * self.frequency_hz, np.asarray(t, dtype=float)
        return (self.amplitude_m * np.sin(omega * t))[()], (self.amplitude_m * omega * np.cos(omega * t))[()]

    def at(self, t: float) -> tuple[float, float]:
        omega = 2.0 * math.pi * self.frequency_hz
        return self.amplitude_m * math.sin(omega * t), self.amplitude_m * omega * math.cos(omega * t)


@dataclass(frozen=True)
class ChirpRoad(Road):
    """W = A sin(phi(t)), a linear sweep from ``start_hz`` to ``end_hz`` over ``sweep_s``, then ``end_hz``.

    phi(t) = 2 pi (f0 t + (f1 - f0) t^2 / (2 T)) for t <= T, and W' = A cos(phi) phi' exactly.

    Attributes:
        amplitude_m: A, m. start_hz, end_hz: f0, f1, Hz. sweep_s: T, s.
    """

    amplitude_m: float
    start_hz: float
    end_hz: float
    sweep_s: float

    @property
    def height_m(self) -> float:
        return abs(self.amplitude_m)

    def _phase(self, t):
        t = np.asarray(t, dtype=float)
        f0, f1, sweep = self.start_hz, self.end_hz, self.sweep_s
        during = np.minimum(t, sweep)
        phase = 2.0 * math.pi * (f0 * during + (f1 - f0) * during * during / (2.0 * sweep) + f1 * (t - during))
        frequency = np.where(t < sweep, f0 + (f1 - f0) * during / sweep, f1)
        return phase, 2.0 * math.pi * frequency

    def heights_and_rates(self, t):
        phase, omega = self._phase(t)
        return (self.amplitude_m * np.sin(phase))[()], (self.amplitude_m * omega * np.cos(phase))[()]

    def at(self, t: float) -> tuple[float, float]:
        f0, f1, sweep = self.start_hz, self.end_hz, self.sweep_s
        during = min(t, sweep)
        phase = 2.0 * math.pi * (f0 * during + (f1 - f0) * during * during / (2.0 * sweep) + f1 * (t - during))
        omega = 2.0 * math.pi * (f0 + (f1 - f0) * during / sweep if t < sweep else f1)
        return self.amplitude_m * math.sin(phase), self.amplitude_m * omega * math.cos(phase)


@dataclass(frozen=True)
class BumpsRoad(Road):
    """A sequence of (1 - cos) bumps crossed at ``speed_m_s``; a negative height is a pothole.

    Attributes:
        starts_m: distance from the wheel at t = 0 to each bump's start, m, increasing.
        heights_m: each bump's crest height, m.
        lengths_m: each bump's length, m (> 0); bumps must not overlap.
        speed_m_s: forward speed, m/s (> 0).
    """

    starts_m: tuple[float, ...]
    heights_m: tuple[float, ...]
    lengths_m: tuple[float, ...]
    speed_m_s: float

    def __post_init__(self):
        if not (len(self.starts_m) == len(self.heights_m) == len(self.lengths_m) >= 1):
            raise ValueError("starts_m, heights_m and lengths_m must have the same length >= 1")
        if not self.speed_m_s > 0 or min(self.lengths_m) <= 0:
            raise ValueError("speed_m_s and every length must be > 0")
        ends = [s + n for s, n in zip(self.starts_m, self.lengths_m)]
        if any(next_start < end for end, next_start in zip(ends, self.starts_m[1:])):
            raise ValueError(f"bumps overlap: starts {self.starts_m}, lengths {self.lengths_m}")

    @property
    def height_m(self) -> float:
        return max(abs(h) for h in self.heights_m)

    def heights_and_rates(self, t):
        x = self.speed_m_s * np.asarray(t, dtype=float)
        heights, rates = np.zeros_like(x), np.zeros_like(x)
        for start, height, length in zip(self.starts_m, self.heights_m, self.lengths_m):
            s = (x - start) / length
            inside = (s > 0.0) & (s < 1.0)
            heights = heights + np.where(inside, 0.5 * height * (1.0 - np.cos(2 * math.pi * s)), 0.0)
            rates = rates + np.where(inside, math.pi * height * np.sin(2 * math.pi * s) * self.speed_m_s / length, 0.0)
        return heights[()], rates[()]

    def at(self, t: float) -> tuple[float, float]:
        x = self.speed_m_s * t
        for start, height, length in zip(self.starts_m, self.heights_m, self.lengths_m):
            s = (x - start) / length
            if 0.0 < s < 1.0:
                return (0.5 * height * (1.0 - math.cos(2 * math.pi * s)),
                        math.pi * height * math.sin(2 * math.pi * s) * self.speed_m_s / length)
        return 0.0, 0.0




_CSV_MIN_ROWS = 4
# Bounds that no measured road comes near, so that the spline through the rows stays finite.
_CSV_MAX_HEIGHT_M = 1000.0
_CSV_MAX_DISTANCE_M = 1e9
_CSV_MIN_SPACING_M = 1e-4
_COUNT_WORDS = {2: "two", 3: "three", 4: "four"}


def _csv_allowed(columns: tuple[str, ...]) -> str:
    count = _COUNT_WORDS.get(len(columns), str(len(columns)))
    return f"rows of {count} finite numbers '{','.join(columns)}', distances strictly increasing"


def is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_profile_csv(path: str | pathlib.Path, columns: tuple[str, ...] = ("distance_m", "height_m"),
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Reads a road profile: distance (m) and one height (m) per track, per row.

    Lines starting with ``#`` and blank lines are skipped; the first other line
    may be a header (``distance_m,height_m``). At least four rows are needed.

    Args:
        path: the CSV file.
        columns: the names of its columns, distance first (``sim.roads.tracks``
            reads ``distance_m,left_m,right_m`` for the full bus).

    Returns:
        (distances, heights): heights has shape (rows,) for one height column,
        (rows, tracks) for more.

    Raises:
        UserError: one line naming the file, the line and what is allowed.
    """
    path = pathlib.Path(path)
    allowed = _csv_allowed(tuple(columns))
    width = len(columns)
    from sim import inputs, limits

    inputs.check_regular_file(path, "road profile", limits.MAX_CSV_BYTES)  # not /dev/zero, a pipe, 1 TB
    try:
        text = path.read_text()
    except OSError as error:
        raise UserError(f"{path}: cannot read road profile: {error.strerror or error}") from None
    except UnicodeDecodeError as error:
        raise UserError(f"{path}: not UTF-8 text (byte {error.start}); allowed: {allowed}") from None
    count = _COUNT_WORDS.get(width, str(width))
    distances, heights, header_seen = [], [], False
    for number, row in enumerate(csv.reader(text.splitlines()), start=1):
        if not row or not "".join(row).strip() or row[0].lstrip().startswith("#"):
            continue
        if len(row) != width:
            raise UserError(f"{path}: line {number}: {len(row)} columns {row!r}; allowed: {allowed}")
        try:
            x, *h = (float(cell) for cell in row)
        except ValueError:
            if not distances and not header_seen and not any(is_number(cell) for cell in row):
                header_seen = True  # a header line: words only, never a mistyped first row
                continue
            raise UserError(f"{path}: line {number}: {','.join(row)!r} is not {count} numbers; "
                            f"allowed: {allowed}") from None
        if not (math.isfinite(x) and all(math.isfinite(v) for v in h)):
            raise UserError(f"{path}: line {number}: {','.join(row)!r} is not finite; allowed: {allowed}")
        if abs(x) > _CSV_MAX_DISTANCE_M or any(abs(v) > _CSV_MAX_HEIGHT_M for v in h):
            raise UserError(f"{path}: line {number}: {','.join(row)!r} is out of range: distances within "
                            f"+/-{_CSV_MAX_DISTANCE_M:g} m, heights within +/-{_CSV_MAX_HEIGHT_M:g} m")
        if distances and x <= distances[-1]:
            raise UserError(f"{path}: line {number}: distance {x!r} does not increase "
                            f"(previous {distances[-1]!r}); allowed: {allowed}")
        if distances and x - distances[-1] < _CSV_MIN_SPACING_M:
            raise UserError(f"{path}: line {number}: distance {x!r} is {x - distances[-1]:.3g} m after the "
                            f"previous row; rows must be at least {_CSV_MIN_SPACING_M:g} m apart")
        distances.append(x)
        heights.append(h)
    if len(distances) < _CSV_MIN_ROWS:
        raise UserError(f"{path}: {len(distances)} data rows; allowed: at least {_CSV_MIN_ROWS} "
                        f"{allowed.removeprefix('rows of ')}")
    heights = np.array(heights, dtype=float).reshape(len(distances), width - 1)
    return np.array(distances), (heights[:, 0] if width == 2 else heights)


def csv_road(path: str | pathlib.Path, speed_m_s: float, start_m: float = 0.0,
             duration_s: float | None = None) -> SampledRoad:
    """The CSV profile crossed at ``speed_m_s``, from distance ``start_m`` at t = 0.

    W is a cubic spline through the rows with zero end slopes ("clamped"), held
    flat beyond the ends, and W' is that spline's derivative times the speed. Heights
    are taken relative to the height at ``start_m``, where the bus stands at rest.

    Raises:
        UserError: the file is malformed, ``start_m`` is outside the profile, the profile is flat, or
            it ends before a run of ``duration_s`` does (``check_profile_length``).
    """
    distances, heights = read_profile_csv(path)
    road = profile_road(path, distances, heights, speed_m_s, start_m)
    if duration_s is not None:
        check_profile_length(path, distances, speed_m_s, start_m, duration_s)
    return road


def check_profile_length(path, distances: np.ndarray, speed_m_s: float, start_m: float, duration_s: float) -> None:
    """Refuses a profile that ends before the run does: past its last row the road is held flat, and
    the rest of the run would measure level road as if it were the profile's (UserError, one line)."""
    end_m = start_m + speed_m_s * duration_s
    if end_m > distances[-1] * (1 + 1e-12):
        raise UserError(f"{path}: the profile ends at {distances[-1]:g} m, the run drives from {start_m:g} m to "
                        f"{end_m:g} m (start_m + speed_m_s x simulation.duration_s); allowed: a run that ends on "
                        f"the profile, at most {(distances[-1] - start_m) / speed_m_s:g} s at {speed_m_s:g} m/s")


def profile_road(path, distances: np.ndarray, heights: np.ndarray, speed_m_s: float,
                 start_m: float = 0.0, reference_height_m: float | None = None) -> SampledRoad:
    """The road of ``csv_road`` from rows already read (``read_profile_csv``) from ``path``.

    ``reference_height_m`` replaces the profile's own (its largest |height|), so that
    one flat track of a two-track road is allowed (``sim.roads.tracks``).
    """
    if not distances[0] <= start_m < distances[-1]:
        raise UserError(f"{path}: start_m {start_m!r} is outside the profile "
                        f"[{distances[0]!r}, {distances[-1]!r}) m")
    spline = CubicSpline(distances, heights, bc_type="clamped")
    coefficients = spline.c.copy()
    coefficients[3] -= float(spline(start_m))
    profile = PiecewiseCubic(distances, coefficients)
    reference = float(np.max(np.abs(coefficients[3]))) if reference_height_m is None else reference_height_m
    if reference == 0.0:
        raise UserError(f"{path}: every height is the same; allowed: a profile that is not flat")
    return SampledRoad(profile, speed_m_s, start_m, reference)
