"""Exact stationary RMS of each seat's vertical acceleration on the two-track ISO road, against MuJoCo runs."""

import time

import numpy as np
import pytest

from sim.analysis import seats
from sim.analysis.stationary import CORNER_METRICS, exact_corner_rms, exact_seat_rms
from sim.config import load_config
from sim.suite.fast_episode import run_fast_bus_episode

BASE = ["run.road=iso", "actuator.force_limit_n=null"]


def test_identical_tracks_make_the_full_bus_the_half_bus():
    seat = ["bus.seats=[{name: a, x_m: 4.0, y_m: 0.0}, {name: b, x_m: -5.0, y_m: 0.0}]",
            "roads.iso.coherence_model=identical", "simulation.duration_s=60"]
    full = exact_seat_rms(load_config(None, [*BASE, *seat, "run.vehicle=full_bus"]))
    half = exact_seat_rms(load_config(None, [*BASE, *seat[::2], "run.vehicle=half_bus"]))  # one track: no coherence
    for name in ("a", "b"):
        for key, value in full[name].items():
            assert value == pytest.approx(half[name][key], rel=1e-9)
        assert full[name]["rms_m_s2"] == pytest.approx(full[name]["expected_rms_m_s2"], rel=1e-12)


def test_less_coherence_heaves_less_and_rolls_more():
    def mean_square(model, y):
        config = load_config(None, [*BASE, "run.vehicle=full_bus", "simulation.duration_s=60",
                                    f"bus.seats=[{{name: s, x_m: 0.0, y_m: {y}}}]", f"roads.iso.coherence_model={model}"])
        return exact_seat_rms(config)["s"]["expected_rms_m_s2"] ** 2

    centre = {m: mean_square(m, 0.0) for m in ("identical", "isotropic", "independent")}
    roll = {m: mean_square(m, 1.0) - centre[m] for m in centre}  # what 1 m off the centre line adds
    assert centre["identical"] > centre["isotropic"] > centre["independent"]
    assert abs(roll["identical"]) < 1e-12 * centre["identical"] and 0 < roll["isotropic"] < roll["independent"]


@pytest.mark.slow
@pytest.mark.parametrize("name, seconds", [("skyhook", 60.0), ("lqr", 60.0), ("pd", 60.0), ("passive", 600.0)])
def test_a_long_run_is_within_2_percent_of_the_exact_value_at_every_seat_and_corner(name, seconds):
    """One episode (skyhook, LQR, PD 60 s, about 4 s each on a quiet machine, 9 s under load; passive 600 s,
    about 36 s quiet: its body modes, damping ratio 0.02, take 9 to 13 s to build up from rest, so a short
    run falls short): every seat's acceleration, every corner's travel, tyre load and force from the same
    run. The exact values leave the 1 kHz sampling out (continuous controllers)."""
    config = load_config(None, [*BASE, "run.vehicle=full_bus", f"simulation.duration_s={seconds}"])
    exact = exact_seat_rms(config, controller=name)
    corners = exact_corner_rms(config, controller=name)
    start = time.perf_counter()
    result = run_fast_bus_episode(config, name, "iso", config.run.seed)
    print(f"{name}: {seconds:g}-s full-bus episode in {time.perf_counter() - start:.1f} s")
    assert result.ok
    for seat, (x, y) in seats.seat_positions_m(config).items():
        rms = float(np.sqrt(np.mean(seats.seat_acceleration(result.trace, x, y) ** 2)))
        assert rms == pytest.approx(exact[seat]["rms_m_s2"], rel=0.02), seat
        assert result.metrics[f"seat_{seat}_wk_rms_m_s2"] == pytest.approx(exact[seat]["wk_rms_m_s2"], rel=0.02)
    for corner, values in corners.items():
        for metric in CORNER_METRICS:
            if metric == "rms_force_n" and name == "passive":
                assert values[metric] == 0.0 and result.metrics[f"{corner}_{metric}"] == 0.0
                continue
            assert result.metrics[f"{corner}_{metric}"] == pytest.approx(values[metric], rel=0.02), (corner, metric)


def test_the_linear_forms_loop_is_the_skyhook_damping():
    from models.vehicle import from_bus
    from sim.analysis.stationary import skyhook_responses, station_responses
    from sim.analysis.frequency import LinearController
    from sim.suite.vehicles import bus_parameters

    vehicle = from_bus(bus_parameters(load_config(None, ["run.vehicle=full_bus"])))
    f = np.array([0.5, 1.3, 7.0])
    h, g = station_responses(vehicle, f, LinearController.static({"body_velocity": -9000.0}))
    assert np.allclose(h, skyhook_responses(vehicle, f, 9000.0), rtol=1e-12, atol=0)
    assert np.allclose(g[:, 0, 0], -9000.0 * 2j * np.pi * f)  # F_fl = -c Y1_fl', Y1_fl = Z - x theta + y phi
