"""sim.analysis.bus_objectives: the bus's shipped networks on both objectives (issue 24)."""

from __future__ import annotations

import pathlib
import subprocess
import sys

import numpy as np
import pytest

from sim.analysis import bus_objectives as bo

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _printed(text: str) -> dict[str, dict[str, str]]:
    lines = [line for line in text.splitlines() if line.startswith("| ")]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    return {cells[0]: dict(zip(header, cells)) for cells in
            ([c.strip() for c in line.strip("|").split("|")] for line in lines[1:])}


def test_the_comfort_row_runs_the_file_that_configs_nn_comfort_names():
    overrides = bo.comfort_overrides("full_bus")
    assert overrides[0] == f'controllers.nn.weights="{ROOT / "controllers/weights/nn_comfort_full_bus.pt"}"'
    assert overrides[1:] == ["controllers.nn.learn_online=False", "controllers.nn.kp=126143.0"]


def test_a_random_road_has_no_paper_objective_and_a_failed_run_says_so():
    figures = {"overshoot": 80.0, "settling": None, "wk": 1.0, "vdv": 2.0, "rms_travel": 0.01, "peak_travel": 0.05,
               "tyre": 0.2, "rms_force": 5000.0}
    assert bo.cells(figures, "step")[:2] == ["80.0", "> 5"]
    assert bo.cells(figures, "iso") == ["-", "-", "1.000", "2.000", "10.00", "50.0", "20.00", "5.00"]
    assert bo.cells(None, "bump") == ["failed"] * 8


def test_the_rows_are_the_runs_worst_corner_and_worst_seat(capsys):
    """The half bus's step table against runs made here through configs/nn_comfort.yaml itself, the worst corner's
    overshoot and RMS force taken from the trace, the worst seat's Wk RMS from the seats' metrics."""
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_bus_episode

    assert bo.main(["--vehicle", "half_bus", "--road", "step"]) == 0
    table = _printed(capsys.readouterr().out)
    assert len(table) == 7
    base = ["run.vehicle=half_bus", "run.road=step", "simulation.duration_s=5.0"]
    for label, config_file, controller in (
            ("comfort-trained nn (nn_comfort_half_bus.pt, frozen, P term beside)", ROOT / "configs/nn_comfort.yaml", "nn"),
            ("passive", None, "passive")):
        result = run_fast_bus_episode(load_config(config_file, base), controller, "step", None, "half_bus")
        trace, corners = result.trace, ("fl", "rl")
        overshoot = max(np.max(np.abs(trace[f"Y1_{c}"] - trace[f"Y2_{c}"])) for c in corners) / 0.1 * 100
        force = max(np.sqrt(np.mean(trace[f"F_{c}"] ** 2)) for c in corners)
        wk = max(v for k, v in result.metrics.items() if k.startswith("seat_") and k.endswith("_wk_rms_m_s2"))
        row = table[label]
        assert row["overshoot % (worst corner)"] == f"{overshoot:.1f}"
        assert row["RMS force kN"] == f"{force / 1e3:.2f}"
        assert row["worst seat Wk RMS m/s2"] == f"{wk:.3f}"
    assert table["passive"]["RMS force kN"] == "0.00"
    # the comfort-trained network is not the P-taught one: another file gives another run
    assert table["comfort-trained nn (nn_comfort_half_bus.pt, frozen, P term beside)"]["RMS force kN"] != \
        table["nn (nn_half_bus.pt: FEL, P teacher, learning on line)"]["RMS force kN"]


@pytest.mark.parametrize("argv, named", [(["--vehicle", "quarter_bus"], "--vehicle"), (["--road", "kerb"], "--road"),
                                         (["--bogus"], "--bogus")])
def test_bad_input_is_one_line_and_exit_2(argv, named):
    done = subprocess.run([sys.executable, "-m", "sim.analysis.bus_objectives", *argv], cwd=ROOT, capture_output=True,
                          text=True, timeout=60, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.count("\n") == 1 and named in done.stderr and "Traceback" not in done.stderr
