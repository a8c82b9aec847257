"""A design study on the nonlinear plant (a nonlinear.* switch of its config on): no family is evaluated by the
linear exact statistics; every design is simulated (sim.design.simulated), and the output says so."""

import textwrap

from sim.design import __main__ as design
from sim.design.families import FAMILIES, context_for
from sim.design.search import score
from sim.design.simulated import episode_objectives, is_simulated
from sim.design.study import load_study

_STUDY = """
name: tinynl
base_config: {base}
roads: [{{road_class: D, speed_m_s: 20.0}}]
objectives: [wk_rms_body_acc_m_s2, rms_suspension_travel_m]
constraints: {{}}
families:
  passive: {{c1: [1000.0, 20000.0]}}
search: {{trials: 2, population: 2, seed: 0}}
verify: {{points: 0, seeds: 1, duration_s: 8.0}}
"""


def _study(tmp_path, switches="bump_stops: true\n  tyre_liftoff: true", road=None):
    base = tmp_path / "plant.yaml"
    base.write_text(f"nonlinear:\n  {switches}\n" if switches else "{}\n")
    path = tmp_path / "study.yaml"
    text = textwrap.dedent(_STUDY).format(base=base)
    path.write_text(text if road is None else text.replace("speed_m_s: 20.0}]", road))
    return path


def test_an_exact_family_on_the_nonlinear_plant_is_simulated(tmp_path):
    """The passive family (exact on the linear plant) scores its MuJoCo run on the nonlinear plant: the
    episode's own metrics, which differ from the same road's run on the linear plant; the same file on the linear
    plant is evaluated exactly."""
    study = load_study(_study(tmp_path))
    assert study.nonlinear == ("tyre_liftoff", "bump_stops") and is_simulated(study, "passive")
    values = {"c1": 350.0, "k1": study.config.plant.k1}
    got = score(context_for(study), study, "passive", values)["objectives"]
    run = episode_objectives(study, "passive", values, study.roads[0], 0)
    for name in ("wk_rms_body_acc_m_s2", "rms_suspension_travel_m", "rms_tyre_load_ratio"):
        assert got[name] == run[name], name
    linear_study = load_study(_study(tmp_path, switches=""))  # the same file on the linear plant: exact
    assert linear_study.nonlinear == () and not is_simulated(linear_study, "passive")
    exact = score(context_for(linear_study), linear_study, "passive", values)["objectives"]
    assert exact == {**exact, **context_for(linear_study).evaluate(FAMILIES["passive"], values, linear_study.roads,
                                                                   tuple(exact))[0]}
    linear_run = episode_objectives(linear_study, "passive", values, study.roads[0], 0)  # the same road, linear plant
    # ISO D at 20 m/s lifts the wheel: measured 0.0468 m RMS travel on the nonlinear plant, 0.0419 on the linear
    assert abs(got["rms_suspension_travel_m"] / linear_run["rms_suspension_travel_m"] - 1.0) > 0.05


def test_the_output_says_it_is_simulated_and_draws_no_lq_front(tmp_path, capsys):
    out = tmp_path / "out"
    assert design.main([str(_study(tmp_path)), "--out", str(out), "--quiet", "--no-plots"]) == 0
    summary = (out / "summary.md").read_text()
    assert "Nonlinear plant (nonlinear.tyre_liftoff, nonlinear.bump_stops): every family is searched on " \
           "simulation alone" in summary
    assert "LQ front: none (the plant is nonlinear" in summary and "passive bus (Table 1, simulated)" in summary
    assert (out / "lq_front.csv").read_text().strip() == ""
    assert "every family is searched on simulation alone" in capsys.readouterr().err


def test_the_white_velocity_road_on_the_nonlinear_plant_is_refused_in_one_line(tmp_path, capsys):
    path = _study(tmp_path, road="speed_m_s: 20.0, band_cycles_m: null}]")
    assert design.main([str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "(white velocity) cannot be simulated, as passive is" in err
    assert not (tmp_path / "o").exists()
