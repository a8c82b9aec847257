"""sim.design on the half and full bus (sim/design/bus.py): its exact values against the independent route of
sim.analysis.stationary (a solve of the second-order equations per line of one run's road, summed over the
lines k / L) and against simulated MuJoCo runs; the study file's bus rules, one line and exit 2."""

import re
import textwrap

import numpy as np
import pytest

from sim.analysis import frequency as fr
from sim.analysis.stationary import exact_corner_rms, exact_seat_rms
from sim.config import load_config
from sim.design import __main__ as design
from sim.design import exact as ex
from sim.design.bus import BusContext
from sim.design.families import FAMILIES

ROAD = ex.Road("C", 20.0)
BASE = ["run.road=iso", "actuator.force_limit_n=null", "simulation.duration_s=600"]  # lines 1/12 000 m apart


def _worst(config, controller):
    seats = exact_seat_rms(config, controller=controller)
    corners = exact_corner_rms(config, controller=controller)
    out = {"wk_rms_body_acc_m_s2": max(s["expected_wk_rms_m_s2"] for s in seats.values()),
           "rms_body_acc_m_s2": max(s["expected_rms_m_s2"] for s in seats.values())}
    for name in ("rms_suspension_travel_m", "rms_tyre_load_ratio", "rms_force_n"):
        out[name] = max(c[f"expected_{name}"] for c in corners.values())
    return out


@pytest.mark.parametrize("vehicle, family", [("full_bus", "passive"), ("full_bus", "skyhook"), ("full_bus", "pid"),
                                             ("full_bus", "lqr"), ("full_bus", "full_lqr"), ("half_bus", "hybrid"),
                                             ("half_bus", "full_lqr")])
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
@pytest.mark.usefixtures("one_two_track_setup")  # seats and corners: one set-up
def test_the_bus_design_values_are_the_stationary_modules_expected_values(vehicle, family):
    """Two routes: the design's eigendecomposition of the first-order closed loop integrated by Simpson on
    2001 log-spaced frequencies with the analogue Wk, and stationary's per-line solve of M, C, K summed on
    the lines k / L with the 1 kHz digital Wk. Measured: within 4.3e-4 with a 600-s road, 2.2e-4 with a
    1200-s one (the line sum's Riemann error halves with the line spacing 1 / L); PID's Wk 2.7e-4 at 1200 s
    (the digital filter against the analogue at the high frequencies PID pushes into the body)."""
    config = load_config(None, [*BASE, f"run.vehicle={vehicle}"])
    spec = FAMILIES[family]
    values = spec.defaults(config)
    got = BusContext.of(config, vehicle).evaluate(spec, values, [ROAD])[0]
    for name, value in _worst(config, spec.controller).items():
        tolerance = 1e-3
        assert got[name] == pytest.approx(value, rel=tolerance, abs=1e-12), name


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
@pytest.mark.usefixtures("one_two_track_setup")  # seats and corners: one set-up
def test_a_changed_passive_suspension_is_every_corners():
    config = load_config(None, [*BASE, "run.vehicle=full_bus"])
    changed = load_config(None, [*BASE, "run.vehicle=full_bus", "plant.c1=6000", "plant.k1=150000"])
    got = BusContext.of(config, "full_bus").evaluate(FAMILIES["passive"], {"c1": 6000.0, "k1": 150000.0}, [ROAD])[0]
    for name, value in _worst(changed, "passive").items():
        assert got[name] == pytest.approx(value, rel=5e-4, abs=1e-12), name
    assert abs(got["wk_rms_body_acc_m_s2"] / _worst(config, "passive")["wk_rms_body_acc_m_s2"] - 1) > 0.1  # it shows


def test_an_unstable_bus_design_is_refused():
    config = load_config(None, [*BASE, "run.vehicle=full_bus"])
    context = BusContext.of(config, "full_bus")
    plant, law = context.design(FAMILIES["pd"], {"kp": 1.0e4, "kd": 1.0e6})
    assert fr.closed_loop_poles(plant, law).real.max() < 0  # stable in continuous time, not at 1 kHz
    assert context.evaluate(FAMILIES["pd"], {"kp": 1.0e4, "kd": 1.0e6}, [ROAD]) is None
    assert context.evaluate(FAMILIES["pd"], {"kp": 1.0e4, "kd": 1.0e5}, [ROAD]) is not None


_STUDY = """
name: tinybus
vehicle: full_bus
roads: [{road_class: C, speed_m_s: 20.0}]
objectives: [wk_rms_body_acc_m_s2, rms_suspension_travel_m]
families:
  skyhook: {c_sky: [1000.0, 100000.0]}
  full_lqr: {travel_ref_m: [0.005, 0.5]}
search: {trials: 12, population: 6, seed: 1}
verify: {points: 0}
"""


@pytest.mark.parametrize("old, new, pattern", [
    ("vehicle: full_bus", "vehicle: truck", r"vehicle: 'truck' is not a vehicle; allowed: quarter_bus, half_bus, "),
    ("vehicle: full_bus", "vehicle: quarter_bus", r"families: 'full_lqr' is a whole-vehicle controller: it needs"),
    ("speed_m_s: 20.0}]", "speed_m_s: 20.0, band_cycles_m: null}]\nconstraints: {}",
     r"roads\[0\]\.band_cycles_m: None must be a band"),
    ("travel_ref_m: [0.005, 0.5]", "travel_ref_m: [0.5, 0.005]", r"full_lqr\.travel_ref_m: .* empty or inverted"),
    ("travel_ref_m:", "travel_rf_m:", r"families\.full_lqr\.travel_rf_m: unknown key"),
])
def test_bad_bus_study_is_one_line_and_exit_2(tmp_path, capsys, old, new, pattern):
    study = tmp_path / "study.yaml"
    study.write_text(textwrap.dedent(_STUDY).replace(old, new))
    code = design.main([str(study), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and re.search(pattern, err), err
    assert not (tmp_path / "out").exists()


def test_the_vehicle_option_is_checked_in_one_line(tmp_path, capsys):
    study = tmp_path / "study.yaml"
    study.write_text(textwrap.dedent(_STUDY))
    assert design.main([str(study), "--vehicle", "bicycle", "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--vehicle 'bicycle': is not a vehicle" in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.slow  # ~6 s loaded: a search of two families
@pytest.mark.usefixtures("small_lq_sweep")  # the LQ sweep cut: not this test's subject (tests/design_support.py)
def test_a_bus_front_points_config_reproduces_its_objectives(tmp_path):
    import pandas as pd

    study = tmp_path / "study.yaml"
    study.write_text(textwrap.dedent(_STUDY).replace("skyhook: {c_sky: [1000.0, 100000.0]}",
                                                     "passive: {c1: [1000.0, 20000.0], k1: [20000.0, 200000.0]}"))
    out = tmp_path / "out"
    assert design.main([str(study), "--out", str(out), "--quiet", "--no-plots"]) == 0
    fronts = pd.read_parquet(out / "fronts.parquet")
    assert set(fronts["family"]) == {"passive", "full_lqr"}
    for family, rows in fronts.groupby("family", sort=False):
        config = load_config(out / "configs" / f"{family}_{len(rows) - 1:03d}.yaml")
        assert config.run.vehicle == "full_bus" and config.run.controller == FAMILIES[family].controller
        spec = FAMILIES[family]
        again = BusContext.of(config, "full_bus").evaluate(spec, spec.defaults(config), [ROAD])[0]
        for objective in ("wk_rms_body_acc_m_s2", "rms_suspension_travel_m", "rms_tyre_load_ratio"):
            assert again[objective] == pytest.approx(rows.iloc[-1][objective], rel=1e-12), (family, objective)


def test_another_vehicle_is_another_study_for_the_output_folder(tmp_path, capsys, monkeypatch):
    """--vehicle changes the study: its trials in study/*.journal are not the other vehicle's (refused without --force)."""
    from sim.design import lq

    for name in ("TRAVEL_REFS_M", "TYRE_REFS_M", "FORCE_REFS_N"):  # the bus's LQ line, 2 designs (its own test's)
        monkeypatch.setattr(lq, name, getattr(lq, name)[:2 if name == "TRAVEL_REFS_M" else 1])
    study = tmp_path / "study.yaml"
    study.write_text(textwrap.dedent(_STUDY).replace("  full_lqr: {travel_ref_m: [0.005, 0.5]}\n", ""))
    out = tmp_path / "out"
    assert design.main([str(study), "--out", str(out), "--quiet", "--no-plots"]) == 0
    assert design.main([str(study), "--vehicle", "half_bus", "--out", str(out), "--quiet"]) == 2
    assert "holds the output of a different study" in capsys.readouterr().err
    assert design.main([str(study), "--vehicle", "full_bus", "--out", str(out), "--quiet", "--no-plots"]) == 0


@pytest.mark.slow  # ~25 s loaded: 24 designs, then one full-bus design simulated for 3 x 60 s
@pytest.mark.usefixtures("small_lq_sweep")  # the LQ sweep cut: not this test's subject (tests/design_support.py)
def test_a_full_bus_front_point_simulated_in_mujoco_holds_its_exact_value(tmp_path):
    import pandas as pd

    study = tmp_path / "study.yaml"
    study.write_text(textwrap.dedent(_STUDY).replace("  full_lqr: {travel_ref_m: [0.005, 0.5]}\n", "").replace(
        "verify: {points: 0}", "verify: {points: 1, seeds: 3, duration_s: 60.0}"))
    out = tmp_path / "out"
    assert design.main([str(study), "--out", str(out), "--quiet", "--no-plots"]) == 0
    rows = pd.read_parquet(out / "verification.parquet")
    assert set(rows["objective"]) == {"wk_rms_body_acc_m_s2", "rms_suspension_travel_m", "rms_tyre_load_ratio",
                                      "rms_force_n"}
    assert rows["inside"].all(), rows[["objective", "exact", "simulated_mean", "ci95_half"]]
    assert (np.abs(rows["sim_over_exact"]) < 0.05).all()
