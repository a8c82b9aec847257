"""No tracebacks (issue 9): every entry point turns every error into one line and the right exit
code (2 bad input, 1 a run that failed, 130 Ctrl-C); a bug of the project's own shows its
traceback only behind a line that says so. One test per class of hostile input, each for every
entry point the class reaches, called in-process through ``main(argv)`` where it can be."""

import importlib
import os
import re
import signal
import subprocess
import sys
import textwrap
import time

import pytest

ENTRY_POINTS = {  # module -> arguments that make it read a config file given after them
    "sim.run": ["--duration", "0.05", "--config"],
    "sim.validate": ["--config"],
    "sim.benchmark": ["--ctrl", "pid", "--duration", "0.25", "--config"],
    "sim.train": ["--iterations", "10", "--quiet", "--config"],
    "render.still": ["--duration", "0.5", "--time", "0.1", "--config"],
    "render.compare": ["--duration", "0.5", "--config"],
}


@pytest.fixture(autouse=True)
def _in_tmp_path(monkeypatch, tmp_path):
    """Default outputs land in tmp_path (tests/conftest.py keeps each test's plugins to itself)."""
    monkeypatch.chdir(tmp_path)


def _main(module: str):
    name = "sim.batch.__main__" if module == "sim.batch" else module
    return importlib.import_module(name).main


def one_line(capsys, code: int, expected_code: int, pattern: str = "") -> str:
    """The call's stderr is one line (no traceback) and its exit code the expected one."""
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == expected_code, err
    assert len(lines) == 1 and "Traceback" not in err, err
    assert re.search(pattern, lines[0]), lines[0]
    return lines[0]


def nothing_written(folder, allowed=()):
    left = sorted(p.name for p in folder.iterdir() if p.name not in allowed)
    assert left == [], left


# --- YAML that safe_load accepts but no config can use -----------------------------------------

_BOMB = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n" for p, c in zip("abcdefgh", "bcdefghi"))
UNUSABLE_YAML = {
    "integer_key": ("plant: {1: 2500.0}\n", r"key 1 is not a name"),
    "boolean_key": ("true: 1\n", r"key True is not a name"),
    "list_key": ("? [a, b]\n: 1\n", r"a key is a list"),
    "mapping_key": ("? {a: 1}\n: 1\n", r"a key is a mapping"),
    "nesting_100000": ("[" * 100_000 + "]" * 100_000, r"nested deeper than 64 levels"),
    "integer_of_400_digits": ("plant: {m1: 1" + "0" * 400 + "}\n", r"integer 1000.* out of range"),
    "integer_of_5000_digits": ("run: {seed: 1" + "0" * 5000 + "}\n", r"of 5001 characters is out of range"),
    "integer_of_30_digits": ("roads: {bumps: {count: 1" + "0" * 30 + "}}\n", r"out of range \(\|n\| <= 2\*\*63 - 1\)"),
    "alias_bomb": (_BOMB, r"aliases expand it to more than 200,000 values"),
    "recursive_alias": ("controllers: {pid: &a {kp: [*a]}}\n", r"a recursive structure"),
    "control_character": ("plant: {m1: \x07}\n", r"unacceptable character #x0007"),
    "deep_through_aliases": ("".join(f"x{i}: &x{i} " + "[" * 30 + (f"*x{i - 1}" if i else "1") + "]" * 30 + "\n"
                                     for i in range(4)), r"nested deeper than 64 levels \(aliases expanded\)"),
}


@pytest.mark.parametrize("module", ENTRY_POINTS)
@pytest.mark.parametrize("case", UNUSABLE_YAML)
def test_yaml_no_config_can_use_is_one_line(tmp_path, capsys, module, case):
    text, pattern = UNUSABLE_YAML[case]
    path = tmp_path / "hostile.yaml"
    path.write_text(text)
    code = _main(module)([*ENTRY_POINTS[module], str(path)])
    one_line(capsys, code, 2, r"hostile\.yaml: not valid YAML at line \d+: .*" + pattern)
    nothing_written(tmp_path, {"hostile.yaml"})


@pytest.mark.parametrize("case", ["integer_key", "nesting_100000", "integer_of_400_digits", "alias_bomb",
                                  "recursive_alias"])
def test_a_sweep_file_of_unusable_yaml_is_one_line(tmp_path, capsys, case):
    text, pattern = UNUSABLE_YAML[case]
    path = tmp_path / "sweep.yaml"
    path.write_text(text)
    one_line(capsys, _main("sim.batch")([str(path), "--out", str(tmp_path / "out"), "--quiet"]), 2, pattern)
    nothing_written(tmp_path, {"sweep.yaml"})


def test_a_set_value_of_unusable_yaml_is_one_line(capsys):
    run = _main("sim.run")
    one_line(capsys, run(["--set", "plant.m1=1" + "0" * 400]), 2, r"--set 'plant.m1=1000.*is not valid YAML: integer")
    one_line(capsys, run(["--set", "plant={1: 2}"]), 2, r"is not valid YAML: key 1 is not a name")
    one_line(capsys, run(["--seed", "9" * 30]), 2, r"out of range")


def _special_files(tmp_path):
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    folder = tmp_path / "folder.yaml"
    folder.mkdir()
    large = tmp_path / "large.yaml"
    large.write_text("# padding\n" * 120_000)  # 1.2 MB of comments
    return {"/dev/zero": (r"not a regular file", "/dev/zero"), "fifo": (r"not a regular file", str(fifo)),
            "folder": (r"Is a directory", str(folder)), "over_1_MiB": (r"larger than a config may be", str(large))}


@pytest.mark.parametrize("module", [*ENTRY_POINTS, "sim.batch"])
def test_a_file_that_is_not_a_regular_small_file_is_one_line(tmp_path, capsys, module):
    """/dev/zero would be read for ever (MemoryError), a pipe would block for ever."""
    for case, (pattern, path) in _special_files(tmp_path).items():
        argv = [path, "--out", str(tmp_path / "out"), "--quiet"] if module == "sim.batch" else [*ENTRY_POINTS[module], path]
        started = time.perf_counter()
        one_line(capsys, _main(module)(argv), 2, pattern)
        assert time.perf_counter() - started < 10, case
        assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("which", ["csv", "weights"])
def test_a_road_or_weights_file_that_is_not_regular_is_one_line(tmp_path, capsys, which):
    os.mkfifo(tmp_path / "pipe")
    for path in ("/dev/zero", str(tmp_path / "pipe")):
        argv = (["--road", "csv", "--set", f"roads.csv.path={path}"] if which == "csv"
                else ["--ctrl", "nn", "--weights", path])
        one_line(capsys, _main("sim.run")([*argv, "--duration", "0.05", "--out", str(tmp_path / "out")]), 2,
                 r"not a regular file")
    assert not (tmp_path / "out").exists()


# --- sizes: estimated before any work, refused with the estimate and the limit -----------------

@pytest.mark.parametrize("module, argv", [
    ("sim.run", ["--duration", "1e9"]),
    ("sim.run", ["--duration", "1.7976931348623157e308"]),
    ("sim.run", ["--ctrl", "all", "--duration", "7000"]),
    ("sim.run", ["--road", "iso", "--set", "roads.iso.length_m=1000000000000.0"]),
    ("sim.run", ["--road", "bumps", "--set", "roads.bumps.count=100000000"]),
    ("sim.compare", ["--duration", "1e9"]),
    ("sim.benchmark", ["--duration", "1e9"]),
    ("sim.train", ["--episode-s", "1e9", "--quiet"]),
    ("sim.train", ["--iterations", "1" + "0" * 30, "--quiet"]),
    ("sim.train", ["--episode-s", "1.7976931348623157e308", "--quiet"]),
    ("sim.lyapunov", ["--settle", "1e9"]),
    ("sim.lyapunov", ["--length", "1e12"]),
    ("render.still", ["--duration", "1e9"]),
    ("render.compare", ["--duration", "1e9"]),
    ("sim.frequency", ["--points", "1000000000000"]),
], ids=["run_1e9_s", "run_max_float_s", "run_all_7000_s", "iso_1e12_m", "bumps_1e8", "compare", "benchmark", "train_episode",
        "train_iterations", "train_episode_max_float", "lyapunov_settle", "lyapunov_length", "still", "render_compare", "frequency_points"])
def test_an_unbounded_size_is_refused_with_its_estimate_and_the_limit(tmp_path, capsys, module, argv):
    started = time.perf_counter()
    line = one_line(capsys, _main(module)(argv), 2, r"the limit is")
    assert re.search(r"needs about .* of memory|would take about|\d[\d,]* \w+", line), line
    assert time.perf_counter() - started < 20
    nothing_written(tmp_path)


@pytest.mark.parametrize("plants, pattern", [
    ("  - name: mc\n    draws: 1000000000000\n    m1: {uniform: [-0.1, 0.1]}\n", r"plants\[0\]: 1,000,000,000,000 plants"),
    ("  - name: grid\n    m1: {grid: [0, 0.1, 1000000000000]}\n", r"m1.grid: 1,000,000,000,000 grid points"),
    ("  - name: grid\n    m1: {grid: [0, 0.1, 1000]}\n    k1: {grid: [0, 0.1, 1000]}\n", r"1,000,000 plants"),
], ids=["draws_1e12", "grid_1e12", "grid_product"])
def test_a_sweep_beyond_the_run_limit_is_refused_before_it_is_expanded(tmp_path, capsys, plants, pattern):
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text("controllers: [pid]\nplants:\n" + plants)
    started = time.perf_counter()
    one_line(capsys, _main("sim.batch")([str(sweep), "--out", str(tmp_path / "out"), "--quiet"]), 2,
             pattern + r".*of memory\); the limit is 100,000")
    assert time.perf_counter() - started < 20
    nothing_written(tmp_path, {"sweep.yaml"})


def test_a_sweep_of_many_seeds_times_controllers_is_refused(tmp_path, capsys):
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text("controllers: all\nseeds: [" + ", ".join(map(str, range(20_000))) + "]\n")
    one_line(capsys, _main("sim.batch")([str(sweep), "--out", str(tmp_path / "out"), "--quiet"]), 2,
             r"product of controllers, roads, seeds and plants: [\d,]+ runs .*the limit is 100,000 runs")


# --- seeds outside numpy's range -----------------------------------------------------------------

@pytest.mark.parametrize("module", ["sim.train", "sim.compare", "sim.benchmark", "sim.run", "render.still"])
@pytest.mark.parametrize("seed", ["-1", str(2**32), "99999999999999999999"])
def test_a_seed_outside_numpys_range_is_one_line(tmp_path, capsys, module, seed):
    code = _main(module)(["--seed", seed, "--duration" if module != "sim.train" else "--episode-s", "0.05"])
    one_line(capsys, code, 2, r"seed|run\.seed")
    nothing_written(tmp_path)


def test_training_seeds_must_stay_in_range_for_every_episode(capsys):
    one_line(capsys, _main("sim.train")(["--seed", str(2**32 - 1), "--episode-s", "0.05", "--iterations", "200",
                                         "--quiet"]), 2, r"the episodes take seeds 4294967295\.\.4294967298")


# --- plugin controllers ---------------------------------------------------------------------------

PLUGIN_HEAD = "from dataclasses import dataclass\nfrom controllers import Controller, register\n\n"
PLUGINS = {
    "returns_an_object": ("def __call__(self, o):\n        return object()\n", 1, r"returned <object object"),
    "returns_a_dict": ("def __call__(self, o):\n        return {'F': 1.0}\n", 1, r"returned \{'F': 1.0\}"),
    "returns_a_huge_int": ("def __call__(self, o):\n        return 10**400\n", 1, r"returned 1000.*\.\.\.; the force"),
    "raises_in_init": ("def __init__(self, *a, **k):\n        raise RuntimeError('boom')\n"
                       "    def __call__(self, o):\n        return 0.0\n", 2, r"cannot be built: RuntimeError: boom"),
    "raises_in_reset": ("def reset(self):\n        raise KeyError('state')\n"
                        "    def __call__(self, o):\n        return 0.0\n", 2, r"cannot be built: KeyError"),
    "raises_in_post_init": ("@dataclass(frozen=True)\n    class Params:\n        gain: float = 1.0\n"
                            "        def __post_init__(self):\n            raise RuntimeError('boom')\n"
                            "    def __call__(self, o):\n        return 0.0\n", 2,
                            r"controllers\.mine: C\.Params rejected the parameters: RuntimeError: boom"),
    "abstract": ("pass\n", 2, r"cannot be built: TypeError: Can't instantiate abstract class"),
    "exits_in_init": ("def __init__(self, *a, **k):\n        raise SystemExit(0)\n"
                      "    def __call__(self, o):\n        return 0.0\n", 2, r"cannot be built: .*sys.exit\(0\)"),
    "exits_in_post_init": ("@dataclass(frozen=True)\n    class Params:\n        gain: float = 1.0\n"
                           "        def __post_init__(self):\n            raise SystemExit(0)\n"
                           "    def __call__(self, o):\n        return 0.0\n", 2, r"called sys.exit\(0\) while checking"),
}


@pytest.mark.parametrize("module", ["sim.run", "render.still"])
@pytest.mark.parametrize("case", PLUGINS)
def test_a_plugin_controller_that_misbehaves_is_one_line(tmp_path, capsys, module, case):
    body, expected_code, pattern = PLUGINS[case]
    plugin = tmp_path / f"plugin_{case}_{module.replace('.', '_')}.py"
    plugin.write_text(PLUGIN_HEAD + "@register('mine')\nclass C(Controller):\n    " + body)
    extra = ["--time", "0.1", "--duration", "0.5", "--out", str(tmp_path / "f.png")] if module == "render.still" \
        else ["--duration", "0.05", "--out", str(tmp_path / "out")]
    code = _main(module)(["--plugin", str(plugin), "--ctrl", "mine", *extra])
    one_line(capsys, code, expected_code, pattern)
    if expected_code == 2:  # bad input: before any work; a failed run (1) is recorded as failed
        nothing_written(tmp_path, {plugin.name, "__pycache__"})


# --- weights files with fields of the wrong type --------------------------------------------------

@pytest.mark.parametrize("field, value, pattern", [
    ("inputs", 5, r"inputs must be a list of sensor names, not int 5"),
    ("inputs", None, r"inputs must be a list of sensor names, not NoneType"),
    ("inputs", [1, 2], r"inputs must be a list of sensor names"),
    ("alpha", "0.5", r"alpha must be a finite number, not str"),
    ("alpha", "tensor", r"alpha must be a finite number, not Tensor"),
    ("beta", float("nan"), r"beta must be a finite number, not float nan"),
])
def test_a_weights_file_with_a_field_of_the_wrong_type_is_one_line(tmp_path, capsys, field, value, pattern):
    import torch

    from sim.config import resolve_path

    document = torch.load(resolve_path("controllers/weights/nn_default.pt"), weights_only=True)
    document[field] = torch.zeros(3) if value == "tensor" else value
    path = tmp_path / "bad.pt"
    torch.save(document, path)
    for module, extra in (("sim.run", ["--ctrl", "nn", "--duration", "0.05"]), ("sim.compare", ["--duration", "0.05"]),
                          ("sim.train", ["--iterations", "10", "--quiet"])):
        out = tmp_path / ("out.pt" if module == "sim.train" else "out")
        code = _main(module)(["--weights", str(path), *extra, "--out", str(out)])
        one_line(capsys, code, 2, pattern)
    nothing_written(tmp_path, {"bad.pt"})


# --- CSV roads of non-physical magnitudes ---------------------------------------------------------

@pytest.mark.parametrize("rows, pattern", [
    ("0,0\n1,1e308\n2,-1e308\n3,0\n4,0\n", r"line 3: '1,1e308' is out of range: .* heights within \+/-1000 m"),
    ("0,0\n1e300,0.1\n2e300,0\n3e300,0\n", r"line 3: .* is out of range: distances within"),
    ("0,0\n1e-300,0.1\n2e-300,0\n3e-300,0\n", r"line 3: distance 1e-300 is 1e-300 m after the previous row"),
], ids=["heights_1e308", "distances_1e300", "spacing_1e-300"])
def test_a_csv_road_of_non_physical_magnitudes_is_one_line(tmp_path, capsys, rows, pattern):
    (tmp_path / "road.csv").write_text("distance_m,height_m\n" + rows)
    code = _main("sim.run")(["--road", "csv", "--set", f"roads.csv.path={tmp_path / 'road.csv'}",
                             "--duration", "0.05", "--out", str(tmp_path / "out")])
    one_line(capsys, code, 2, pattern)
    nothing_written(tmp_path, {"road.csv"})


# --- output paths that cannot be written ----------------------------------------------------------

def _hostile_outputs(tmp_path):
    return {"name_300_bytes": (str(tmp_path / ("x" * 300)), r"a name in the path is 30\d bytes long"),
            "inside_a_long_name": (str(tmp_path / ("y" * 300) / "out"), r"300 bytes long \(the limit is 255\)"),
            "path_5000_bytes": (str(tmp_path / "/".join(["z" * 200] * 25)), r"the path is \d+ bytes long"),
            "under_proc": ("/proc/self/quarter-bus-out", r"cannot write there"),
            "under_a_file": ("/dev/null/out", r"cannot write there|not a folder|exists")}


@pytest.mark.parametrize("module", ["sim.run", "sim.batch", "sim.compare", "sim.benchmark", "sim.train",
                                    "render.still", "render.compare", "render.ci_artifacts"])
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_an_output_path_that_cannot_be_written_is_one_line(tmp_path, capsys, module):
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text("controllers: [pid]\nduration_s: 0.05\n")
    suffix = {"sim.train": ".pt", "render.still": ".png", "render.compare": ".mp4"}.get(module, "")
    for case, (out, pattern) in _hostile_outputs(tmp_path).items():
        head = {"sim.batch": [str(sweep), "--quiet"], "sim.train": ["--iterations", "10", "--quiet"],
                "sim.benchmark": ["--ctrl", "pid"], "render.still": ["--time", "0.1"]}.get(module, [])
        seconds = "0.5" if "render" in module else "0.25" if module == "sim.benchmark" else "0.05"  # its bump: 0.2 s
        duration = [] if module in ("sim.batch", "sim.train") else ["--duration", seconds]
        code = _main(module)([*head, *duration, "--out", out + suffix])
        one_line(capsys, code, 2, pattern)
    nothing_written(tmp_path, {"sweep.yaml"})


# --- sim.train --episode-s shorter than a control period ------------------------------------------

@pytest.mark.parametrize("episode", ["0.0001", "0.0005", "0.0015"])
def test_train_episode_shorter_or_not_whole_periods_is_one_line(tmp_path, capsys, episode):
    one_line(capsys, _main("sim.train")(["--episode-s", episode, "--iterations", "10", "--quiet"]), 2,
             r"--episode-s")
    nothing_written(tmp_path)


# --- sim.lyapunov ---------------------------------------------------------------------------------

@pytest.mark.parametrize("argv", [
    ["--class", "Z"], ["--class", ""], ["--speed", "0"], ["--speed", "-1"], ["--speed", "nan"], ["--speed", "inf"],
    ["--speed", "1e300"], ["--speed", "2e-142", "--length", "2e-142"], ["--length", "0"], ["--length", "-5"], ["--length", "nan"], ["--length", "0.001"],
    ["--length", "1e12"], ["--settle", "-1"], ["--settle", "1e9"], ["--ctrl", "pid"], ["--ctrl", "bogus"],
    ["--bogus"], ["--speed", "x"],
], ids=lambda a: "_".join(a).lstrip("-") or "empty")
def test_lyapunov_bad_input_and_usage_errors_are_one_line(capsys, argv):
    one_line(capsys, _main("sim.lyapunov")([*argv, "--settle", "0.5"] if "--settle" not in argv else argv), 2,
             r"^python -m sim.lyapunov: error: ")


# --- Ctrl-C ---------------------------------------------------------------------------------------

def test_ctrl_c_in_sim_run_is_one_line_exit_130_and_nothing_half_written(tmp_path, capsys):
    plugin = tmp_path / "interrupting.py"
    plugin.write_text(PLUGIN_HEAD + textwrap.dedent("""\
        @register("interrupting")
        class C(Controller):
            calls = 0
            def __call__(self, o):
                C.calls += 1
                if C.calls == 300:
                    raise KeyboardInterrupt
                return 0.0
        """))
    out = tmp_path / "runs" / "out"
    code = _main("sim.run")(["--plugin", str(plugin), "--ctrl", "all", "--duration", "0.5", "--out", str(out)])
    one_line(capsys, code, 130, r"^python -m sim.run: interrupted \(Ctrl-C\)")
    assert not out.exists() and list((tmp_path / "runs").iterdir()) == []  # no staging folder either


@pytest.mark.slow  # 2.1 s of CPU in its sim.run process (measured at load 6-7): the imports of a fresh interpreter
def test_ctrl_c_of_a_sim_run_process_is_one_line_exit_130(tmp_path):
    """SIGINT from the terminal, to the real process, while it runs a long episode."""
    out = tmp_path / "runs" / "long"
    # The process starts with SIGINT at its default, as from a terminal: a test run started in the
    # background of a shell without job control inherits SIGINT ignored, and Python keeps it so.
    process = subprocess.Popen([sys.executable, "-m", "sim.run", "--ctrl", "pid", "--duration", "600", "--out",
                                str(out)], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env={**os.environ, "MUJOCO_GL": "egl"},
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir()):  # the staging folder
        assert process.poll() is None and time.monotonic() < deadline, process.communicate()
        time.sleep(0.1)
    time.sleep(0.5)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    lines = [line for line in err.splitlines() if line.strip()]
    assert process.returncode == 130 and lines == ["python -m sim.run: interrupted (Ctrl-C); nothing half-written "
                                                   "was left"], err
    assert not out.exists() and list((tmp_path / "runs").iterdir()) == []


# --- a missing OpenGL library ---------------------------------------------------------------------

def _osmesa_missing() -> bool:
    import ctypes.util

    return ctypes.util.find_library("OSMesa") is None


@pytest.mark.skipif(not _osmesa_missing(), reason="libOSMesa is installed here: nothing is missing")
@pytest.mark.parametrize("platform", [None, "egl"], ids=["alone", "with_PYOPENGL_PLATFORM_egl"])
@pytest.mark.parametrize("argv", [["render.still", "--time", "0.1"], ["sim.run", "--video"]])
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_a_missing_osmesa_is_one_line_without_an_ignored_exception(tmp_path, argv, platform):
    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    env.update({"MUJOCO_GL": "osmesa", **({"PYOPENGL_PLATFORM": platform} if platform else {})})
    done = subprocess.run([sys.executable, "-m", *argv, "--duration", "0.5", "--out", str(tmp_path / "o.png"
                           if argv[0] == "render.still" else tmp_path / "o")], cwd=tmp_path, capture_output=True,
                          text=True, env=env, timeout=300)
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert "MUJOCO_GL=osmesa" in lines[0] and "Exception ignored" not in done.stderr
    assert not (tmp_path / "o").exists() and not (tmp_path / "o.png").exists()


# --- a bug of the project's own --------------------------------------------------------------------

def test_a_bug_shows_its_traceback_only_behind_a_line_that_says_so(monkeypatch, capsys):
    from sim.analysis import report

    def broken(*args, **kwargs):
        return 1 / 0

    monkeypatch.setattr(report, "metric_table", broken)
    code = _main("sim.run")(["--duration", "0.05"])
    err = capsys.readouterr().err
    first = err.splitlines()[0]
    assert code == 1
    assert re.match(r"python -m sim.run: internal error \(ZeroDivisionError: division by zero\); this is a bug of "
                    r"quarter-bus, not of your input: please report it", first), first
    assert "Traceback (most recent call last)" in err and err.index("Traceback") > len(first)


# --- a model that diverges in sim.validate ---------------------------------------------------------

def test_validate_of_a_plant_the_model_cannot_hold_is_a_failed_run_in_one_line(tmp_path, capsys):
    (tmp_path / "stiff.yaml").write_text("simulation: {duration_s: 0.05}\nplant: {k2: 1.0e+12}\n")
    one_line(capsys, _main("sim.validate")(["--config", str(tmp_path / "stiff.yaml"), "--vehicle", "quarter_bus"]), 1,
             r"^python -m sim.validate: quarter_bus: .*diverged")


def test_validate_of_a_nonlinear_config_is_refused_in_one_line_before_any_work(tmp_path, capsys):
    # The linear tables would report the plant's lift-off or stops as model error.
    (tmp_path / "stops.yaml").write_text("nonlinear: {bump_stops: true}\n")
    line = one_line(capsys, _main("sim.validate")(["--config", str(tmp_path / "stops.yaml")]), 2,
                    r"^python -m sim.validate: error: --config .*stops.yaml: nonlinear.bump_stops on: ")
    assert "configs/paper.yaml" in line
    assert capsys.readouterr().out == ""  # refused before any table


# --- line breaks in what a user typed or a plugin said --------------------------------------------

def test_a_line_break_in_an_option_or_a_plugins_message_stays_one_line(tmp_path, capsys):
    line = one_line(capsys, _main("sim.run")(["--set", "bogus=1\n2", "--duration", "0.05"]), 2, r"bogus=1\\n2")
    assert "\n" not in line
    plugin = tmp_path / "multiline.py"
    plugin.write_text(PLUGIN_HEAD + "@register('multiline')\nclass C(Controller):\n    def __call__(self, o):\n"
                      "        raise RuntimeError('first line\\nsecond line')\n")
    one_line(capsys, _main("sim.run")(["--plugin", str(plugin), "--ctrl", "multiline", "--duration", "0.05",
                                       "--out", str(tmp_path / "out")]), 1, r"RuntimeError: first line second line")
