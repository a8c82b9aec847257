"""The semi-active clipped laws as design families (sim/design/simulated.py): no linear form, so their stationary
objectives are simulated (the lean loop of sim.run, the verification's seeds); a front point's objectives are
what ``python -m sim.run --config`` of its config prints; a clipped law is not the active law it clips."""

import json
import textwrap

import pytest

from sim.design import __main__ as design
from sim.design import exact as ex
from sim.design.families import FAMILIES, context_for
from sim.design.search import score
from sim.design.study import load_study

_STUDY = """
name: tinysa
roads: [{road_class: C, speed_m_s: 20.0}]
objectives: [wk_rms_body_acc_m_s2, rms_force_n]
families:
  sa_skyhook: {c_sky: [1000.0, 100000.0]}
search: {trials: 4, population: 2, seed: 0}
verify: {points: 1, seeds: 1, duration_s: 10.0}
"""


def _study(tmp_path, old="", new=""):
    path = tmp_path / "study.yaml"
    path.write_text(textwrap.dedent(_STUDY).replace(old, new) if old else textwrap.dedent(_STUDY))
    return path


@pytest.mark.slow  # ~8 s loaded: 4 designs and 2 reference points simulated for 10 s, then one sim.run
def test_a_simulated_front_points_objectives_are_what_sim_run_prints(tmp_path):
    import pandas as pd

    from sim import run as sim_run

    out = tmp_path / "out"
    assert design.main([str(_study(tmp_path)), "--out", str(out), "--quiet", "--no-plots"]) == 0
    fronts = pd.read_parquet(out / "fronts.parquet")
    assert set(fronts["family"]) == {"sa_skyhook"}
    assert "sa_skyhook" not in (out / "verification.csv").read_text()  # no exact value to verify against
    k = len(fronts) - 1
    assert sim_run.main(["--config", str(out / "configs" / f"sa_skyhook_{k:03d}.yaml"), "--out", str(tmp_path / "run")]) == 0
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())["metrics"]
    for objective in ex.DESIGN_OBJECTIVES:
        assert fronts.iloc[k][objective] == metrics[objective], objective


def test_the_simulated_value_is_the_mean_over_the_seeds_and_not_the_active_laws(tmp_path):
    """Two seeds of 10 s: the objective is their mean; the clipped skyhook's force is not the active skyhook's
    exact one (measured 789 against 768 N RMS on 60 s in docs/design.md's reference points), nor its comfort."""
    from sim.design.simulated import episode_objectives

    study = load_study(_study(tmp_path, "seeds: 1", "seeds: 2"))
    values = {"c_sky": 18400.0}
    got = score(context_for(study), study, "sa_skyhook", values)
    runs = [episode_objectives(study, "sa_skyhook", values, study.roads[0], seed) for seed in (0, 1)]
    for name in ("wk_rms_body_acc_m_s2", "rms_force_n", "rms_suspension_travel_m", ex.POWER):
        assert got["objectives"][name] == pytest.approx((runs[0][name] + runs[1][name]) / 2, rel=1e-12), name
    assert runs[0]["rms_force_n"] != runs[1]["rms_force_n"]  # two roads
    active = context_for(study).evaluate(FAMILIES["skyhook"], values, study.roads, ex.DESIGN_OBJECTIVES)[0]
    assert abs(got["objectives"]["wk_rms_body_acc_m_s2"] / active["wk_rms_body_acc_m_s2"] - 1) > 0.1
    assert set(got["constraints"]) == {"travel", "tyre_load", "force"} and got["stable"]


@pytest.mark.parametrize("old, new, pattern", [
    ("speed_m_s: 20.0}]", "speed_m_s: 20.0, band_cycles_m: null}]\nconstraints: {}",
     r"roads: 'band_cycles_m: null' \(white velocity\) cannot be simulated, as sa_skyhook is"),
    ("name: tinysa", "name: tinysa\nvehicle: full_bus", r"objectives: 'rms_body_acc_m_s2' has no simulated value"),
])
def test_a_bad_simulated_study_is_one_line_and_exit_2(tmp_path, capsys, old, new, pattern):
    import re

    text = _STUDY.replace(old, new)
    if "full_bus" in new:
        text = text.replace("objectives: [wk_rms_body_acc_m_s2, rms_force_n]", "objectives: [rms_body_acc_m_s2]")
    path = tmp_path / "study.yaml"
    path.write_text(textwrap.dedent(text))
    assert design.main([str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and re.search(pattern, err), err


@pytest.mark.slow  # over ~1.5 s of CPU (pyproject.toml markers; measured warm, 2026-12-24)
def test_an_on_off_family_with_equal_settings_is_the_passive_damper_it_adds(tmp_path):
    """sa_skyhook_onoff with c_on = c_off = 5 000 N s/m is a plain damper beside Table 1's: its simulated
    objectives (one 20-s seed) are those of the passive bus with c1 + 5 000 N s/m on the same road (within 0.5 %:
    the law's force is held over each period, the plant's damper is not; measured 0.03-0.1 % over 30 s); a hard
    setting of 40 000 N s/m raises the Wk figure by half (the switching's jerk: docs/design.md)."""
    import dataclasses

    from sim.design.files import design_config
    from sim.suite.fast_episode import run_fast_episode

    study = load_study(_study(tmp_path, "sa_skyhook: {c_sky: [1000.0, 100000.0]}",
                              "sa_skyhook_onoff: {c_on: [5000.0, 50000.0], c_off: [100.0, 5000.0]}"))
    study = dataclasses.replace(study, verify={**study.verify, "duration_s": 20.0})
    context = context_for(study)
    got = score(context, study, "sa_skyhook_onoff", {"c_on": 5000.0, "c_off": 5000.0})["objectives"]
    damper = {"c1": study.config.plant.c1 + 5000.0, "k1": study.config.plant.k1}
    passive = run_fast_episode(design_config(study, "passive", damper, 0), "passive", "iso", 0).metrics
    for name in ("wk_rms_body_acc_m_s2", "rms_suspension_travel_m", "rms_tyre_load_ratio"):
        assert got[name] == pytest.approx(passive[name], rel=5e-3), name
    hard = score(context, study, "sa_skyhook_onoff", {"c_on": 40000.0, "c_off": 5000.0})["objectives"]
    assert hard["wk_rms_body_acc_m_s2"] > got["wk_rms_body_acc_m_s2"] * 1.3  # switching hard: measured 0.59 against 0.39

def test_an_on_off_study_whose_ranges_allow_c_off_above_c_on_is_refused(tmp_path):
    from sim.errors import ConfigError

    path = _study(tmp_path, "sa_skyhook: {c_sky: [1000.0, 100000.0]}",
                  "sa_skyhook_onoff: {c_on: [5000.0, 50000.0], c_off: [100.0, 8000.0]}")
    with pytest.raises(ConfigError, match=r"families.sa_skyhook_onoff: .* needs c_off <= c_on in every design"):
        load_study(path)
