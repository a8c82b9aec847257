"""``python -m sim.run``: happy paths, reproduction from config.yaml, and every bad input."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from sim import run
from sim.suite.trace import COLUMNS, Trace

SHORT = ["--duration", "0.5"]


def test_pid_run_prints_the_table_and_writes_its_files(tmp_path, capsys):
    out = tmp_path / "pid"
    assert run.main(["--ctrl", "pid", "--out", str(out), *SHORT]) == 0
    printed = capsys.readouterr().out
    assert re.search(r"\| controller +\| +pid \|", printed) and re.search(r"\| overshoot % +\| +[0-9.]+ \|", printed)
    assert sorted(p.name for p in out.iterdir()) == [".quarter-bus-output", "config.yaml", "metrics.json", "trace.csv"]
    header = (out / "trace.csv").read_text().splitlines()[0]
    assert header.split(",") == list(COLUMNS)
    trace = Trace.from_csv(out / "trace.csv")
    assert len(trace) == 500 and trace.t[1] == pytest.approx(0.001)
    document = json.loads((out / "metrics.json").read_text())
    assert document["status"] == "ok" and document["rows"] == 500
    assert document["metrics"]["peak_force_n"] <= 20000.0


def test_config_yaml_reproduces_the_run(tmp_path):
    first, second = tmp_path / "a", tmp_path / "b"
    assert run.main(["--ctrl", "pd", "--road", "bump", "--seed", "3", "--set", "plant.m1=3000",
                     "--out", str(first), *SHORT]) == 0
    assert run.main(["--config", str(first / "config.yaml"), "--out", str(second)]) == 0
    assert (first / "trace.csv").read_bytes() == (second / "trace.csv").read_bytes()


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_all_runs_every_controller_on_the_same_road(tmp_path, capsys):
    out = tmp_path / "all"
    assert run.main(["--ctrl", "all", "--out", str(out), *SHORT]) == 0
    table = capsys.readouterr().out
    for name in ("passive", "p", "pi", "pd", "pid"):
        assert f"| {name} " in table
        assert json.loads((out / name / "metrics.json").read_text())["status"] == "ok"
    assert (out / "comparison.md").read_text().startswith("| controller")


def test_plant_override_changes_the_physics(tmp_path):
    assert run.main(["--ctrl", "passive", "--out", str(tmp_path / "a"), *SHORT]) == 0
    assert run.main(["--ctrl", "passive", "--set", "plant.m1=3000", "--out", str(tmp_path / "b"), *SHORT]) == 0
    a, b = (Trace.from_csv(tmp_path / n / "trace.csv") for n in "ab")
    assert not np.array_equal(a.Y1, b.Y1)


@pytest.mark.parametrize("argv, message", [
    (["--ctrl", "lqg"], r"unknown controller 'lqg'; choose one of: passive, pid"),
    (["--road", "gravel"], r"run.road: 'gravel' must be one of step, bump"),
    (["--duration", "-1"], r"simulation.duration_s: -1.0 must be > 0"),
    (["--duration", "abc"], r"argument --duration: invalid float value: 'abc'"),
    (["--set", "plant.m1=0"], r"--set plant.m1=0: plant.m1: 0.0 must be > 0"),
    (["--set", "plant.k1=.nan"], r"plant.k1: nan must be a finite number"),
    (["--set", "simulation.timestep_s=0"], r"simulation.timestep_s: 0.0 must be >= 1e-06 s"),
    (["--set", "plant.wheels=4"], r"plant.wheels: unknown key; allowed: m1, m2, k1, k2, c1, c2"),
    (["--set", "controllers.pid.kp=fast"], r"controllers.pid.kp: 'fast' must be a finite number"),
    (["--set", "controllers.pid.kp=-1"], r"^[^:]+: error: --set controllers.pid.kp=-1: controllers.pid.kp: -1.0 must be >= 0"),
    (["--ctrl", "pd", "--set", "controllers.pd.ki=1"], r"--set controllers.pd.ki=1: controllers.pd.ki: unknown key; allowed: kp, kd, setpoint_m"),
    (["--config", "no/such.yaml"], r"no/such.yaml: cannot read config"),
    (["--plugin", "no_such_module_xyz"], r"--plugin 'no_such_module_xyz': cannot import"),
    (["--seed", "-1"], r"run.seed: -1 must be in 0..4294967295"),
    (["--seed", "99999999999"], r"run.seed: 99999999999 must be in 0..4294967295"),
    (["--duration", "0.00001"], r"simulation.duration_s: 1e-05 must be at least 10 control periods"),
    (["--duration", "nan"], r"simulation.duration_s: nan must be a finite number$"),
    (["--set", "controllers.pid=5"], r"controllers.pid: 5 is not a mapping of parameter names to values"),
    (["--set", "controllers.pdi.kp=1.0"], r"--set controllers.pdi.kp=1.0: controllers.pdi: unknown controller; choose one of: passive"),
    (["--set", "plant.m1=1.0e-300"], r"plant: MuJoCo cannot compile the model with these values"),
], ids=lambda v: " ".join(v) if isinstance(v, list) else None)
def test_bad_input_is_one_line_exit_2_and_no_output(tmp_path, capsys, argv, message):
    out = tmp_path / "out"
    assert run.main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err
    assert __import__("re").search(message, err), err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_unwritable_output_is_one_line_exit_2(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert run.main(["--out", str(blocker / "sub"), *SHORT]) == 2
    assert "cannot write there" in capsys.readouterr().err


def test_a_bad_config_file_is_named(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("plant:\n  m2: -320\n")
    assert run.main(["--config", str(path), "--out", str(tmp_path / "o")]) == 2
    assert f"{path}: plant.m2: -320.0 must be > 0" in capsys.readouterr().err
    path.write_text("controllers:\n  pid: {kp: 1.0, ki: 1.0, kd: 1.0, kf: 2.0}\n")
    assert run.main(["--config", str(path), "--out", str(tmp_path / "o")]) == 2
    assert f"{path}: controllers.pid.kf: unknown key; allowed: kp, ki, kd, setpoint_m" in capsys.readouterr().err


def test_diverging_run_is_reported_failed_never_as_a_result(tmp_path, capsys):
    out = tmp_path / "div"
    # The paper's PD gains sampled at 10 ms are unstable: the run blows up.
    code = run.main(["--ctrl", "pd", "--config", "configs/paper.yaml", "--set", "simulation.timestep_s=0.01",
                     "--set", "simulation.control_period_s=0.01", "--set", "roads.step.rise_time_s=0.05",
                     "--out", str(out)])
    assert code == 1
    captured = capsys.readouterr()
    assert "diverged at t=" in captured.err and "Traceback" not in captured.err
    document = json.loads((out / "metrics.json").read_text())
    assert document["status"] == "failed" and document["metrics"] == {}
    assert re.search(r"\| status +\| +failed \| diverged at t=", captured.out)


def test_plugin_file_registers_a_users_controller(tmp_path, capsys):
    plugin = tmp_path / "my_controller.py"
    plugin.write_text(
        "from controllers import Controller, register\n\n"
        "@register('groundhook_test')\n"
        "class Groundhook(Controller):\n"
        "    def __call__(self, observation):\n"
        "        return 3000.0 * observation['wheel_velocity']\n")
    out = tmp_path / "o"
    assert run.main(["--plugin", str(plugin), "--ctrl", "groundhook_test", "--out", str(out), *SHORT]) == 0
    assert json.loads((out / "metrics.json").read_text())["metrics"]["peak_force_n"] > 0


def test_controller_returning_nan_fails_cleanly(tmp_path, capsys):
    plugin = tmp_path / "nan_controller.py"
    plugin.write_text(
        "from controllers import Controller, register\n\n"
        "@register('nan_test')\n"
        "class Nan(Controller):\n"
        "    def __call__(self, observation):\n"
        "        return float('nan')\n")
    assert run.main(["--plugin", str(plugin), "--ctrl", "nan_test", "--out", str(tmp_path / "o"), *SHORT]) == 1
    assert "non-finite force" in capsys.readouterr().err


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_module_entry_point_runs_as_a_subprocess(tmp_path):
    completed = subprocess.run([sys.executable, "-m", "sim.run", "--ctrl", "p", "--out", str(tmp_path / "o"),
                                *SHORT], capture_output=True, text=True, timeout=120)
    assert completed.returncode == 0, completed.stderr
    assert re.search(r"\| controller +\| +p \|", completed.stdout)


@pytest.mark.render
def test_video_flag_writes_a_video_beside_the_trace(tmp_path):
    out = tmp_path / "v"
    assert run.main(["--ctrl", "pid", "--road", "bump", "--duration", "0.4", "--video", "--video-size", "96x64",
                     "--video-fps", "10", "--still", "0.2", "--out", str(out)]) == 0
    assert (out / "video.mp4").stat().st_size > 0 and (out / "still-0.2s.png").stat().st_size > 0


@pytest.mark.parametrize("argv, message", [
    (["--video", "--camera", "drone"], r"--camera 'drone': unknown camera; choose one of: side"),
    (["--video", "--video-size", "12x7"], r"--video-size '12x7'"),
    (["--video", "--video-fps", "0"], r"--video-fps 0: must be > 0"),
    (["--still", "9"], r"--still 9: the time must be in \[0, 0.5\) s"),
])
def test_bad_video_options_fail_before_any_work(tmp_path, capsys, argv, message):
    out = tmp_path / "v"
    assert run.main([*argv, *SHORT, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and __import__("re").search(message, err), err
    assert not out.exists()


def test_out_never_replaces_a_folder_of_other_files(tmp_path, capsys):
    precious = tmp_path / "mydocs"
    precious.mkdir()
    (precious / "thesis.tex").write_text("years of work")
    assert run.main(["--out", str(precious), *SHORT]) == 2
    assert "holds files that are not an earlier run's output" in capsys.readouterr().err
    assert (precious / "thesis.tex").read_text() == "years of work"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mydocs"]


@pytest.mark.parametrize("where", [".", "~"])
def test_out_never_replaces_the_working_or_home_folder(tmp_path, capsys, monkeypatch, where):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "keep.txt").write_text("x")
    assert run.main(["--out", where, *SHORT]) == 2
    assert "name a folder of its own" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]


def test_out_replaces_an_earlier_run(tmp_path):
    out = tmp_path / "run"
    assert run.main(["--ctrl", "p", "--out", str(out), *SHORT]) == 0
    assert run.main(["--ctrl", "pd", "--out", str(out), *SHORT]) == 0
    assert json.loads((out / "metrics.json").read_text())["controller"] == "pd"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


@pytest.mark.parametrize("body, reason", [
    ("raise RuntimeError('sensor unplugged')", "controller raised RuntimeError: sensor unplugged"),
    ("return [1.0, 2.0]", "controller returned [1.0, 2.0]; the force in N must be one real number"),
    ("return '12'", "controller returned '12'"),
], ids=["raises", "two_forces", "text"])
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_a_failing_plugin_controller_fails_alone(tmp_path, capsys, body, reason):
    plugin = tmp_path / "broken_controller.py"
    name = f"broken_{abs(hash(body)) % 10**6}"
    plugin.write_text(
        "from controllers import Controller, register\n\n"
        f"@register('{name}')\n"
        "class Broken(Controller):\n"
        "    def __call__(self, observation):\n"
        f"        {body}\n")
    out = tmp_path / "o"
    assert run.main(["--plugin", str(plugin), "--ctrl", "all", "--out", str(out), *SHORT]) == 1
    assert reason in capsys.readouterr().err
    assert json.loads((out / name / "metrics.json").read_text())["status"] == "failed"
    assert json.loads((out / "pid" / "metrics.json").read_text())["status"] == "ok"


@pytest.mark.parametrize("text, message", [
    ("controllers: {pd: {kp: -1.0, kd: 1.0}}", r"controllers.pd.kp: -1.0 must be >= 0"),
    ("roads: {step: {height_m: 0.0}}", r"roads.step.height_m: 0.0 must not be 0"),
])
def test_validate_reports_bad_config_in_one_line(tmp_path, capsys, text, message):
    from sim import validate

    path = tmp_path / "bad.yaml"
    path.write_text(text)
    assert validate.main(["--config", str(path)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and __import__("re").search(message, err), err


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_compare_can_write_into_its_own_folder_again(tmp_path):
    from sim import compare

    out = tmp_path / "cmp"
    for _ in range(2):
        assert compare.main(["--duration", "0.2", "--no-robustness", "--out", str(out)]) == 0
    assert (out / "comparison.md").exists()
