"""The modal skyhook as a design family of the half and full bus (controllers/coupled.py's ``modal_skyhook``: skyhook
on heave, pitch and roll, distributed by pinv of the corner-to-modal map): its exact values against
sim.analysis.stationary's independent route, against the per-corner skyhook it equals with its null gains on a
symmetric bus, a front point's config reproducing its objectives, and the half bus's roll gains refused."""

import re
import textwrap

import pytest

from sim.config import load_config
from sim.design import __main__ as design
from sim.design import exact as ex
from sim.design.bus import BusContext
from sim.design.families import FAMILIES

ROAD = ex.Road("C", 20.0)
BASE = ["run.road=iso", "actuator.force_limit_n=null", "simulation.duration_s=600"]  # lines 1/12 000 m apart


@pytest.mark.parametrize("vehicle, values", [
    ("full_bus", {"c_heave": 150000.0, "k_roll": 300000.0}), ("full_bus", {"c_pitch": 1.5e6, "c_roll": 40000.0}),
    ("half_bus", {"c_heave": 30000.0, "c_pitch": 400000.0})])
@pytest.mark.slow  # 1.5-7 s each (the line sums; loaded): the fast tier is the quick check (pyproject.toml markers)
def test_the_modal_skyhooks_design_values_are_the_stationary_modules(vehicle, values, one_two_track_setup):
    """The design's first-order loop on 1 001 frequencies of the ideal spectrum against the second-order
    equations on one 600-s road's lines (sim.analysis.stationary, the 1 kHz digital Wk). Measured on the first:
    Wk 2.3e-5, travel 6.4e-4, tyre load 5e-6, force 1.05e-3 (the line sum's spacing)."""
    from sim.analysis.stationary import exact_corner_rms, exact_seat_rms

    sets = [f"controllers.modal_skyhook.{k}={v}" for k, v in values.items()]
    config = load_config(None, [*BASE, f"run.vehicle={vehicle}", *sets])
    got = BusContext.of(config, vehicle).evaluate(FAMILIES["modal_skyhook"], values, [ROAD])[0]
    seats = exact_seat_rms(config, controller="modal_skyhook")
    corners = exact_corner_rms(config, controller="modal_skyhook")
    assert got["wk_rms_body_acc_m_s2"] == pytest.approx(max(s["expected_wk_rms_m_s2"] for s in seats.values()),
                                                        rel=2e-3)
    for name in ("rms_suspension_travel_m", "rms_tyre_load_ratio", "rms_force_n"):
        assert got[name] == pytest.approx(max(c[f"expected_{name}"] for c in corners.values()), rel=2e-3), name


def test_with_its_null_gains_the_modal_skyhook_is_the_per_corner_skyhook_on_a_symmetric_bus():
    """With the centre of mass at the corners' centre the map's rows are orthogonal, pinv(T) = T' diag(1 / sum
    lever^2), and the null modal gains c_corner x sum lever^2 give F_c = -c_corner Y1_c': the per-corner skyhook
    with c_sky = c_corner (both 18 400 N s/m in the config). Off centre it is not."""
    config = load_config(None, ["run.vehicle=full_bus"])
    assert config.controllers["modal_skyhook"]["c_corner"] == config.controllers["skyhook"]["c_sky"]
    context = BusContext.of(config, "full_bus")
    modal = context.evaluate(FAMILIES["modal_skyhook"], FAMILIES["modal_skyhook"].defaults(config), [ROAD])[0]
    skyhook = context.evaluate(FAMILIES["skyhook"], FAMILIES["skyhook"].defaults(config), [ROAD])[0]
    for name, value in skyhook.items():
        assert modal[name] == pytest.approx(value, rel=1e-9), name
    shifted = load_config(None, ["run.vehicle=full_bus", "bus.cg_x_m=-0.8"])
    context = BusContext.of(shifted, "full_bus")
    modal = context.evaluate(FAMILIES["modal_skyhook"], FAMILIES["modal_skyhook"].defaults(shifted), [ROAD])[0]
    skyhook = context.evaluate(FAMILIES["skyhook"], FAMILIES["skyhook"].defaults(shifted), [ROAD])[0]
    assert abs(modal["rms_force_n"] / skyhook["rms_force_n"] - 1) > 1e-3


_STUDY = """
name: tinymodal
vehicle: full_bus
roads: [{road_class: C, speed_m_s: 20.0}]
objectives: [wk_rms_body_acc_m_s2, rms_force_n]
families:
  modal_skyhook: {c_heave: [10000.0, 500000.0], k_roll: [0.0, 500000.0]}
search: {trials: 12, population: 6, seed: 1}
verify: {points: 0}
"""


@pytest.mark.slow  # ~5 s loaded: a search of 12 designs
@pytest.mark.usefixtures("small_lq_sweep")  # the LQ sweep cut: not this test's subject (tests/design_support.py)
def test_a_modal_front_points_config_reproduces_its_objectives(tmp_path):
    import pandas as pd

    study = tmp_path / "study.yaml"
    study.write_text(textwrap.dedent(_STUDY))
    out = tmp_path / "out"
    assert design.main([str(study), "--out", str(out), "--quiet", "--no-plots"]) == 0
    fronts = pd.read_parquet(out / "fronts.parquet")
    assert len(fronts) >= 2 and set(fronts["family"]) == {"modal_skyhook"}
    k = len(fronts) - 1
    config = load_config(out / "configs" / f"modal_skyhook_{k:03d}.yaml")
    assert config.run.controller == "modal_skyhook"
    assert config.controllers["modal_skyhook"]["c_heave"] == fronts.iloc[k]["param_c_heave"]
    spec = FAMILIES["modal_skyhook"]
    again = BusContext.of(config, "full_bus").evaluate(spec, spec.defaults(config), [ROAD])[0]
    for objective in ("wk_rms_body_acc_m_s2", "rms_force_n", "rms_suspension_travel_m"):
        assert again[objective] == pytest.approx(fronts.iloc[k][objective], rel=1e-12), objective


@pytest.mark.parametrize("old, new, pattern", [
    ("vehicle: full_bus", "vehicle: half_bus", r"families\.modal_skyhook\.k_roll: .* is a roll gain: the half bus has "
                                               r"no roll"),
    ("vehicle: full_bus", "vehicle: quarter_bus", r"families: 'modal_skyhook' is a whole-vehicle controller"),
    ("k_roll: [0.0, 500000.0]", "k_rol: [0.0, 500000.0]", r"families\.modal_skyhook\.k_rol: unknown key"),
])
def test_a_bad_modal_study_is_one_line_and_exit_2(tmp_path, capsys, old, new, pattern):
    study = tmp_path / "study.yaml"
    study.write_text(textwrap.dedent(_STUDY).replace(old, new))
    assert design.main([str(study), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and re.search(pattern, err), err
