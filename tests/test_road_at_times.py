"""``Road.at_times``, the compiled loop's road table: ``at``'s floats at every time, bit for bit.

The profile roads (ISO, CSV: ``SampledRoad``) answer it with ``PiecewiseCubic.values_slopes``, the
operations of ``value_slope`` on arrays; level road with zeros; a delayed road with ``at``'s branches on
arrays; every other road with ``at`` itself. Any of them that rounded once differently fails here.
"""

from __future__ import annotations

import numpy as np
import pytest

from sim.roads.base import BumpRoad, StepRoad
from sim.roads.iso8608 import iso_road
from sim.roads.profiles import BumpsRoad, PiecewiseCubic, SampledRoad, SineRoad
from sim.roads.tracks import DelayedRoad, LevelRoad


def _roads():
    iso = iso_road("C", 12.0, np.random.RandomState(3), 100.0)
    rng = np.random.default_rng(5)  # a profile on an uneven grid: indexed by bisection, not division
    breaks = np.cumsum(rng.uniform(0.05, 0.3, 60))
    coefficients = rng.normal(size=(4, 59)) * np.array([[1.0], [0.3], [0.1], [0.03]])  # terms of one size
    coefficients[:3, [0, -1]] = 0.0  # zero slope at both ends, as a held profile needs
    coefficients[3, 0] = 0.0  # level at its start, as a delayed road needs
    uneven = SampledRoad(PiecewiseCubic(breaks, coefficients), 8.0, 0.5, 0.01)
    periodic = SampledRoad(PiecewiseCubic(breaks, coefficients, periodic=True), 8.0, 0.0, 0.01)
    return [iso, uneven, periodic, LevelRoad(), DelayedRoad(iso, 0.6), DelayedRoad(SampledRoad(PiecewiseCubic(breaks, coefficients), 8.0, 0.0, 0.01), 0.25),
            StepRoad(0.1, 0.02, 0.05), BumpRoad(-0.05, 2.0, 10.0, 1.0), BumpsRoad((1.0, 3.0), (0.05, -0.02), (1.0, 0.5), 10.0),
            DelayedRoad(StepRoad(0.1, 0.02, 0.0), 0.05), SineRoad(0.01, 3.0)]


@pytest.mark.parametrize("road", _roads(), ids=lambda road: type(road).__name__)
def test_at_times_is_at_at_every_time_bit_for_bit(road):
    times = np.empty(12001)  # MuJoCo's clock at 0.1 ms (t += h, which reaches 0.6 s as 0.59999999999995)
    t = 0.0
    for j in range(len(times)):
        times[j], t = t, t + 1e-4
    times = np.concatenate([[-0.01], times, [20.0]])  # before the road and past a profile's end
    expected = np.array([road.at(t) for t in times.tolist()], dtype=float)
    heights, rates = road.at_times(times)
    assert heights.shape == rates.shape == times.shape
    assert heights.tobytes() == expected[:, 0].tobytes() and rates.tobytes() == expected[:, 1].tobytes()


def _formula(road, t):
    """The step's and the bump's arrays as written before their cosines were taken on the rise alone: the
    formula at every time (the reference of the test below)."""
    import math

    if isinstance(road, StepRoad):
        s = np.clip((np.asarray(t, dtype=float) - road.start_s) / road.rise_time_s, 0.0, 1.0)
        inside = (s > 0.0) & (s < 1.0)
        ramp, slope = 0.5 * (1.0 - np.cos(math.pi * s)), np.where(inside, 0.5 * math.pi * np.sin(math.pi * s), 0.0)
        return (road.step_height_m * ramp)[()], (road.step_height_m * slope / road.rise_time_s)[()]
    s, inside = road._phase(t)  # noqa: SLF001 - the road's own phase
    slope = math.pi * road.bump_height_m * np.sin(2 * math.pi * s) / road.duration_s
    return (np.where(inside, 0.5 * road.bump_height_m * (1.0 - np.cos(2 * math.pi * s)), 0.0)[()],
            np.where(inside, slope, 0.0)[()])


@pytest.mark.parametrize("seed", range(6))
def test_step_and_bump_arrays_are_their_formula_at_every_time(seed):
    """heights_and_rates, height and rate of the step and the bump (the cosines taken on the rise or the bump
    alone) give the formula over every time bit for bit, -0.0 included, arrays and scalars."""
    rng = np.random.default_rng(seed)
    times = np.concatenate([[-0.5, 0.0, 1e-300], np.cumsum(np.full(5001, 1e-3)), rng.uniform(-1, 6, 200)])
    sign = -1.0 if seed % 2 else 1.0
    for road in (StepRoad(sign * rng.uniform(0.02, 0.12), rng.uniform(0.01, 0.05), rng.uniform(0, 1)),
                 StepRoad(sign * 0.1, 0.02, 0.0),
                 BumpRoad(sign * rng.uniform(0.02, 0.12), rng.uniform(1, 5), rng.uniform(5, 20), rng.uniform(0, 10)),
                 BumpRoad(sign * 0.05, 2.0, 10.0, 0.0)):
        expected = _formula(road, times)
        for got in (road.heights_and_rates(times), (road.height(times), road.rate(times))):
            assert all(np.asarray(g).tobytes() == np.asarray(e).tobytes() for g, e in zip(got, expected)), road
        for t in times[::250]:
            assert all(np.asarray(g).tobytes() == np.asarray(e).tobytes()
                       for g, e in zip(road.heights_and_rates(float(t)), _formula(road, float(t)))), (road, t)
