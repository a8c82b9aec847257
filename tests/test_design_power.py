"""The design objective mean_actuator_power_w, mean(|F (Y1' - Y2')|) as sim.analysis.comfort computes it, from
the stationary covariance of F and the suspension velocity: the Gaussian E|X Y| against samples, the closed
form's cross term against Simpson quadrature of the frequency response, the white-velocity road's Lyapunov
value against the wide band, and the simulated value against both (tests/test_design_cli.py, slow); on the half
and full bus (the corners' sum) against the second-order equations on a road's lines, against the quarter bus's
closed form on one station, and against a simulated full bus."""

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


BUS_BASE = ["run.road=iso", "actuator.force_limit_n=null", "simulation.duration_s=600"]  # lines 1/12 000 m apart


def _bus_power_by_lines(config, controller):
    """The corners' summed power by sim.analysis.stationary_power: M, C, K solved per line of a 600-s road."""
    from sim.analysis.stationary_power import exact_corner_power

    return sum(c["expected_mean_actuator_power_w"] for c in exact_corner_power(config, controller=controller).values())


@pytest.mark.parametrize("vehicle, family", [
    ("full_bus", "skyhook"),
    pytest.param("full_bus", "pid", marks=pytest.mark.slow),  # each ~1.5 s loaded (pyproject.toml markers)
    pytest.param("full_bus", "lqr", marks=pytest.mark.slow),
    pytest.param("full_bus", "full_lqr", marks=pytest.mark.slow),
    pytest.param("half_bus", "hybrid", marks=pytest.mark.slow)])
def test_the_bus_power_is_the_stationary_lines_value(vehicle, family):
    """Two routes for the sum over corners of E|F_c v_c|: the design's first-order loop on 1 001 log-spaced
    frequencies of the ideal spectrum (sim.design.bus), and the second-order equations on one 600-s road's
    lines summed k / L (sim.analysis.stationary_power). Measured: skyhook 4.8e-4, PID 3.6e-6, LQR 4.1e-4,
    full_lqr 2.5e-4, hybrid 8.1e-5 (the line sum's spacing, as the RMS values' 4.3e-4 in test_design_bus.py)."""
    from sim.design.bus import BusContext
    from sim.design.families import FAMILIES

    config = load_config(None, [*BUS_BASE, f"run.vehicle={vehicle}"])
    spec = FAMILIES[family]
    got = BusContext.of(config, vehicle).evaluate(spec, spec.defaults(config), [ex.Road("C", 20.0)], (ex.POWER,))[0]
    assert got[ex.POWER] == pytest.approx(_bus_power_by_lines(config, spec.controller), rel=1e-3)
    assert got[ex.POWER] > 100.0  # watts over four (two) corners, not a vanishing term


def test_the_bus_power_on_one_station_is_the_quarter_bus_closed_form():
    """The bus's rows and cross-spectral integral laid on a one-station vehicle (the quarter bus: one track, no
    rear wheel) against the quarter bus's pole-residue closed form (sim.design.exact.band_cross)."""
    import types

    from sim.design.bus import BusContext
    from sim.design.families import FAMILIES, Context

    bus = BusContext(CONFIG, "quarter_bus", types.SimpleNamespace(wheelbase_m=1.0, track_m=1.0), PLANT, {}, {"": STATIC})
    quarter = Context.of(CONFIG)
    for family in ("skyhook", "hybrid", "pid", "lqr"):
        spec = FAMILIES[family]
        for road in (ex.Road("C", 20.0), ex.Road("B", 10.0)):
            got = bus.evaluate(spec, spec.defaults(CONFIG), [road], (ex.POWER,))[0][ex.POWER]
            closed = quarter.evaluate(spec, spec.defaults(CONFIG), [road], (ex.POWER,))[0][ex.POWER]
            assert got == pytest.approx(closed, rel=1e-9), (family, road.label)  # measured: within 3e-12


def test_the_bus_power_is_summed_over_the_corners_and_zero_when_passive():
    from sim.design.bus import BusContext
    from sim.design.families import FAMILIES

    config = load_config(None, [*BUS_BASE, "run.vehicle=full_bus"])
    context = BusContext.of(config, "full_bus")
    spec = FAMILIES["skyhook"]
    plant, law = context.design(spec, spec.defaults(config))
    (a, b, c, d), (kx, kz, kr) = fr.continuous_loop(plant, fr.as_law(plant, law))
    corners = context.corner_powers(a, b, context._power_rows(plant, a, b, c, d, np.hstack([kx, kz]), kr),
                                    ex.Road("C", 20.0))
    total = context.evaluate(spec, spec.defaults(config), [ex.Road("C", 20.0)], (ex.POWER,))[0][ex.POWER]
    assert len(corners) == 4 and min(corners) > 0.1 * max(corners)  # every corner spends
    assert total == pytest.approx(sum(corners), rel=1e-12) and total > 1.5 * max(corners)
    assert context.evaluate(FAMILIES["passive"], FAMILIES["passive"].defaults(config), [ex.Road("C", 20.0)],
                            (ex.POWER,))[0][ex.POWER] == 0.0


def test_a_bus_study_takes_the_power_objective(tmp_path):
    path = tmp_path / "bus.yaml"
    path.write_text("vehicle: full_bus\nroads: [{road_class: C, speed_m_s: 20.0}]\n"
                    "objectives: [wk_rms_body_acc_m_s2, mean_actuator_power_w]\n"
                    "families: {skyhook: {c_sky: [100.0, 100000.0]}}\n")
    assert load_study(path).objectives == ("wk_rms_body_acc_m_s2", ex.POWER)


@pytest.mark.slow  # ~25 s loaded: 12 designs, then one full-bus design simulated for 3 x 60 s
@pytest.mark.usefixtures("small_lq_sweep")  # the LQ sweep cut: not this test's subject (tests/design_support.py)
def test_a_full_bus_front_points_simulated_power_holds_its_exact_value(tmp_path):
    """The corners' summed mean(|F (Y1' - Y2')|) of sim.suite.fast_episode's full bus (3 seeds x 60 s, the metrics'
    own per-corner values summed) against the 1 kHz loop on each seed's road lines (sim.analysis.stationary_sampled)
    and the search's value on the ideal spectrum. Measured (with the continuous loop on the seeds' lines, before the
    bus had a sampled value): 409.3 W simulated (95 % CI +- 29), 419.2 W on the seeds' lines (-2.4 %), 420.9 W exact
    (-2.8 %): short, as every simulated power of configs/design/full_power.yaml
    (-0.5 to -4.9 %), by the start-up transient of a 60-s run from rest (docs/design.md)."""
    import pandas as pd

    from sim.design import __main__ as design

    study = tmp_path / "study.yaml"
    study.write_text("name: buspower\nvehicle: full_bus\nroads: [{road_class: C, speed_m_s: 20.0}]\n"
                     "objectives: [wk_rms_body_acc_m_s2, mean_actuator_power_w]\n"
                     "families: {skyhook: {c_sky: [1000.0, 100000.0]}}\n"
                     "search: {trials: 12, population: 6, seed: 1}\nverify: {points: 1, seeds: 3, duration_s: 60.0}\n")
    out = tmp_path / "out"
    assert design.main([str(study), "--out", str(out), "--quiet", "--no-plots", "--workers", "1"]) == 0
    rows = pd.read_parquet(out / "verification.parquet").set_index("objective")
    power = rows.loc[ex.POWER]
    fronts = pd.read_parquet(out / "fronts.parquet")
    assert power["exact"] == pytest.approx(fronts[ex.POWER].iloc[0], rel=1e-12) and power["exact"] > 100.0
    assert power["sampled_exact"] == pytest.approx(power["exact"], rel=0.02)  # the seeds' lines: within 1-2 %
    assert power["inside"] and -0.05 < power["sim_over_sampled"] < 0.005, power
    assert -0.05 < power["sim_over_exact"] < 0.005, power
