"""mpc as a simulated family of sim.design (sim/design/families.py): its horizon searched as a whole number, its
force limit and rattle space constraints of its QP; a front point's objectives are what ``python -m sim.run
--config`` of its config prints; a horizon range without a whole number of periods >= 1 is one line, exit 2."""

import json
import textwrap

import pytest

from sim.design import __main__ as design

_STUDY = """
name: tinympc
base_config: configs/mpc_limits.yaml
roads: [{road: bump, duration_s: 0.8}]
objectives: [vdv_m_s1_75, peak_deflection_m]
families:
  mpc: {horizon: [5, 30], force_ref_n: [500.0, 20000.0]}
search: {trials: 2, population: 2, seed: 0}
verify: {points: 0}
"""


def _write(tmp_path, text):
    path = tmp_path / "study.yaml"
    path.write_text(textwrap.dedent(text))
    return path


def test_a_tiny_mpc_study_runs_and_its_front_is_what_sim_run_prints(tmp_path):
    """2 designs on 0.8 s of the 10 cm bump at a 2 kN limit (about 0.1 s of CPU an episode, where it binds)."""
    import pandas as pd
    import yaml

    from sim import run as sim_run

    out = tmp_path / "out"
    assert design.main([str(_write(tmp_path, _STUDY)), "--out", str(out), "--quiet", "--no-plots",
                        "--workers", "1"]) == 0
    fronts = pd.read_parquet(out / "fronts.parquet")
    assert len(fronts) >= 1 and set(fronts["family"]) == {"mpc"}
    config = out / "configs" / "mpc_000.yaml"
    section = yaml.safe_load(config.read_text())["controllers"]["mpc"]
    assert isinstance(section["horizon"], int) and 5 <= section["horizon"] <= 30
    assert fronts.iloc[0]["param_horizon"] == section["horizon"]
    folder = tmp_path / "run"
    assert sim_run.main(["--config", str(config), "--out", str(folder)]) == 0
    metrics = json.loads((folder / "metrics.json").read_text())["metrics"]
    for objective in ("vdv_m_s1_75", "peak_deflection_m", "peak_force_n"):
        assert fronts.iloc[0][objective] == metrics[objective], objective
    assert metrics["peak_force_n"] == 2000.0  # the force limit binds


@pytest.mark.parametrize("old, new, match", [
    ("horizon: [5, 30]", "horizon: [0, 30]", "families.mpc.horizon: [0, 30] must be >= 0 (> 0 for this parameter)"),
    ("horizon: [5, 30]", "horizon: [0.2, 0.7]", "must hold a whole number of periods, from 1 to 500"),
    ("horizon: [5, 30]", "horizon: [400, 900]", "must hold a whole number of periods, from 1 to 500"),
])
def test_a_bad_horizon_range_is_one_line_and_exit_2(tmp_path, capsys, old, new, match):
    out = tmp_path / "out"
    code = design.main([str(_write(tmp_path, _STUDY.replace(old, new))), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and match in err[0], err
    assert not out.exists()
