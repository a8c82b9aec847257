"""``python -m sim.run --vehicle half_bus|full_bus``: files, reproduction, --ctrl all, --set, and every bad input."""

import json
import re

import numpy as np
import pytest
import yaml

from sim import run
from sim.config import load_config
from sim.suite.trace import COLUMNS, Trace, bus_columns

SHORT = ["--duration", "0.5"]


def test_full_bus_pid_pothole_writes_trace_metrics_and_config(tmp_path, capsys):
    out = tmp_path / "fb"
    assert run.main(["--vehicle", "full_bus", "--ctrl", "pid", "--road", "pothole", "--out", str(out), *SHORT]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("full_bus, pothole road, 0.5 s, decoupled control")
    assert re.search(r"\| peak \|Y1-Y2\| m +\|( +[0-9.]+ \|){4}", printed)
    assert re.search(r"\| peak roll rad +\| +[0-9.e-]+ \|", printed)
    names = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    assert names == ["config.yaml", "metrics.json", "trace.csv"]
    header = (out / "trace.csv").read_text().splitlines()[0].split(",")
    assert header == list(bus_columns(("fl", "fr", "rl", "rr")))
    trace = Trace.from_csv(out / "trace.csv")
    assert len(trace) == 500 and trace.roll.max() > 0  # the left track's pothole rolls the bus
    document = json.loads((out / "metrics.json").read_text())
    assert document["vehicle"] == "full_bus" and document["status"] == "ok" and document["rows"] == 500
    assert set(document["units"]) == set(document["metrics"])
    assert document["metrics"]["fl_peak_force_n"] <= 20000.0 and document["units"]["peak_roll_rad"] == "rad"
    assert yaml.safe_load((out / "config.yaml").read_text())["run"]["vehicle"] == "full_bus"


def test_config_yaml_reproduces_a_bus_run(tmp_path):
    first, second = tmp_path / "a", tmp_path / "b"
    assert run.main(["--vehicle", "half_bus", "--ctrl", "skyhook", "--road", "bump", "--set", "bus.cg_x_m=-0.4",
                     "--set", "bus.corners.rl.k1=90000.0", "--out", str(first), *SHORT]) == 0
    assert run.main(["--config", str(first / "config.yaml"), "--out", str(second)]) == 0
    assert (first / "trace.csv").read_bytes() == (second / "trace.csv").read_bytes()


def test_default_folder_names_the_vehicle(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert run.main(["--vehicle", "half_bus", "--ctrl", "passive", "--road", "step", *SHORT]) == 0
    assert (tmp_path / "runs" / "half_bus-passive-step" / "trace.csv").is_file()


@pytest.mark.slow  # over ~1.5 s of CPU (pyproject.toml markers; measured warm, 2026-12-24)
def test_all_runs_every_controller_decoupled(tmp_path, capsys):
    out = tmp_path / "all"
    assert run.main(["--vehicle", "half_bus", "--ctrl", "all", "--road", "kerb", "--out", str(out), *SHORT]) == 0
    table = capsys.readouterr().out
    for name in ("passive", "p", "pi", "pd", "pid", "skyhook", "groundhook", "hybrid", "lqr", "nn"):
        assert f"| {name} " in table
        assert json.loads((out / name / "metrics.json").read_text())["status"] == "ok"
    assert (out / "comparison.md").read_text().startswith("| controller")
    # every controller's seats (docs/ride.md): each seat's Wk RMS and the largest MSDV, as its metrics.json has them
    seats = [seat.name for seat in load_config().bus.seats]
    assert re.search(r"\| controller +\| " + r" +\| ".join(f"{s} Wk" for s in seats), table)
    for name in sorted(p.name for p in out.iterdir() if p.is_dir()):
        metrics = json.loads((out / name / "metrics.json").read_text())["metrics"]
        row = next(line for line in table.splitlines() if line.startswith(f"| {name} ") and line.count("|") == 13)
        cells = [cell.strip() for cell in row.strip("|").split("|")][1:]
        assert cells[:7] == [f"{metrics[f'seat_{s}_wk_rms_m_s2']:.4g}" for s in seats], name
        assert cells[10] == f"{max(metrics[f'seat_{s}_msdv_m_s1_5'] for s in seats):.4g}", name


def test_set_moves_the_centre_of_mass_and_changes_the_motion(tmp_path):
    base = ["--vehicle", "full_bus", "--ctrl", "passive", "--road", "bump", *SHORT]
    assert run.main([*base, "--out", str(tmp_path / "a")]) == 0
    assert run.main([*base, "--set", "bus.cg_x_m=-1.0", "--out", str(tmp_path / "b")]) == 0
    a, b = (Trace.from_csv(tmp_path / n / "trace.csv") for n in "ab")
    assert not np.array_equal(a.pitch, b.pitch)


def test_the_quarter_bus_is_unchanged_by_default(tmp_path):
    out = tmp_path / "q"
    assert run.main(["--ctrl", "pid", "--out", str(out), *SHORT]) == 0
    assert (out / "trace.csv").read_text().splitlines()[0].split(",") == list(COLUMNS)
    assert "vehicle" not in json.loads((out / "metrics.json").read_text())
    explicit = tmp_path / "q2"
    assert run.main(["--vehicle", "quarter_bus", "--ctrl", "pid", "--out", str(explicit), *SHORT]) == 0
    assert (out / "trace.csv").read_bytes() == (explicit / "trace.csv").read_bytes()


PLUGIN = '''
from controllers.base import Controller
from controllers.registry import register


@register("whole_vehicle_demo")
class WholeVehicle(Controller):
    per_corner = False

    def __call__(self, observation):
        return 0.0
'''


@pytest.mark.parametrize("argv, message", [
    (["--vehicle", "truck"], r"run.vehicle: 'truck' must be one of quarter_bus, half_bus, full_bus"),
    (["--road", "rig"], r"run.road: 'rig' is not a road of run.vehicle quarter_bus"),
    (["--vehicle", "full_bus", "--set", "bus.mass_kg=0"], r"bus.mass_kg: 0.0 must be > 0"),
    (["--vehicle", "full_bus", "--set", "bus.roll_inertia_kg_m2=-5"], r"bus.roll_inertia_kg_m2: -5.0 must be > 0"),
    (["--vehicle", "full_bus", "--set", "bus.corners.fr.m2=-320"], r"bus.corners.fr.m2: -320.0 must be > 0"),
    (["--vehicle", "full_bus", "--set", "bus.cg_x_m=3.2"], r"bus.cg_x_m: 3.2 must lie inside the bus: \|cg_x_m\| < "
                                                           r"bus.wheelbase_m / 2 = 3 m"),
    (["--vehicle", "full_bus", "--set", "bus.cg_y_m=-1.05"], r"bus.cg_y_m: -1.05 must lie inside the bus"),
    (["--vehicle", "half_bus", "--set", "bus.cg_y_m=0.2"], r"bus.cg_y_m: 0.2 must be 0 for run.vehicle half_bus"),
    (["--vehicle", "half_bus", "--set", "bus.corners.rr.k1=90000.0"], r"bus.corners.rr.k1: 90000.0 must be null for "
                                                                  r"run.vehicle half_bus"),
    (["--vehicle", "half_bus", "--road", "kerb", "--set", "roads.kerb.side=right"], r"roads.kerb.side: 'right' must be "
                                                                                    r"left for run.vehicle half_bus"),
    (["--vehicle", "full_bus", "--set", "bus.corners.xx.k1=1.0"], r"bus.corners.xx: unknown key; allowed: fl, fr"),
    (["--road", "kerb", "--set", "roads.kerb.side=right"], r"roads.kerb.side: 'right' must be left for run.vehicle "
                                                           r"quarter_bus \(the quarter bus stands on the left track only\)"),
], ids=["vehicle", "road-of-quarter", "mass", "inertia", "corner-mass", "cg-x", "cg-y", "half-cg-y",
        "half-corner", "half-kerb", "corner-name", "quarter-kerb"])
def test_bad_input_is_one_line_and_exit_code_2_before_any_work(tmp_path, capsys, argv, message):
    out = tmp_path / "o"
    assert run.main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert re.search(message, err) and err.count("\n") == 1, err
    assert not out.exists()


@pytest.mark.parametrize("vehicle, text, message", [
    ("full_bus", "distance_m,a_m,b_m,c_m\n0,0,0,0\n1,0.02,0,0\n2,0,0,0\n3,0,0,0\n",
     r"4 columns .* allowed: rows of 'distance_m,left_m,right_m' \(one height per track\) or 'distance_m,height_m'"),
    ("half_bus", "distance_m,left_m,right_m\n0,0,0\n1,0.02,0\n2,0,0\n3,0,0\n", r"3 columns .* allowed: rows of two"),
], ids=["full-bus-four-columns", "half-bus-two-tracks"])
def test_csv_with_the_wrong_number_of_tracks_is_refused_before_any_work(tmp_path, capsys, vehicle, text, message):
    path = tmp_path / "road.csv"
    path.write_text(text)
    key = "two_track_path" if vehicle == "full_bus" else "path"
    out = tmp_path / "o"
    code = run.main(["--vehicle", vehicle, "--road", "csv", "--set", f"roads.csv.{key}={path}", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and re.search(message, err) and err.count("\n") == 1, err
    assert not out.exists()


@pytest.fixture
def forget_plugin():
    """The plugin registers its controller for the whole process: take it out again after the test."""
    from controllers import registry

    yield
    registry._CLASSES.pop("whole_vehicle_demo", None)


def test_a_controller_that_cannot_run_per_corner_is_refused(tmp_path, capsys, forget_plugin):
    plugin = tmp_path / "whole_vehicle_plugin.py"
    plugin.write_text(PLUGIN)
    out = tmp_path / "o"
    code = run.main(["--vehicle", "full_bus", "--ctrl", "whole_vehicle_demo", "--plugin", str(plugin),
                     "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "controller 'whole_vehicle_demo' cannot run per corner" in err and err.count("\n") == 1
    assert not out.exists()
    # --ctrl all leaves it out and runs the others (it is registered in this process now).
    all_out = tmp_path / "all"
    assert run.main(["--vehicle", "half_bus", "--ctrl", "all", "--out", str(all_out), "--duration", "0.1"]) == 0
    assert not (all_out / "whole_vehicle_demo").exists() and (all_out / "pid" / "trace.csv").is_file()


def test_help_lists_every_vehicles_roads(capsys):
    from sim.config import VEHICLE_ROADS

    assert run.main(["--help"]) == 0
    road_help = " ".join(capsys.readouterr().out.split("--road ROAD")[-1].split("--duration", 1)[0].split())
    for vehicle, roads in VEHICLE_ROADS.items():
        assert f"{vehicle}: {' | '.join(roads)}" in road_help
