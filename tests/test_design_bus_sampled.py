"""sim.design.bus_sampled (BusContext.evaluate(..., sampled=True), python -m sim.design.budgets --vehicle full_bus
--sampled): a bus design's values on the 1 kHz loop over the ideal band, each against an independent figure: the
passive bus (nothing sampled) is the continuous loop's, a stiff skyhook is the line sums of a long run's road, the
fast eigenbasis route is the per-frequency solve, and the nine roads' class scaling holds on the sampled loop too."""

import numpy as np
import pytest

from sim.analysis import frequency as fr
from sim.config import load_config
from sim.design import budgets, bus_budgets
from sim.design.bus import BusContext
from sim.design.exact import OBJECTIVES, POWER, Road
from sim.design.families import FAMILIES

CONFIG = load_config()
ROAD = Road("C", 20.0)
ALL = (*OBJECTIVES, POWER)


@pytest.fixture(scope="module")
def full_bus():
    return BusContext.of(CONFIG, "full_bus")


def _values(family, **changes):
    return {**FAMILIES[family].defaults(CONFIG), **changes}


def test_the_passive_bus_on_the_sampled_loop_is_the_continuous_one(full_bus):
    """Nothing is held without a controller: every objective is the continuous loop's to 1e-9, the Wk to 1e-4 (the
    digital filter at 1 kHz against the analogue one)."""
    sampled = full_bus.evaluate(FAMILIES["passive"], _values("passive"), [ROAD], ALL, sampled=True)[0]
    continuous = full_bus.evaluate(FAMILIES["passive"], _values("passive"), [ROAD], ALL)[0]
    for name in ALL:
        rel = 1e-4 if name == "wk_rms_body_acc_m_s2" else 1e-9
        assert sampled[name] == pytest.approx(continuous[name], rel=rel, abs=1e-12), name


def test_a_stiff_skyhook_is_the_line_sums_of_a_long_run_and_not_the_continuous_value(full_bus):
    """c_sky = 1e6: the band integral on the 1 kHz loop is the expected value of a 600-s road's lines
    (``sim.analysis.stationary_sampled``, another sum over other frequencies) to 0.3 %, 15 % below the continuous."""
    from sim.analysis.stationary_sampled import exact_bus_sampled
    from sim.design.verify import bus_worst

    values = _values("skyhook", c_sky=1e6)
    sampled = full_bus.evaluate(FAMILIES["skyhook"], values, [ROAD], OBJECTIVES, sampled=True)[0]
    continuous = full_bus.evaluate(FAMILIES["skyhook"], values, [ROAD], OBJECTIVES)[0]
    config = load_config(None, ["run.vehicle=full_bus", "simulation.duration_s=600", "controllers.skyhook.c_sky=1000000"])
    lines = bus_worst(exact_bus_sampled(config, 0, "skyhook")["expected"], config)
    for name in ("wk_rms_body_acc_m_s2", "rms_suspension_travel_m", "rms_tyre_load_ratio", "rms_force_n"):
        assert sampled[name] == pytest.approx(lines[name], rel=3e-3), name
    assert sampled["wk_rms_body_acc_m_s2"] < 0.87 * continuous["wk_rms_body_acc_m_s2"]


@pytest.mark.parametrize("family, values", [("lqr", {}), ("full_lqr", {}), ("pid", {})])
def test_the_eigenbasis_route_is_the_solve_per_frequency(full_bus, family, values):
    plant, law = full_bus.design(FAMILIES[family], _values(family, **values), sampled=True)
    f = np.geomspace(0.1, 60.0, 50)
    weights = [fr.track_weights(plant.vehicle, stations, f, 20.0) for stations in fr.tracks(plant.vehicle).values()]
    fast = fr.sampled_responses(plant, law, f, weights)
    for w, values_fast in zip(weights, fast):
        slow = fr.response(plant, law, f, weights=w)
        for name, h in slow.items():
            scale = np.max(np.abs(h)) or 1.0
            assert np.max(np.abs(values_fast[name] - h)) <= 1e-9 * scale, name


def test_the_nine_roads_on_the_sampled_loop_are_each_road_s_value(full_bus):
    values = _values("skyhook", c_sky=3e5)
    table = bus_budgets.evaluate(full_bus, "skyhook", values, sampled=True)
    for k, (road_class, speed) in enumerate(budgets.ROADS):
        exact = full_bus.evaluate(FAMILIES["skyhook"], values, [Road(road_class, speed)], budgets.OBJECTIVES,
                                  sampled=True)[0]
        np.testing.assert_allclose(table[k], [exact[o] for o in budgets.OBJECTIVES], rtol=1e-12)


@pytest.mark.parametrize("argv", [["--sampled"], ["--vehicle", "full_bus", "--sampled", "--simulate"],
                                  ["--readme", "--sampled"]])
def test_sampled_without_a_bus_table_is_refused_in_one_line(argv, capsys):
    assert budgets.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--" in err


def test_the_preview_lqr_family_on_the_bus_is_its_sampled_loop_with_every_corners_feed_forward(full_bus):
    """preview_lqr on the full bus (every corner its own scan): the band integral is the expected value of a 600-s
    road's lines through ``exact_bus_sampled`` (the feed-forward assembled per track there too) to 0.1 %; a 1-m
    scan moves every objective (the feed-forward is in the loop), and the study takes the family on the bus."""
    from sim.analysis.stationary_sampled import exact_bus_sampled
    from sim.design.verify import bus_worst

    family = FAMILIES["preview_lqr"]
    values = {name: _values("preview_lqr", preview_m=r) for name, r in (("none", 0.0), ("1 m", 1.0))}
    band = {k: full_bus.evaluate(family, v, [ROAD], OBJECTIVES)[0] for k, v in values.items()}
    config = load_config(None, ["run.vehicle=full_bus", "simulation.duration_s=600", "preview.range_m=1.0"])
    lines = bus_worst(exact_bus_sampled(config, 0, "preview_lqr")["expected"], config)
    for name in ("wk_rms_body_acc_m_s2", "rms_suspension_travel_m", "rms_tyre_load_ratio", "rms_force_n"):
        assert band["1 m"][name] == pytest.approx(lines[name], rel=1e-3), name
        assert abs(band["1 m"][name] / band["none"][name] - 1.0) > 1e-3, name
