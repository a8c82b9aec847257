"""mpc and full_mpc as simulated families of sim.design (sim/design/families.py): the horizon searched as a whole
number (mpc up to 500, full_mpc up to the 200 its config allows), the force limits and rattle space constraints
of the QP; a front point's objectives are what ``python -m sim.run --config`` of its config prints (on the bus:
the worst seat's VDV, the worst corner's peak travel); a bad range is one line, exit 2."""

import json
import textwrap

import pytest

from sim.design import __main__ as design

_STUDY = """
name: tinympc
vehicle: {vehicle}
base_config: configs/mpc_limits.yaml
roads: [{{road: bump, duration_s: 0.8}}]
objectives: [vdv_m_s1_75, peak_deflection_m]
families:
  {family}: {{horizon: [5, 30], force_ref_n: [500.0, 20000.0]}}
search: {{trials: 2, population: 2, seed: 0}}
verify: {{points: 0}}
"""
# (family, vehicle, the corners whose worst the bus's objectives are; none on the quarter bus)
CASES = [("mpc", "quarter_bus", ()), ("full_mpc", "half_bus", ("fl", "rl"))]


def _write(tmp_path, text):
    path = tmp_path / "study.yaml"
    path.write_text(textwrap.dedent(text))
    return path


def _worst(metrics: dict, name: str, corners) -> float:
    """The quarter bus's metric, or the bus's worst corner's (peak travel, force) or worst seat's (VDV)."""
    if not corners:
        return metrics[name]
    if name == "vdv_m_s1_75":
        seats = [k for k in metrics if k.startswith("seat_") and k.endswith("_vdv_m_s1_75")]
        assert len(seats) >= 2
        return max(metrics[k] for k in seats)
    return max(metrics[f"{c}_{name}"] for c in corners)


@pytest.mark.parametrize("family, vehicle, corners", CASES)
def test_a_tiny_study_runs_and_its_front_is_what_sim_run_prints(tmp_path, family, vehicle, corners):
    """2 designs on 0.8 s of the 10 cm bump at a 2 kN limit (about 0.1 s of CPU an episode, 0.3 on the half bus)."""
    import pandas as pd
    import yaml

    from sim import run as sim_run

    out = tmp_path / "out"
    study = _STUDY.format(family=family, vehicle=vehicle)
    assert design.main([str(_write(tmp_path, study)), "--out", str(out), "--quiet", "--no-plots",
                        "--workers", "1"]) == 0
    fronts = pd.read_parquet(out / "fronts.parquet")
    assert len(fronts) >= 1 and set(fronts["family"]) == {family}
    config = out / "configs" / f"{family}_000.yaml"
    written = yaml.safe_load(config.read_text())
    section = written["controllers"][family]
    assert written["run"]["vehicle"] == vehicle
    assert isinstance(section["horizon"], int) and 5 <= section["horizon"] <= 30
    assert fronts.iloc[0]["param_horizon"] == section["horizon"]
    folder = tmp_path / "run"
    assert sim_run.main(["--config", str(config), "--out", str(folder)]) == 0
    metrics = json.loads((folder / "metrics.json").read_text())["metrics"]
    for objective in ("vdv_m_s1_75", "peak_deflection_m"):
        assert fronts.iloc[0][objective] == _worst(metrics, objective, corners), objective
    if not corners:  # the quarter bus's front rows carry the metric itself too
        assert fronts.iloc[0]["peak_force_n"] == metrics["peak_force_n"]
    assert _worst(metrics, "peak_force_n", corners) == 2000.0  # the force limit binds


@pytest.mark.parametrize("family, vehicle, old, new, match", [
    ("mpc", "quarter_bus", "horizon: [5, 30]", "horizon: [0, 30]",
     "families.mpc.horizon: [0, 30] must be >= 0 (> 0 for this parameter)"),
    ("mpc", "quarter_bus", "horizon: [5, 30]", "horizon: [0.2, 0.7]", "must hold a whole number of periods, from 1 to 500"),
    ("mpc", "quarter_bus", "horizon: [5, 30]", "horizon: [400, 900]", "must hold a whole number of periods, from 1 to 500"),
    ("full_mpc", "half_bus", "horizon: [5, 30]", "horizon: [150, 300]",
     "must hold a whole number of periods, from 1 to 200"),
    ("full_mpc", "half_bus", "force_ref_n: [500.0, 20000.0]", "force_ref_n: [0.0, 20000.0]",
     "must be >= 0 (> 0 for this parameter)"),
    ("full_mpc", "quarter_bus", "", "", "is a whole-vehicle controller: it needs vehicle half_bus or full_bus"),
])
def test_a_bad_study_is_one_line_and_exit_2(tmp_path, capsys, family, vehicle, old, new, match):
    out = tmp_path / "out"
    study = _STUDY.format(family=family, vehicle=vehicle).replace(old, new) if old else \
        _STUDY.format(family=family, vehicle=vehicle)
    code = design.main([str(_write(tmp_path, study)), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and match in err[0], err
    assert not out.exists()
