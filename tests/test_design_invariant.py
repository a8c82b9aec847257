"""The invariant point (Hedrick & Butsuen 1990, sim.design.invariant): with c2 = 0 the body
acceleration per metre of road at sqrt(k2/m2)/(2 pi) is k2/m1, the passive bus's, for every linear
controller, to 1e-9; a little off that frequency, or with Table 1's c2, it is not."""

import dataclasses
import math

import pytest

from sim.config import load_config
from sim.design import invariant as iv

CONFIG = load_config()
OTHER = CONFIG.replace(plant=dataclasses.replace(CONFIG.plant, m2=410.0, k2=640000.0, m1=2900.0))


@pytest.mark.parametrize("config", [CONFIG, OTHER], ids=["table1", "another_bus"])
@pytest.mark.parametrize("controller", iv.CONTROLLERS)
def test_every_linear_controller_passes_the_invariant_point_without_tyre_damping(config, controller):
    expected = config.plant.k2 / config.plant.m1
    assert iv.body_acceleration_gain(config, controller, c2=0.0) == pytest.approx(expected, rel=1e-9)


def test_table1_puts_the_point_at_6_29_hz():
    assert iv.tyre_only_hz(CONFIG.plant) == pytest.approx(math.sqrt(500000.0 / 320.0) / (2 * math.pi))
    assert round(iv.tyre_only_hz(CONFIG.plant), 2) == 6.29


@pytest.mark.parametrize("controller", ["skyhook", "pid", "lqr"])
def test_off_the_point_or_with_tyre_damping_the_controllers_differ(controller):
    f_t = iv.tyre_only_hz(CONFIG.plant)
    passive = iv.body_acceleration_gain(CONFIG, "passive", 0.0, 1.05 * f_t)
    assert abs(iv.body_acceleration_gain(CONFIG, controller, 0.0, 1.05 * f_t) / passive - 1) > 1e-3
    damped = iv.body_acceleration_gain(CONFIG, "passive")
    assert abs(iv.body_acceleration_gain(CONFIG, controller) / damped - 1) > 0.03
