"""sim.design's transient objectives (sim/design/transient.py): the metrics of the step, the bump and the
pothole, each design simulated in the lean loop of sim.run; a front point's objective is what
``python -m sim.run --config`` of its config prints into metrics.json; a design that has not settled is
infeasible; on the bus the worst corner's (the VDV: the worst seat's); bad input one line and exit code 2."""

import json
import re
import textwrap

import pytest

from sim.design import __main__ as design
from sim.design import transient as tr
from sim.design.search import score
from sim.design.families import context_for
from sim.design.study import load_study

_STUDY = """
name: tinybump
roads: [{road: bump, duration_s: 4.0}, {road: pothole, duration_s: 4.0}]
objectives: [peak_deflection_m, vdv_m_s1_75]
families:
  skyhook: {c_sky: [1000.0, 100000.0]}
search: {trials: 6, population: 3, seed: 2}
"""


def _write(tmp_path, text, old="", new=""):
    path = tmp_path / "study.yaml"
    path.write_text(textwrap.dedent(text).replace(old, new) if old else textwrap.dedent(text))
    return path


@pytest.mark.slow  # ~10 s loaded: 6 designs and 3 reference points, each on two roads, then 2 runs of sim.run
def test_a_front_points_objectives_are_what_sim_run_prints_on_its_roads(tmp_path):
    """The front point's config runs its first road (the bump); the same config on --road pothole runs the
    other; each objective is the worse of the two runs' metrics.json values, to the last digit."""
    import pandas as pd

    from sim import run as sim_run

    out = tmp_path / "out"
    assert design.main([str(_write(tmp_path, _STUDY)), "--out", str(out), "--quiet", "--no-plots"]) == 0
    fronts = pd.read_parquet(out / "fronts.parquet")
    assert len(fronts) >= 2 and set(fronts["family"]) == {"skyhook"}
    k = len(fronts) - 1
    config = out / "configs" / f"skyhook_{k:03d}.yaml"
    metrics = {}
    for road in ("bump", "pothole"):
        folder = tmp_path / f"run_{road}"
        assert sim_run.main(["--config", str(config), "--road", road, "--out", str(folder)]) == 0
        metrics[road] = json.loads((folder / "metrics.json").read_text())["metrics"]
    for objective in ("peak_deflection_m", "peak_force_n", "settling_time_s", "vdv_m_s1_75"):
        assert fronts.iloc[k][objective] == max(m[objective] for m in metrics.values()), objective
    assert metrics["bump"]["peak_deflection_m"] != metrics["pothole"]["peak_deflection_m"]  # two roads, two values


def test_a_design_that_has_not_settled_is_infeasible(tmp_path):
    """The passive bus (Table 1, lightly damped) leaves the 2 % band of the bump's height after 3 s; the
    config's skyhook settles in 1.5 s (measured 1.541 s on the bump)."""
    study = load_study(_write(tmp_path, _STUDY, "[{road: bump, duration_s: 4.0}, {road: pothole, duration_s: 4.0}]\n"
                              "objectives: [peak_deflection_m, vdv_m_s1_75]",
                              "[{road: bump, duration_s: 3.0}]\nobjectives: [peak_deflection_m, settling_time_s]"))
    context = context_for(study)
    passive = score(context, study, "passive", {"c1": study.config.plant.c1, "k1": study.config.plant.k1})
    assert passive["stable"] and passive["constraints"] == {tr.SETTLED: 1.0}
    assert passive["objectives"]["settling_time_s"] == 1e9 and 0.05 < passive["objectives"]["peak_deflection_m"] < 0.1
    skyhook = score(context, study, "skyhook", {"c_sky": study.config.controllers["skyhook"]["c_sky"]})
    assert skyhook["constraints"] == {tr.SETTLED: -1.0} and 1.0 < skyhook["objectives"]["settling_time_s"] < 2.0


def test_the_bus_objectives_are_the_worst_corner_and_the_worst_seat():
    """The pothole is under the left track only: the left corners' travel is the larger, and the objective is
    their worst; the VDV is the worst seat's."""
    from models.bus import CORNERS
    from sim.analysis.seats import seat_positions_m
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_bus_episode

    config = load_config(None, ["run.vehicle=full_bus", "run.road=pothole", "simulation.duration_s=3"])
    metrics = run_fast_bus_episode(config, "skyhook", "pothole", 0).metrics
    values = tr.objective_values(metrics, "full_bus", config)
    corners = {c: metrics[f"{c}_peak_deflection_m"] for c in CORNERS["full_bus"]}
    assert values["peak_deflection_m"] == max(corners.values()) and max(corners, key=corners.get) in ("fl", "rl")
    assert min(corners.values()) < 0.9 * max(corners.values())
    assert values["vdv_m_s1_75"] == max(metrics[f"seat_{s}_vdv_m_s1_75"] for s in seat_positions_m(config))


def test_a_mixed_study_scores_the_iso_road_exactly_and_the_bump_by_simulation(tmp_path):
    """Wk RMS on ISO C is the exact stationary value, the constraints the ISO road's; the peak travel the bump's run."""
    from sim.design import exact as ex
    from sim.design.families import FAMILIES

    study = load_study(_write(tmp_path, _STUDY, "roads: [{road: bump, duration_s: 4.0}, {road: pothole, duration_s: 4.0}]\n"
                              "objectives: [peak_deflection_m, vdv_m_s1_75]", "roads: [{road_class: C, speed_m_s: 20.0}, "
                              "{road: bump, duration_s: 4.0}]\nobjectives: [wk_rms_body_acc_m_s2, peak_deflection_m]"))
    values = {"c_sky": 20000.0}
    got = score(context_for(study), study, "skyhook", values)
    exact = context_for(study).evaluate(FAMILIES["skyhook"], values, study.roads, tuple(ex.DESIGN_OBJECTIVES))[0]
    assert got["objectives"]["wk_rms_body_acc_m_s2"] == exact["wk_rms_body_acc_m_s2"]
    assert set(got["constraints"]) == {"travel", "tyre_load", "force"}
    assert got["objectives"]["peak_deflection_m"] == tr.evaluate(study, "skyhook", values)["peak_deflection_m"] > 0.05


@pytest.mark.parametrize("old, new, pattern", [
    ("roads: [{road: bump, duration_s: 4.0}, {road: pothole, duration_s: 4.0}]", "roads: [{road_class: C, speed_m_s: 20.0}]",
     r"objectives: 'peak_deflection_m' is a transient metric: it needs a deterministic road in roads .*ISO road has no"),
    ("objectives: [peak_deflection_m, vdv_m_s1_75]", "objectives: [peak_deflection_m, rms_force_n]",
     r"objectives: 'rms_force_n' is a stationary metric: it needs an ISO road"),
    ("{road: pothole, duration_s: 4.0}", "{road: kerb}", r"roads\[1\]\.road: 'kerb' is not a deterministic road; "
                                                         r"allowed: step, bump, pothole"),
    ("{road: pothole, duration_s: 4.0}", "{road: pothole, duration_s: 0}", r"roads\[1\]\.duration_s: 0 must be > 0"),
    ("{road: pothole, duration_s: 4.0}", "{road: pothole, speed_m_s: 4.0}", r"roads\[1\]\.speed_m_s: unknown key"),
    ("objectives: [peak_deflection_m, vdv_m_s1_75]", "objectives: [peak_deflection_m, peak_travel_m]",
     r"objectives: 'peak_travel_m' is not an objective; allowed: .*peak_deflection_m"),
    ("search:", "constraints: {travel: {}}\nsearch:", r"constraints: .* need an ISO road in roads"),
    ("roads: [{road: bump, duration_s: 4.0}, {road: pothole, duration_s: 4.0}]\nobjectives: [peak_deflection_m, "
     "vdv_m_s1_75]", "roads: [{road_class: C, speed_m_s: 20.0}, {road: bump}]\nobjectives: [rms_force_n]",
     r"roads: 'road: bump' has no objective to simulate"),
])
def test_a_bad_transient_study_is_one_line_and_exit_2(tmp_path, capsys, old, new, pattern):
    code = design.main([str(_write(tmp_path, _STUDY, old, new)), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and re.search(pattern, err), err
    assert not (tmp_path / "out").exists()
