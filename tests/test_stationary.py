"""Exact stationary statistics on the ISO road the generator drives, against 600-s MuJoCo runs."""

import time

import numpy as np
import pytest

from sim import lyapunov
from sim.analysis import stationary
from sim.config import load_config
from sim.roads.iso8608 import class_gd_m3, iso_psd_m3, sinusoid_profile
from sim.suite.fast_episode import run_fast_episode

CONFIG = load_config(None, ["actuator.force_limit_n=null", "run.road=iso", "simulation.duration_s=600"])


def test_the_lines_are_those_the_generator_sums():
    road = stationary.IsoRoad("C", 20.0, 400.0)
    n, gd = road.lines()
    profile = sinusoid_profile(lambda x: iso_psd_m3(x, "C"), road.band_cycles_m, road.length_m,
                               np.random.RandomState(3))
    assert np.mean(profile.c0**2) == pytest.approx(np.sum(gd) / road.length_m, rel=1e-9)
    assert n[0] >= 0.011 and n[-1] <= 2.83 and np.allclose(np.diff(n), 1 / 400.0)



@pytest.mark.parametrize("controller", ["passive", "skyhook", "pd"])
def test_one_stations_response_through_the_reference_is_appendix_a_by_python_control(controller):
    """station_responses (the reference's equations, any vehicle) on one station: the body's
    acceleration, the travel and the tyre deflection per metre of road are those of Appendix A's
    closed loop built with python-control (sim.analysis.frequency.reference_response)."""
    from models.vehicle import from_plant
    from sim.analysis import frequency as fr
    from sim.suite.episode import build_controller

    f = np.array([0.3, 1.1, 4.0, 11.0, 35.0])
    law = build_controller(CONFIG, controller)
    from sim.analysis.frequency_reference import reference_response

    expected = reference_response(CONFIG.plant, law, f)
    h, _ = stationary.station_responses(from_plant(CONFIG.plant), f,
                                        None if controller == "passive" else fr.linear_form(law, sampled=False))
    heave, wheel = h[:, 0, 0], h[:, 1, 0]
    omega = 2 * np.pi * f
    for name, value in (("body_acc", -omega**2 * heave), ("suspension_travel", heave - wheel),
                        ("tyre_deflection", wheel - 1.0)):
        np.testing.assert_allclose(value, expected[name], rtol=1e-9, err_msg=name)

def test_the_road_length_follows_the_run():
    assert stationary.IsoRoad.from_config(CONFIG).length_m == pytest.approx(20.0 * 600 + 5.0)


def test_the_filtered_noise_of_sim_lyapunov_is_not_the_generated_road():
    """The first-order shaping filter's corners take 3.4 % off the passive body acceleration of the real road."""
    exact = stationary.exact_for_config(CONFIG, "passive")["generator"]["rms_body_acc_m_s2"]
    filtered = lyapunov.stationary_rms(CONFIG.plant, np.zeros(4), lyapunov.ShapingFilter(class_gd_m3("C"), 20.0))
    assert 0.02 < exact / filtered["body_acc_m_s2"] - 1 < 0.05


@pytest.mark.slow
@pytest.mark.parametrize("name", ["passive", "skyhook", "lqr"])
def test_a_600_s_run_is_within_1_percent_of_the_exact_value(name):
    """One 600-s episode each (about 12 s on a quiet 2-core machine, 35 s under load)."""
    exact = stationary.exact_for_config(CONFIG, name)
    started = time.perf_counter()
    result = run_fast_episode(CONFIG, name, "iso", 0)
    elapsed = time.perf_counter() - started
    assert result.ok
    for metric in stationary.METRIC_NAMES:
        if name == "passive" and metric == "rms_force_n":
            assert result.metrics[metric] == 0.0
            continue
        assert result.metrics[metric] == pytest.approx(exact["generator"][metric], rel=0.01), metric
        assert exact["ideal"][metric] == pytest.approx(exact["generator"][metric], rel=0.002), metric
    print(f"{name}: 600-s episode in {elapsed:.1f} s")
