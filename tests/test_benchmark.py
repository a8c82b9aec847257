"""python -m sim.benchmark: the table, its file, its reproduce commands and one-line user errors."""

import re

import pytest

from sim import benchmark
from sim.benchmark import tables, three_models


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_writes_and_prints_one_row_per_controller_and_scenario(tmp_path, capsys):
    out = tmp_path / "bench"
    code = benchmark.main(["--ctrl", "passive", "skyhook", "lqr", "--duration", "0.3", "--out", str(out)])
    assert code == 0
    text = (out / "benchmark.md").read_text()
    printed = capsys.readouterr().out
    assert text.strip() in printed
    lines = text.splitlines()
    first = lines[: lines.index("", 3)]  # the main table ends at the first blank line after it
    rows = [line for line in first if line.startswith("| ") and "scenario" not in line]
    assert len(rows) == 3 * len(benchmark.SCENARIOS)
    assert all(len(row.split("|")) == len(tables.QUARTER_BUS_COLUMNS) + 4 for row in rows)
    iso = [s for s in benchmark.SCENARIOS if s.road == "iso"]
    stationary = [line for line in lines[len(first):] if line.startswith("| ISO")]
    assert len(stationary) == 3 * len(iso)
    assert all(len(row.split("|")) == 2 * len(tables.STATIONARY_COLUMNS) + 4 for row in stationary)
    passive_step = next(row for row in rows if "step" in row and "passive" in row)
    assert "| 0 | 0 | 0 |" in passive_step  # no force, no power
    assert ("python -m sim.run --ctrl all --road iso --set roads.iso.road_class=D --set roads.iso.speed_m_s=10 "
            "--duration 0.3") in text


def test_the_figures_are_those_of_the_sim_run_command(tmp_path):
    from sim.config import load_config
    from sim.suite.episode import run_episode

    out = tmp_path / "bench"
    assert benchmark.main(["--ctrl", "hybrid", "--duration", "0.4", "--seeds", "1", "--out", str(out)]) == 0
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


def test_iso_rows_are_the_mean_of_the_seeds_with_the_exact_value_beside(tmp_path):
    import numpy as np
    from scipy import stats

    from sim.analysis import stationary
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_episode

    out = tmp_path / "bench"
    assert benchmark.main(["--ctrl", "skyhook", "--duration", "0.5", "--seeds", "3", "--out", str(out)]) == 0
    text = (out / "benchmark.md").read_text()
    config = load_config(None, ["roads.iso.road_class=C", "roads.iso.speed_m_s=20", "simulation.duration_s=0.5"])
    values = [run_fast_episode(config, "skyhook", "iso", seed).metrics["wk_rms_body_acc_m_s2"] for seed in range(3)]
    half = stats.t.ppf(0.975, 2) * np.std(values, ddof=1) / np.sqrt(3)
    exact = stationary.exact_for_config(config.replace(actuator=type(config.actuator)(
        **{**config.actuator.__dict__, "force_limit_n": None})), "skyhook")["generator"]["wk_rms_body_acc_m_s2"]
    row = next(line for line in text.splitlines() if line.startswith("| ISO C, 20 m/s | skyhook"))
    cells = [cell.strip() for cell in row.split("|")]
    assert cells[3] == f"{exact:.3f}" and cells[4] == f"{np.mean(values):.3f} ± {half:.3f}"
    assert "| ISO C, 20 m/s (mean of 3) | skyhook |" in text


def test_a_plugin_controller_enters_the_benchmark(tmp_path):
    plugin = tmp_path / "bench_ctrl.py"
    plugin.write_text(
        "from dataclasses import dataclass\n"
        "from controllers import Controller, register\n"
        "@register('bench_sky')\n"
        "class BenchSky(Controller):\n"
        "    @dataclass(frozen=True)\n"
        "    class Params:\n"
        "        c_sky: float = 4000.0\n"
        "    def __call__(self, observation):\n"
        "        return self.clip(-self.params.c_sky * observation['body_velocity'])\n")
    out = tmp_path / "bench"
    assert benchmark.main(["--plugin", str(plugin), "--ctrl", "bench_sky", "--duration", "0.3", "--seeds", "2",
                           "--out", str(out)]) == 0
    text = (out / "benchmark.md").read_text()
    assert "| step 0.1 m | bench_sky |" in text and "| ISO C, 20 m/s | bench_sky | not linear |" in text
    assert f"--plugin {plugin}" in text


def test_a_loop_unstable_at_1_khz_has_no_exact_value_on_the_quarter_bus():
    """PD with kd = 1e6 N s/m is stable in continuous time but not as the 1 kHz loop the runs are (spectral
    radius 2.49): its frequency response still integrates to a finite RMS, which the benchmark used to print."""
    from sim.analysis import frequency as fr
    from sim.analysis import stationary
    from sim.config import load_config

    base = load_config()
    stiff = base.replace(controllers={**base.controllers, "pd": {**base.controllers["pd"], "kd": 1e6}})
    with pytest.raises(fr.UnstableLoopError, match="pd: the 1 kHz sampled loop is unstable"):
        stationary.exact_for_config(stiff, "pd")
    assert three_models.models_row("ISO C", "pd", stiff, None, None)[2] == tables.UNSTABLE
    assert three_models.models_row("ISO C", "pd", base, None, None)[2] == \
        f"{stationary.exact_for_config(base, 'pd')['generator']['wk_rms_body_acc_m_s2']:.3f}"
