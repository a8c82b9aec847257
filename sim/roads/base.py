"""Road profiles W(t) under the tyre, with their exact rates W'(t).

Every profile is smooth enough that W' is finite and given in closed form:
the tyre damper term c2 (W' - Y2') of Appendix A needs it, and a finite
difference of W would be wrong at the edges of a rise.
"""

from __future__ import annotations

import abc
import itertools
import math
from dataclasses import dataclass

import numpy as np


class Road(abc.ABC):
    """A road height W(t) in m and its rate W'(t) in m/s, for scalar or array t in s."""

    @property
    @abc.abstractmethod
    def height_m(self) -> float:
        """The road's reference height, m: overshoot and settling are relative to it."""

    @abc.abstractmethod
    def heights_and_rates(self, t):
        """(W(t) in m, W'(t) in m/s) for scalar or array t, in one evaluation: work the two share (a profile's
        one lookup, a ramp's phase) is done once (the batched env's road tables)."""

    def height(self, t):
        """W(t), m."""
        return self.heights_and_rates(t)[0]

    def rate(self, t):
        """W'(t), m/s."""
        return self.heights_and_rates(t)[1]

    def at(self, t: float) -> tuple[float, float]:
        """(W(t), W'(t)) for one time: the simulator's per-step call, kept cheap."""
        height, rate = self.heights_and_rates(t)
        return float(height), float(rate)

    def at_times(self, times) -> tuple[np.ndarray, np.ndarray]:
        """(W, W') as ``at`` gives them at each of ``times`` (a 1-D array), the same floats bit for bit: the
        compiled loop's road table (``sim.batch.compiled_loop.road_tables``). Here ``at`` once a time; a road
        whose array functions do ``at``'s operations (a profile, level road) overrides it with them. A
        closed-form road keeps the calls: ``np.cos`` and ``math.cos`` may differ by an ulp."""
        flat = np.fromiter(itertools.chain.from_iterable(map(self.at, np.asarray(times, dtype=float).tolist())),
                           dtype=float, count=2 * len(times))
        return flat[0::2].copy(), flat[1::2].copy()


# A road step or bump rising within fewer physics steps than this is refused: the road plate
# follows the profile to third order only within a step, and a rise in n steps changes the
# response (PID on the 0.1 m step, 1 ms steps: peak deflection -8.0 % at n = 1, -1.7 % at 2,
# -0.27 % at 5, against Appendix A on the exact road; docs/beyond.md, "Roads").
MIN_RISE_STEPS = 5


def check_rise(rise_s: float, timestep_s: float, key: str, source: str, overrides=(), keys=()) -> None:
    """Refuses a rise shorter than ``MIN_RISE_STEPS`` physics steps (ConfigError, one line).

    The message names the ``--set`` options among ``overrides`` that set one of the dotted
    ``keys`` the rise is made of (``simulation.timestep_s`` is always one), else ``source``.
    """
    from sim.config import origin
    from sim.errors import ConfigError

    steps = rise_s / timestep_s
    if steps < MIN_RISE_STEPS * (1 - 1e-9):
        where = origin(source, overrides, (*keys, "simulation.timestep_s"))
        raise ConfigError(
            f"{where}: {key}: the rise lasts {rise_s:g} s, {steps:.3g} physics steps of {timestep_s:g} s; it needs "
            f"at least {MIN_RISE_STEPS} (a rise in 1, 2, 5 steps changes the peak deflection by -8 %, -1.7 %, "
            f"-0.3 %): make the rise longer or simulation.timestep_s shorter")


def check_reached(start_s: float, duration_s: float, key: str, what: str, source: str, overrides=(),
                  keys=()) -> None:
    """Refuses a road feature (a step, bump, pothole, kerb) that starts after the run ends: the run
    would cross level road only and report metrics of nothing (ConfigError, one line).

    ``key`` is the dotted key of where it starts, ``what`` the feature; the message names the ``--set``
    options among ``overrides`` that set one of ``keys`` or ``simulation.duration_s``, else ``source``.
    """
    from sim.config import origin
    from sim.errors import ConfigError

    if start_s >= duration_s:
        where = origin(source, overrides, (*keys, "simulation.duration_s"))
        raise ConfigError(f"{where}: {key}: {what} starts at t = {start_s:g} s, at or after the end of the run "
                          f"(simulation.duration_s {duration_s:g} s): the run would never meet it; allowed: a start "
                          "before the end (a longer run or a nearer feature)")


def _cosine_ramp(s):
    """0 -> 1 over s in [0, 1] as (1 - cos(pi s))/2, and its derivative in s. The cosine and sine only inside
    (0, 1): at s <= 0 the ramp is (1 - cos 0)/2 = 0.0, at s >= 1 (1 - cos pi)/2 = 1.0 and the slope 0.0, the
    numbers the formula gives there (tests/test_road_at_times.py holds it to the formula everywhere)."""
    s = np.asarray(np.clip(s, 0.0, 1.0))
    inside = (s > 0.0) & (s < 1.0)
    ramp = np.where(s >= 1.0, 1.0, 0.0)
    slope = np.zeros(ramp.shape)
    within = s[inside]
    ramp[inside] = 0.5 * (1.0 - np.cos(math.pi * within))
    slope[inside] = 0.5 * math.pi * np.sin(math.pi * within)
    return ramp, slope


@dataclass(frozen=True)
class StepRoad(Road):
    """The paper's road step: W rises by ``step_height_m`` as (1 - cos) over ``rise_time_s``.

    Attributes:
        step_height_m: final height, m (0.1 m: the bus leaving a pothole).
        rise_time_s: duration of the rise, s; a short rise keeps W' finite.
        start_s: time at which the rise begins, s.
    """

    step_height_m: float
    rise_time_s: float
    start_s: float = 0.0

    @property
    def height_m(self) -> float:
        return abs(self.step_height_m)

    def heights_and_rates(self, t):
        ramp, slope = _cosine_ramp((np.asarray(t, dtype=float) - self.start_s) / self.rise_time_s)
        return (self.step_height_m * ramp)[()], (self.step_height_m * slope / self.rise_time_s)[()]

    def at(self, t: float) -> tuple[float, float]:
        s = (t - self.start_s) / self.rise_time_s
        if s <= 0.0:
            return 0.0, 0.0
        if s >= 1.0:
            return self.step_height_m, 0.0
        return (0.5 * self.step_height_m * (1.0 - math.cos(math.pi * s)),
                0.5 * math.pi * self.step_height_m * math.sin(math.pi * s) / self.rise_time_s)


@dataclass(frozen=True)
class BumpRoad(Road):
    """A (1 - cos) bump of height ``bump_height_m`` and length ``length_m`` crossed at ``speed_m_s``.

    Attributes:
        bump_height_m: crest height, m.
        length_m: length along the road, m.
        speed_m_s: forward speed of the bus, m/s.
        start_m: distance from the wheel to the bump's start at t = 0, m.
    """

    bump_height_m: float
    length_m: float
    speed_m_s: float
    start_m: float = 0.0

    @property
    def height_m(self) -> float:
        return abs(self.bump_height_m)

    @property
    def duration_s(self) -> float:
        return self.length_m / self.speed_m_s

    def _phase(self, t):
        s = (np.asarray(t, dtype=float) * self.speed_m_s - self.start_m) / self.length_m
        return s, (s > 0.0) & (s < 1.0)

    def heights_and_rates(self, t):  # the cosine and sine only on the bump (0.0 off it, as np.where gave)
        s, inside = self._phase(t)
        s = np.asarray(s)
        height, rate, within = np.zeros(s.shape), np.zeros(s.shape), s[inside]
        height[inside] = 0.5 * self.bump_height_m * (1.0 - np.cos(2 * math.pi * within))
        rate[inside] = math.pi * self.bump_height_m * np.sin(2 * math.pi * within) / self.duration_s
        return height[()], rate[()]

    def at(self, t: float) -> tuple[float, float]:
        s = (t * self.speed_m_s - self.start_m) / self.length_m
        if not 0.0 < s < 1.0:
            return 0.0, 0.0
        return (0.5 * self.bump_height_m * (1.0 - math.cos(2 * math.pi * s)),
                math.pi * self.bump_height_m * math.sin(2 * math.pi * s) / self.duration_s)
