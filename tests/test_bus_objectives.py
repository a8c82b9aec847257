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


def _tiny_seeds(folder: pathlib.Path, seeds: int) -> list[pathlib.Path]:
    """``seeds`` two-step trainings of the no-P variant with the barrier, named as bench/nn_comfort_bus.py names them."""
    sys.path.insert(0, str(ROOT / "bench"))
    import nn_comfort_bus

    from sim import train

    paths = []
    for seed in range(seeds):
        path = folder / f"half_bus_nop_{seed}.pt"
        assert train.main(nn_comfort_bus.training_argv("half_bus", seed, 2, path, "no_p_barrier")) == 0
        paths.append(path)
    return paths


def test_the_seed_rows_are_each_seed_s_run_frozen_without_the_p_term(tmp_path):
    """--folder: the no-P seeds' step row against runs made here (frozen, kp 0), the worst corner's overshoot and
    RMS force from the trace, the worst seat's Wk from the seats' metrics, then mean, sample sd and worst."""
    import statistics

    from controllers import recurrent_hybrid as rh
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_bus_episode

    paths = _tiny_seeds(tmp_path, 2)
    for seed, path in enumerate(paths):
        training = rh.load_weights(path)["training"]
        assert training["kp"] == 0.0 and training["cost_weights"]["barrier"] is True and training["seed"] == seed
    from sim.analysis import bus_seed_rows, report

    files = bus_seed_rows.seed_files(tmp_path, "half_bus")  # what main runs after the seven rows of the step table
    assert files == {"nop": paths}
    seed_table = bus_seed_rows.table("half_bus", tmp_path, files, [report.ANALYSIS_ROADS[0]])
    lines = [line for line in seed_table.splitlines() if line.startswith("| ")]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    assert len(lines) == 2  # the header and one row: one road, one variant in the folder
    row = dict(zip(header, (c.strip() for c in lines[1].strip("|").split("|"))))
    assert row["controller"] == "comfort-trained nn, no P term, frozen" and row["seeds"] == "2"
    figures = {"overshoot": [], "force": [], "wk": []}
    for path in paths:
        config = load_config(None, ["run.vehicle=half_bus", "run.road=step", "simulation.duration_s=5.0",
                                    f"controllers.nn.weights={path}", "controllers.nn.learn_online=false",
                                    "controllers.nn.kp=0.0"])
        result = run_fast_bus_episode(config, "nn", "step", None, "half_bus")
        trace = result.trace
        figures["overshoot"].append(max(np.max(np.abs(trace[f"Y1_{c}"] - trace[f"Y2_{c}"])) for c in ("fl", "rl")) * 1e3)
        figures["force"].append(max(np.sqrt(np.mean(trace[f"F_{c}"] ** 2)) for c in ("fl", "rl")) / 1e3)
        figures["wk"].append(max(v for k, v in result.metrics.items() if k.startswith("seat_") and k.endswith("_wk_rms_m_s2")))
    for column, name, digits in (("overshoot % (worst corner)", "overshoot", ".1f"), ("RMS force kN", "force", ".2f"),
                                 ("worst seat Wk RMS m/s2", "wk", ".3f")):
        values = figures[name]
        assert row[column] == (f"{statistics.mean(values):{digits}} +/- {statistics.stdev(values):{digits}} "
                               f"[{max(values):{digits}}]"), column
    assert figures["force"][0] > 0.0 and figures["wk"][0] != figures["wk"][1]  # two seeds, two networks


def test_a_bad_folder_is_one_line_and_exit_2_before_any_run(tmp_path, capsys):
    import shutil

    (tmp_path / "empty").mkdir()
    seed = _tiny_seeds(tmp_path, 1)[0]
    shutil.copy(seed, tmp_path / "half_bus_nop_nb_0.pt")  # the barrier's seed under the no-barrier name
    (tmp_path / "corrupt").mkdir()
    (tmp_path / "corrupt" / "full_bus_nop_3.pt").write_bytes(b"not torch")
    capsys.readouterr()
    for folder, named in ((tmp_path / "missing", "not a folder"), (tmp_path / "empty", "no seed file of the half_bus"),
                          (tmp_path, "half_bus_nop_nb_0.pt is not seed 0"), (tmp_path / "corrupt", "full_bus_nop_3.pt")):
        vehicle = "full_bus" if folder.name == "corrupt" else "half_bus"
        assert bo.main(["--vehicle", vehicle, "--road", "step", "--folder", str(folder)]) == 2
        printed = capsys.readouterr()
        assert printed.out == "" and printed.err.count("\n") == 1 and named in printed.err, printed.err
