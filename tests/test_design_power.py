"""The design objective mean_actuator_power_w, mean(|F (Y1' - Y2')|) as sim.analysis.comfort computes it, from
the stationary covariance of F and the suspension velocity: the Gaussian E|X Y| against samples, the closed
form's cross term against Simpson quadrature of the frequency response, the white-velocity road's Lyapunov
value against the wide band, and the simulated value against both (tests/test_design_cli.py, slow)."""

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
from sim.design.study import load_study
from sim.roads.iso8608 import iso_psd_m3

CONFIG = load_config()
PLANT = fr.reference_plant(from_plant(CONFIG.plant))
STATIC = static_tyre_load_n(CONFIG.plant)


def _form(name):
    return fr.linear_form(controllers.make(name, 0.001, CONFIG.controllers.get(name), None, where=name))


@pytest.mark.parametrize("r", [-0.8, 0.0, 0.45, 0.95])
def test_gaussian_mean_abs_product_matches_samples(r):
    rng = np.random.default_rng(7)
    x, z = rng.standard_normal((2, 400_000))
    y = r * x + math.sqrt(1.0 - r * r) * z
    sampled = float(np.mean(np.abs(3.0 * x * 0.5 * y)))
    assert ex.gaussian_mean_abs_product(3.0, 0.5, r * 1.5) == pytest.approx(sampled, rel=5e-3)


@pytest.mark.parametrize("name", ["skyhook", "hybrid", "pid", "lqr"])
@pytest.mark.parametrize("waviness", [2.0, 2.5])
def test_power_matches_quadrature_of_the_frequency_response(name, waviness):
    """Simpson on 40 001 points of fr.response: sigma_F, sigma_v (jw x the travel's response) and E[F v]."""
    form = _form(name)
    road = ex.Road("C", 20.0, waviness)
    n = np.geomspace(*road.band_cycles_m, 40001)
    h = fr.response(PLANT, form, n * road.speed_m_s)
    force, rate = h["force"], 2j * math.pi * n * road.speed_m_s * h["suspension_travel"]
    weight = iso_psd_m3(n, "C", waviness) * n
    moment = lambda values: simpson(values * weight, x=np.log(n))  # noqa: E731
    reference = ex.gaussian_mean_abs_product(math.sqrt(moment(np.abs(force) ** 2)),
                                             math.sqrt(moment(np.abs(rate) ** 2)), moment(np.real(force * np.conj(rate))))
    value = ex.exact_rms(PLANT, form, road, STATIC, (ex.POWER,))[ex.POWER]
    assert value == pytest.approx(reference, rel=1e-9 if waviness == 2.0 else 1e-5)
    assert value > 1.0  # watts, not a vanishing term


def test_power_is_zero_for_the_passive_bus():
    assert ex.exact_rms(PLANT, _form("passive"), ex.Road("C", 20.0), STATIC, (ex.POWER,))[ex.POWER] == 0.0


@pytest.mark.parametrize("name", ["skyhook", "pid", "lqr"])
def test_white_velocity_cross_term_is_the_wide_band_limit(name):
    loop = ex.closed_loop(PLANT, _form(name), STATIC, ex.loop_objectives((ex.POWER,)))
    i, k = loop.names.index("rms_force_n"), loop.names.index(ex.POWER)
    wide = ex.band_cross(loop, 1e-6, 1e9, i, k)
    white = ex.road_cross(loop, ex.Road("C", 20.0, band_cycles_m=None), i, k)
    scale = 2.0 * math.pi * 20.0 * 256e-6 * 0.1**2  # road_cross's K for class C (Gd(n0) = 256e-6 m^3)
    assert wide * scale == pytest.approx(white, rel=1e-6)


def test_the_bus_refuses_the_power_objective_in_one_line(tmp_path):
    from sim.errors import ConfigError

    path = tmp_path / "bus.yaml"
    path.write_text("vehicle: full_bus\nroads: [{road_class: C, speed_m_s: 20.0}]\n"
                    "objectives: [wk_rms_body_acc_m_s2, mean_actuator_power_w]\n"
                    "families: {skyhook: {c_sky: [100.0, 100000.0]}}\n")
    with pytest.raises(ConfigError, match="mean_actuator_power_w.*quarter bus's only"):
        load_study(path)


def test_without_an_eigenbasis_the_power_falls_back_to_a_solve_per_frequency(monkeypatch):
    """Nearly repeated poles: the mean squares and the cross term by Simpson on direct solves, the same to 1e-6."""
    road = ex.Road("C", 20.0)
    closed = ex.exact_rms(PLANT, _form("skyhook"), road, STATIC, (ex.POWER,))[ex.POWER]

    def no_basis(loop):
        raise np.linalg.LinAlgError("forced")

    monkeypatch.setattr(ex, "_poles_residues", no_basis)
    assert ex.exact_rms(PLANT, _form("skyhook"), road, STATIC, (ex.POWER,))[ex.POWER] == pytest.approx(closed, rel=1e-6)
