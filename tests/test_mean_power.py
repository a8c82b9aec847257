"""The exact mean actuator power E|F v|: one helper (sim.design.exact.mean_power) behind the bus's four exact routes
(issue 22)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, stats

from sim.config import load_config
from sim.design import exact as ex


def _conditional_quadrature(sigma_f: float, sigma_v: float, cross: float) -> float:
    """E|F v| as a 1-D integral: v = (r sv / sf) F + sv sqrt(1 - r^2) Z, and E|a + s Z| = a (1 - 2 Phi(-a/s)) + 2 s phi(a/s)."""
    r = cross / (sigma_f * sigma_v)
    s = sigma_v * math.sqrt(1.0 - r * r)

    def given(f):
        a = r * sigma_v / sigma_f * f
        return abs(f) * (a * (1 - 2 * stats.norm.cdf(-a / s)) + 2 * s * stats.norm.pdf(a / s)) * stats.norm.pdf(f, 0, sigma_f)
    return integrate.quad(given, -12 * sigma_f, 12 * sigma_f, limit=200, points=[0.0])[0]


@pytest.mark.parametrize("r", [-0.8, 0.0, 0.3, 0.95])
def test_mean_power_is_the_gaussian_mean_of_the_product(r):
    sigma_f, sigma_v = 900.0, 0.12
    assert ex.mean_power(sigma_f ** 2, sigma_v ** 2, r * sigma_f * sigma_v) == pytest.approx(
        _conditional_quadrature(sigma_f, sigma_v, r * sigma_f * sigma_v), rel=1e-7)
    assert ex.mean_power(-1e-18, sigma_v ** 2, 0.0) == 0.0  # a mean square rounded below 0: no force


def test_a_corner_power_is_one_value_per_kind_of_moment():
    from sim.analysis.stationary_sampled import corner_power

    omega = np.array([3.0, 10.0, 40.0])
    force = (np.array([100 + 20j, 50 - 5j, 8 + 1j]), np.array([30 - 2j, 10 + 4j, 1 - 1j]))
    travel = (np.array([0.01 - 0.002j, 0.004j, 0.001 + 0j]), np.array([0.002 + 0j, -0.001j, 0.0002 + 0j]))

    def one(i, k):
        return float(np.sum(np.real(i[0] * np.conj(k[0]) + i[1] * np.conj(k[1]))))

    velocity = tuple(1j * omega * h for h in travel)
    single = corner_power(one, force, travel, omega)
    assert single == ex.mean_power(one(force, force), one(velocity, velocity), one(force, velocity)) > 0.0
    assert corner_power(lambda i, k: (one(i, k), 4.0 * one(i, k)), force, travel, omega) == (single, 4.0 * single)


def test_every_bus_route_takes_the_power_from_the_one_helper(monkeypatch):
    """The bus's sampled lines, its continuous lines (stationary_power) and the design's band integral (continuous
    and sampled) all go through ``mean_power``: with it replaced, each gives the replacement's value."""
    from sim.analysis.stationary_power import exact_corner_power
    from sim.analysis.stationary_sampled import exact_bus_sampled
    from sim.design.bus import BusContext
    from sim.design.families import FAMILIES

    config = load_config(None, ["run.vehicle=half_bus", "simulation.duration_s=5", "actuator.force_limit_n=null"])
    context = BusContext.of(load_config(), "half_bus")
    values = FAMILIES["skyhook"].defaults(load_config())
    monkeypatch.setattr(ex, "mean_power", lambda force_square, velocity_square, cross: 1234.5)
    for kind in ("generator", "expected"):
        assert exact_bus_sampled(config, 0, "skyhook")[kind]["fl_mean_actuator_power_w"] == 1234.5
    assert set(exact_corner_power(config, 0, "skyhook")["rl"].values()) == {1234.5}
    for sampled in (False, True):
        found = context.evaluate(FAMILIES["skyhook"], values, [ex.Road("C", 20.0)], (ex.POWER,), sampled=sampled)[0]
        assert found[ex.POWER] == 2 * 1234.5  # summed over the half bus's two corners
