"""python -m sim.benchmark: the table, its file, its reproduce commands and one-line user errors."""

import re

import pytest

from sim import benchmark


def test_writes_and_prints_one_row_per_controller_and_scenario(tmp_path, capsys):
    out = tmp_path / "bench"
    code = benchmark.main(["--ctrl", "passive", "skyhook", "lqr", "--duration", "0.3", "--out", str(out)])
    assert code == 0
    text = (out / "benchmark.md").read_text()
    printed = capsys.readouterr().out
    assert text.strip() in printed
    rows = [line for line in text.splitlines() if line.startswith("| ") and "scenario" not in line]
    assert len(rows) == 3 * len(benchmark.SCENARIOS)
    assert all(len(row.split("|")) == len(benchmark.COLUMNS) + 4 for row in rows)
    passive_step = next(row for row in rows if "step" in row and "passive" in row)
    assert "| 0 | 0 | 0 |" in passive_step  # no force, no power
    assert ("python -m sim.run --ctrl all --road iso --set roads.iso.road_class=D --set roads.iso.speed_m_s=10 "
            "--duration 0.3") in text


def test_the_figures_are_those_of_the_sim_run_command(tmp_path):
    from sim.config import load_config
    from sim.suite.episode import run_episode

    out = tmp_path / "bench"
    assert benchmark.main(["--ctrl", "hybrid", "--duration", "0.4", "--out", str(out)]) == 0
    row = next(line for line in (out / "benchmark.md").read_text().splitlines() if line.startswith("| ISO C"))
    config = load_config(None, ["roads.iso.road_class=C", "roads.iso.speed_m_s=20", "simulation.duration_s=0.4"])
    result = run_episode(config, "hybrid", "iso", 0)
    assert f"{result.metrics['wk_rms_body_acc_m_s2']:.3f}" == row.split("|")[3].strip()


@pytest.mark.parametrize("argv, message", [
    (["--ctrl", "nonesuch"], r"unknown controller 'nonesuch'; choose one of"),
    (["--duration", "-1"], r"--duration -1.0: must be > 0"),
    (["--config", "missing.yaml"], r"missing.yaml: cannot read config"),
    (["--seed", "-3"], r"--seed: seed -3 is out of range: an integer in 0..4294967295"),
    (["--bogus"], r"unrecognized arguments: --bogus"),
], ids=["controller", "duration", "config", "seed", "option"])
def test_user_errors_are_one_line_and_exit_2(tmp_path, capsys, argv, message):
    out = tmp_path / "bench"
    assert benchmark.main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert re.search(message, err), err
    assert not out.exists()
