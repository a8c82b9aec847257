"""python -m sim.analysis.nonlinear_effects: its tables are the episodes' own metrics; bad input exit 2."""

from sim.analysis import nonlinear_effects
from sim.config import load_config
from sim.suite.fast_episode import run_fast_episode


def test_a_row_is_the_episode_metrics(monkeypatch):
    monkeypatch.setattr(nonlinear_effects, "ROADS", (("step 0.1 m", "step", 0.5, ()),))
    text = nonlinear_effects.quarter_tables("configs/realistic.yaml", ("passive", "pd"), 1)
    rows = [line for line in text.splitlines() if line.startswith("| passive") or line.startswith("| pd")]
    assert len(rows) == 2
    metrics = run_fast_episode(load_config("configs/realistic.yaml", ["simulation.duration_s=0.5"]), "passive",
                               "step").metrics
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    assert cells[1] == f"{metrics['airborne_count']:.0f}" and cells[3] == f"{metrics['stop_hits']:.0f}"
    assert cells[5] == f"{1000 * metrics['peak_deflection_m']:.1f}"
    assert cells[8] == f"{metrics['peak_dynamic_tyre_force_n']:,.0f}"


def test_bad_seeds_is_one_line_and_exit_2(capsys):
    assert nonlinear_effects.main(["--seeds", "0"]) == 2
    assert nonlinear_effects.main(["--part", "wheel"]) == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 2 and "--seeds" in lines[0] and "--part" in lines[1]
