"""Data safety: one output-folder rule for every command that writes a folder (sim.outputs).

A folder is replaced (or resumed, or added to) only when it holds nothing but files listed in
the project's manifest, checked before anything is removed; otherwise the command refuses in
one line with exit code 2, naming the folder and the files, and nothing changes. --force never
deletes a file the project did not write. Killed runs leave no staging folder for ever; two runs
finishing into one folder at once each leave a complete folder; nothing is created before the
input is validated.
"""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from sim import outputs

SWEEP = "controllers: [passive]\nduration_s: 0.1\n"


def _sweep(tmp_path, text=SWEEP, name="sweep.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def _run(out):
    from sim import run
    return run.main(["--ctrl", "p", "--duration", "0.2", "--out", str(out)])


def _compare(out):
    from sim import compare
    return compare.main(["--duration", "0.2", "--no-robustness", "--out", str(out)])


def _benchmark(out):
    from sim import benchmark
    return benchmark.main(["--ctrl", "passive", "--duration", "0.3", "--out", str(out)])


def _batch(out, *extra):
    from sim.batch import __main__ as batch
    sweep = _sweep(out.parent, name=f"{out.name}-sweep.yaml")
    return batch.main([str(sweep), "--out", str(out), "--workers", "1", "--quiet", "--no-plots", *extra])


def _batch_force(out):
    return _batch(out, "--force")


def _batch_other_sweep_force(out):
    from sim.batch import __main__ as batch
    sweep = _sweep(out.parent, "controllers: [pid]\nduration_s: 0.1\n", f"{out.name}-other.yaml")
    return batch.main([str(sweep), "--out", str(out), "--workers", "1", "--quiet", "--no-plots", "--force"])


COMMANDS = {"sim.run": _run, "sim.compare": _compare, "sim.benchmark": _benchmark, "sim.batch": _batch,
            "sim.batch --force": _batch_force}


def _snapshot(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _refused(capsys, code, folder, *names):
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1, err
    assert str(folder) in err, err
    for name in names:
        assert name in err, err


@pytest.mark.parametrize("command", list(COMMANDS), ids=list(COMMANDS))
def test_a_folder_with_a_config_yaml_is_not_taken_for_an_earlier_run(tmp_path, capsys, command):
    project = tmp_path / "proj"
    (project / "src").mkdir(parents=True)
    (project / "config.yaml").write_text("x\n")
    (project / "src" / "main.py").write_text("y\n")
    before = _snapshot(project)
    _refused(capsys, COMMANDS[command](project), project, "src/main.py", "config.yaml")
    assert _snapshot(project) == before


@pytest.mark.parametrize("command", [*COMMANDS, "sim.batch, another sweep, --force"],
                         ids=[*COMMANDS, "batch_other_sweep_force"])
def test_a_file_a_user_added_to_an_output_folder_is_never_deleted(tmp_path, capsys, command):
    """Replacing commands refuse; sim.batch, which writes its folder in place, keeps the file."""
    function = COMMANDS.get(command, _batch_other_sweep_force)
    out = tmp_path / "out"
    assert COMMANDS.get(command, _batch)(out) == 0
    notes = out / "analysis" / "notes.md"
    notes.parent.mkdir(exist_ok=True)
    notes.write_text("my notes\n")
    before = _snapshot(out)
    capsys.readouterr()
    if "batch" in command:
        assert function(out) == 0
        assert notes.read_text() == "my notes\n"
    else:
        _refused(capsys, function(out), out, "analysis/notes.md")
        assert _snapshot(out) == before


@pytest.mark.parametrize("command", ["sim.run", "sim.compare", "sim.benchmark"])
def test_an_output_file_edited_since_it_was_written_is_kept(tmp_path, capsys, command):
    out = tmp_path / "out"
    assert COMMANDS[command](out) == 0
    edited = next(p for p in sorted(out.rglob("*.md")) + sorted(out.rglob("*.yaml")))
    edited.write_text(edited.read_text() + "my remark\n")
    before = _snapshot(out)
    capsys.readouterr()
    _refused(capsys, COMMANDS[command](out), out, "changed since written")
    assert _snapshot(out) == before


@pytest.mark.parametrize("command", ["sim.run", "sim.compare", "sim.benchmark", "sim.batch"])
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_the_manifest_lists_every_file_written_and_a_rerun_replaces_the_folder(tmp_path, capsys, command):
    out = tmp_path / "out"
    for _ in range(2):
        assert COMMANDS[command](out) == 0
        files = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()} - {outputs.MARKER}
        assert set(outputs.read_manifest(out)) == files and files
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.endswith(".yaml")) == ["out"]


def test_batch_force_into_the_working_folder_deletes_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name in ("plots/figure.png", "chunks/data.parquet", "results.csv", "sweep.json"):
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_text(name)
    sweep = _sweep(tmp_path.parent, name=f"{tmp_path.name}.yaml")
    before = _snapshot(tmp_path)
    from sim.batch import __main__ as batch
    code = batch.main([str(sweep), "--out", ".", "--force", "--workers", "1", "--quiet", "--no-plots"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert _snapshot(tmp_path) == before


def test_batch_force_deletes_only_the_files_of_the_other_sweep(tmp_path, capsys):
    out = tmp_path / "out"
    assert _batch(out) == 0
    (out / "plots").mkdir(exist_ok=True)
    (out / "plots" / "mine.png").write_text("a user's figure")
    capsys.readouterr()
    _refused(capsys, _batch_other_sweep_force(out), out, "plots/mine.png")
    assert (out / "plots" / "mine.png").read_text() == "a user's figure"
    (out / "plots" / "mine.png").unlink()
    assert _batch_other_sweep_force(out) == 0


_SLOW_PLUGIN = """
import time
from controllers import Controller, register

@register("sleepy")
class Sleepy(Controller):
    def __call__(self, observation):
        time.sleep(0.05)
        return 0.0
"""


def test_a_killed_run_leaves_no_staging_folder_for_ever(tmp_path):
    plugin = tmp_path / "sleepy_plugin.py"
    plugin.write_text(_SLOW_PLUGIN)
    runs = tmp_path / "runs"
    runs.mkdir()
    command = [sys.executable, "-m", "sim.run", "--plugin", str(plugin), "--ctrl", "sleepy", "--duration", "5",
               "--out", str(runs / "slow")]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while not any(p.name.startswith(".") for p in runs.iterdir()):
        assert process.poll() is None and time.monotonic() < deadline, "the run never started"
        time.sleep(0.1)
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert any(p.name.startswith(".") for p in runs.iterdir())  # what the killed run left
    assert _run(runs / "next") == 0
    assert sorted(p.name for p in runs.iterdir()) == ["next"]


_RACER = """
import os, sys, time
real = os.rename
def slow_rename(a, b):  # widens the window between a check and the swap of the folders
    time.sleep(0.3)
    real(a, b)
os.rename = slow_rename
from sim import run
sys.exit(run.main(["--ctrl", sys.argv[1], "--duration", "0.2", "--out", sys.argv[2]]))
"""


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_two_runs_finishing_into_one_folder_at_once_each_leave_a_complete_folder(tmp_path):
    out = tmp_path / "shared"
    assert _run(out) == 0  # an earlier run, so both racers replace a folder
    racer = tmp_path / "racer.py"
    racer.write_text(_RACER)
    env = {**os.environ, "PYTHONPATH": os.getcwd()}
    processes = [subprocess.Popen([sys.executable, str(racer), name, str(out)], env=env,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for name in ("pd", "pid")]
    results = [(p.wait(timeout=120), p.stderr.read()) for p in processes]
    assert [code for code, _ in results] == [0, 0], results
    assert not any("Traceback" in err for _, err in results), results
    winner = json.loads((out / "metrics.json").read_text())["controller"]
    assert winner in ("pd", "pid")
    assert f"controller: {winner}" in (out / "config.yaml").read_text()
    assert outputs.not_written_here(out) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["racer.py", "shared"]


@pytest.mark.parametrize("command, argv", [
    ("sim.run", ["--ctrl", "nosuch"]),
    ("sim.run", ["--duration", "-1"]),
    ("sim.compare", ["--road", "nosuch"]),
    ("sim.benchmark", ["--ctrl", "nosuch"]),
    ("sim.batch", ["csv_missing"]),
], ids=["run_ctrl", "run_duration", "compare_road", "benchmark_ctrl", "batch_missing_csv"])
def test_no_folder_is_created_before_the_input_is_validated(tmp_path, capsys, command, argv):
    import importlib

    module = importlib.import_module({"sim.batch": "sim.batch.__main__"}.get(command, command))
    out = tmp_path / "new" / "deeper" / "out"
    if argv == ["csv_missing"]:
        sweep = _sweep(tmp_path, "controllers: [passive]\nduration_s: 0.1\n"
                       f"roads: {{csv: {{path: {str(tmp_path / 'absent.csv')!r}}}}}\n")
        argv = [str(sweep), "--workers", "1", "--quiet"]
    assert module.main([*argv, "--out", str(out)]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not (tmp_path / "new").exists()


@pytest.mark.render
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_ci_artifacts_keep_other_files_and_never_overwrite_one(tmp_path, capsys):
    from render import ci_artifacts

    out = tmp_path / "artifacts"
    out.mkdir()
    (out / "coverage.xml").write_text("another job's artifact")
    (out / "manifest.json").write_text("another job's manifest")
    _refused(capsys, ci_artifacts.main(["--out", str(out), "--duration", "0.3"]), out, "manifest.json")
    assert sorted(p.name for p in out.iterdir()) == ["coverage.xml", "manifest.json"]
    (out / "manifest.json").unlink()
    assert ci_artifacts.main(["--out", str(out), "--duration", "0.3"]) == 0
    assert (out / "coverage.xml").read_text() == "another job's artifact"
    assert set(outputs.read_manifest(out)) == {*ci_artifacts.VIDEOS, "manifest.json"}
    assert ci_artifacts.main(["--out", str(out), "--duration", "0.3"]) == 0  # its own files: replaced


def test_a_manifest_that_names_a_file_outside_its_folder_never_removes_it(tmp_path, capsys):
    out = tmp_path / "out"
    assert _run(out) == 0
    outside = tmp_path / "thesis.tex"
    outside.write_text("years of work")
    manifest = json.loads((out / outputs.MARKER).read_text())
    manifest["files"]["../thesis.tex"] = "0" * 64
    (out / outputs.MARKER).write_text(json.dumps(manifest))
    assert _run(out) == 0
    assert outside.read_text() == "years of work"
