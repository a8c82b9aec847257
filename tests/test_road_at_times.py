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
