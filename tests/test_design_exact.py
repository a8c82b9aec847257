"""sim.design.exact against independent routes: Simpson quadrature of the frequency response, the
Lyapunov equation on the white-velocity road, and the sampled loop of sim.analysis.stationary."""

import math

import numpy as np
import pytest
from scipy.integrate import simpson

import controllers
from models.vehicle import from_plant
from sim.analysis import frequency as fr
from sim.analysis.metrics import static_tyre_load_n
from sim.config import load_config
from sim.design import exact as ex
from sim.roads.iso8608 import iso_psd_m3

CONFIG = load_config()
PLANT = fr.reference_plant(from_plant(CONFIG.plant))
STATIC = static_tyre_load_n(CONFIG.plant)


def _form(name):
    return fr.linear_form(controllers.make(name, 0.001, CONFIG.controllers.get(name), None, where=name))


def _quadrature(form, road_class, speed, waviness, band):
    """Simpson on 40 001 log-spaced points of fr.response (a solve per frequency: no pole-residue form)."""
    n = np.geomspace(*band, 40001)
    f = n * speed
    h = fr.response(PLANT, form, f)
    signals = {"wk_rms_body_acc_m_s2": h["body_acc"] * fr.wk_gain(f), "rms_body_acc_m_s2": h["body_acc"],
               "rms_suspension_travel_m": h["suspension_travel"], "rms_tyre_deflection_m": h["tyre_deflection"],
               "rms_tyre_load_ratio": h["dynamic_tyre_force"] / STATIC, "rms_force_n": h["force"]}
    psd = iso_psd_m3(n, road_class, waviness)
    return {k: math.sqrt(simpson(np.abs(v) ** 2 * psd * n, x=np.log(n))) for k, v in signals.items()}


@pytest.mark.parametrize("name", ["passive", "skyhook", "hybrid", "pid", "lqr"])
@pytest.mark.parametrize("waviness", [2.0, 2.5])
def test_band_integral_matches_quadrature(name, waviness):
    form = _form(name)
    road = ex.Road("C", 20.0, waviness)
    exact = ex.exact_rms(PLANT, form, road, STATIC)
    reference = _quadrature(form, "C", 20.0, waviness, road.band_cycles_m)
    tolerance = 1e-9 if waviness == 2.0 else 1e-5  # closed form vs Simpson; Simpson (4001 points) vs Simpson
    for key, value in reference.items():
        assert exact[key] == pytest.approx(value, rel=tolerance, abs=1e-12), key


@pytest.mark.parametrize("name", ["passive", "skyhook", "pid", "lqr"])
def test_white_velocity_lyapunov_is_the_wide_band_limit(name):
    """The closed form over 1e-6..1e9 rad/s tends to the Lyapunov value (0..infinity) of the same loop
    (the tails: ~1e-9 of the tyre deflection's, whose H_v ~ 1/jw above the wheel hop)."""
    loop = ex.closed_loop(PLANT, _form(name), STATIC, ("rms_suspension_travel_m", "rms_tyre_deflection_m",
                                                       "rms_force_n", "rms_body_acc_m_s2"))
    wide = ex.band_mean_squares(loop, 1e-6, 1e9)
    lyapunov = ex.white_velocity_mean_squares(loop)
    np.testing.assert_allclose(wide, lyapunov, rtol=1e-6, atol=1e-30)


def test_tyre_load_is_unbounded_on_white_velocity():
    """c2 W' goes straight into the tyre force: infinite mean square on a white-velocity road."""
    loop = ex.closed_loop(PLANT, _form("passive"), STATIC, ("rms_tyre_load_ratio",))
    with pytest.raises(ex.UnboundedError, match="rms_tyre_load_ratio"):
        ex.white_velocity_mean_squares(loop)


def test_nearly_repeated_poles_fall_back_to_a_solve_per_frequency(monkeypatch):
    """Without an eigenbasis the band integral is Simpson on direct solves: the same value to 1e-6."""
    form = _form("skyhook")
    road = ex.Road("C", 20.0)
    closed = ex.exact_rms(PLANT, form, road, STATIC)

    def no_basis(loop):
        raise np.linalg.LinAlgError("forced")

    monkeypatch.setattr(ex, "_poles_residues", no_basis)
    fallback = ex.exact_rms(PLANT, form, road, STATIC)
    for key, value in closed.items():
        assert fallback[key] == pytest.approx(value, rel=1e-6), key
