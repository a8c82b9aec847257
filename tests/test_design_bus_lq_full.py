"""The full bus's LQ limit, a delay line per track (sim/design/bus_lq_full.py, issue 22), at 60 m/s (m = 100)."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from scipy.integrate import simpson

from controllers.full_lqr import FullLQRParams, lqr_gain, modal_references
from sim.design import bus_lq as bl
from sim.design import bus_lq_full as bf
from sim.design import exact as ex

PERIOD, SPEED = 0.001, 60.0


@functools.lru_cache(maxsize=None)
def vehicle(name: str):
    from models.vehicle import from_bus
    from sim.config import load_config
    from sim.suite.vehicles import bus_parameters

    return from_bus(bus_parameters(load_config(), name))


def test_on_coherent_tracks_the_full_bus_is_two_half_buses():
    """One line for both tracks: no roll, no warp; the full bus's cost terms are the half bus's twice over."""
    p = FullLQRParams()
    half = bl.line_model(vehicle("half_bus"), p, SPEED, PERIOD)
    full = bf.full_line_model(vehicle("full_bus"), p, SPEED, PERIOD, coherent=True)
    best_half, best_full = bl.optimum(half)[0], bl.optimum(full)[0]
    assert best_full == pytest.approx(2.0 * best_half, rel=1e-8)
    assert bl.law_cost(full, bl.padded(full, lqr_gain(vehicle("full_bus"), p))) == pytest.approx(
        2.0 * bl.vehicle_law_cost(half, lqr_gain(vehicle("half_bus"), p)), rel=1e-8)


def test_the_independent_tracks_bound_and_the_laws_above_it():
    p = FullLQRParams()
    model = bf.full_line_model(vehicle("full_bus"), p, SPEED, PERIOD)
    best, gain = bl.optimum(model)
    assert bl.law_cost(model, gain) == pytest.approx(best, rel=1e-8)
    for law in (lqr_gain(vehicle("full_bus"), p), bf.skyhook_gain(vehicle("full_bus"), 18400.0),
                bf.skyhook_gain(vehicle("full_bus"), 3000.0), np.zeros((4, model.states))):
        assert bl.law_cost(model, bl.padded(model, law)) > best


def test_the_passive_bus_on_independent_tracks_is_the_frequency_routes():
    """An independent route to the two lines and the warp: the project's sampled-loop responses to each track
    (sim.analysis.stationary_sampled.track_responses: true coordinates, the delay as a phase), integrated over
    the white road's height spectrum Gd(n0) n0^2 v / f^2, the tracks independent. The held road lacks the content
    above the control rate (-0.14 %, the half bus's -0.15 %); with the warp left out of the model it is -0.73 %."""
    from sim.analysis.stationary_sampled import bus_plant, sampled_law, track_responses
    from sim.config import load_config

    config = load_config(None, ["run.vehicle=full_bus"])
    plant, _ = bus_plant(config, "full_bus")
    law, _ = sampled_law(config, "passive", plant.vehicle)
    frequency = np.geomspace(1e-3, 1e4, 40001)
    left, right = track_responses(plant, law, frequency, SPEED)
    height = ex.class_gd_m3("C") * ex.N0_CYCLES_M**2 * SPEED / frequency**2
    p = FullLQRParams()
    terms = list(zip(("Z_acc", "pitch_acc", "roll_acc"), modal_references(vehicle("full_bus"), p)))
    terms += [(f"{base}_{c}", ref) for base, ref in (("suspension_travel", p.travel_ref_m),
                                                     ("tyre_deflection", p.tyre_ref_m)) for c in ("fl", "fr", "rl", "rr")]
    continuous = sum(simpson((np.abs(left[name]) ** 2 + np.abs(right[name]) ** 2) * height * frequency,
                             x=np.log(frequency)) / ref**2 for name, ref in terms)
    model = bf.full_line_model(vehicle("full_bus"), p, SPEED, PERIOD)
    held = bl.law_cost(model, np.zeros((4, model.a.shape[0])))
    assert -3e-3 < held / continuous - 1.0 < -5e-4
