"""full_mpc as a simulated family of sim.design on the half and full bus (sim/design/families.py): the horizon a
whole number up to the 200 its config allows, the corners' force limits and rattle space constraints of its QP; a
front point's objectives are what ``python -m sim.run --config`` of its config prints; bad ranges one line."""

import json
import textwrap

import pytest

from sim.design import __main__ as design

_STUDY = """
name: tinyfullmpc
vehicle: half_bus
base_config: configs/mpc_limits.yaml
roads: [{road: bump, duration_s: 0.8}]
objectives: [vdv_m_s1_75, peak_deflection_m]
families:
  full_mpc: {horizon: [5, 30], force_ref_n: [500.0, 20000.0]}
search: {trials: 2, population: 2, seed: 0}
verify: {points: 0}
"""


def _write(tmp_path, text):
    path = tmp_path / "study.yaml"
    path.write_text(textwrap.dedent(text))
    return path


def test_a_tiny_full_mpc_study_runs_and_its_front_is_what_sim_run_prints(tmp_path):
    """2 designs on 0.8 s of the 10 cm bump at 2 kN per corner, the half bus (about 0.3 s of CPU an episode)."""
    import pandas as pd
    import yaml

    from sim import run as sim_run

    out = tmp_path / "out"
    assert design.main([str(_write(tmp_path, _STUDY)), "--out", str(out), "--quiet", "--no-plots",
                        "--workers", "1"]) == 0
    fronts = pd.read_parquet(out / "fronts.parquet")
    assert len(fronts) >= 1 and set(fronts["family"]) == {"full_mpc"}
    config = out / "configs" / "full_mpc_000.yaml"
    written = yaml.safe_load(config.read_text())
    section = written["controllers"]["full_mpc"]
    assert written["run"]["vehicle"] == "half_bus"
    assert isinstance(section["horizon"], int) and 5 <= section["horizon"] <= 30
    assert fronts.iloc[0]["param_horizon"] == section["horizon"]
    folder = tmp_path / "run"
    assert sim_run.main(["--config", str(config), "--out", str(folder)]) == 0
    metrics = json.loads((folder / "metrics.json").read_text())["metrics"]
    seats = [k[len("seat_"):-len("_vdv_m_s1_75")] for k in metrics if k.startswith("seat_") and k.endswith("_vdv_m_s1_75")]
    assert len(seats) >= 2  # the objectives are the worst seat's VDV and the worst corner's peak travel
    assert fronts.iloc[0]["vdv_m_s1_75"] == max(metrics[f"seat_{s}_vdv_m_s1_75"] for s in seats)
    assert fronts.iloc[0]["peak_deflection_m"] == max(metrics[f"{c}_peak_deflection_m"] for c in ("fl", "rl"))
    assert max(metrics[f"{c}_peak_force_n"] for c in ("fl", "rl")) == 2000.0  # the force limit binds


@pytest.mark.parametrize("old, new, match", [
    ("horizon: [5, 30]", "horizon: [150, 300]", "must hold a whole number of periods, from 1 to 200"),
    ("force_ref_n: [500.0, 20000.0]", "force_ref_n: [0.0, 20000.0]", "must be >= 0 (> 0 for this parameter)"),
    ("vehicle: half_bus", "vehicle: quarter_bus", "is a whole-vehicle controller: it needs vehicle half_bus or "
                                                  "full_bus"),
])
def test_a_bad_full_mpc_study_is_one_line_and_exit_2(tmp_path, capsys, old, new, match):
    out = tmp_path / "out"
    code = design.main([str(_write(tmp_path, _STUDY.replace(old, new))), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and match in err[0], err
    assert not out.exists()
