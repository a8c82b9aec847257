"""Every code block of README.md and docs/*.md runs as written (issue 20).

The fenced ``bash``, ``sh`` and unlabelled blocks are shell commands; ``python`` blocks are programs;
``yaml`` blocks are files that a command of the same page names (a sweep file). Each page's
commands run in order in one ``bash`` subprocess, in a temporary copy of the checkout (so nothing
in the checkout is written), with ``PYTHONPATH`` on that copy so that its code is the code run.
A command runs exactly as written unless ``RUN_AS`` gives a reduced form (a shorter ``--duration``,
fewer seeds or draws: the table says which and why); a command that cannot run here is in
``NOT_HERE`` with the reason, which the test prints as its skip reason. Each command must end with
its expected exit code (0 unless ``EXIT`` says otherwise, then with the stderr lines it gives, one
for each run that says why) and never with a traceback. The commands that take long run in the ``slow`` tier (all but ``DEFAULT_PAGES`` and, of those, ``SLOW``);
``python -m pytest docs/checks`` runs both tiers (``-m "not slow"`` leaves the slow one out); CI runs it after README's
test command.

``FIGURES``: figures that a page gives beside the command that prints them, checked against that
command's output when it runs here.
"""

from __future__ import annotations

import dataclasses
import os
import pathlib
import re
import shlex
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAGES = ("README.md", *(f"docs/{path.name}" for path in sorted((ROOT / "docs").glob("*.md"))))
SHELL, PYTHON, FILES = ("bash", "sh", ""), ("python",), ("yaml",)
_FENCE = re.compile(r"^```([\w+-]*)\s*$")

# -- what runs, and how ----------------------------------------------------------------------------
_SHORT = "--duration 0.5"
_SHORT_WHY = "a 0.5-s episode exercises the same code as the documented length"
_SWEEP_WHY = "0.5-s episodes and 2 draws per Monte Carlo group: the same sweep code on fewer, shorter runs"

# command as written (its comment left out) -> (what runs here instead, why)
RUN_AS: dict[str, tuple[str, str]] = {
    # README.md
    "python -m sim.run --ctrl pid": (f"python -m sim.run --ctrl pid {_SHORT}", _SHORT_WHY),
    "python -m sim.run --ctrl all --config configs/paper.yaml": (
        f"python -m sim.run --ctrl all --config configs/paper.yaml {_SHORT}", _SHORT_WHY + " (nn diverges at 0.013 s)"),
    "python -m sim.run --ctrl pd --road bump --duration 3 --out runs/pd-bump --video": (
        "python -m sim.run --ctrl pd --road bump --duration 0.5 --out runs/pd-bump --video",
        "0.5 s holds the bump (0.2-0.5 s at 10 m/s) and renders 15 frames instead of 90"),
    "python -m sim.run --ctrl pid --set plant.m1=3500 --set actuator.force_limit_n=null": (
        f"python -m sim.run --ctrl pid --set plant.m1=3500 --set actuator.force_limit_n=null {_SHORT}", _SHORT_WHY),
    "python -m sim.compare": ("python -m sim.compare --duration 0.5 --no-robustness",
                              _SHORT_WHY + "; the robustness table is 176 more runs"),
    "python -m sim.benchmark": ("python -m sim.benchmark --duration 0.5 --seeds 1", _SHORT_WHY + ", one ISO seed"),
    "python -m sim.compare --vehicle full_bus --road pothole": (
        "python -m sim.compare --vehicle full_bus --road pothole --duration 0.5 --no-robustness",
        "0.5 s holds the front axle's pass over the pothole (0.2-0.3 s); the robustness table is 64 more runs"),
    "python -m sim.train --vehicle full_bus --ctrl nn_coupled --out runs/nn_coupled.pt": (
        "python -m sim.train --vehicle full_bus --ctrl nn_coupled --out runs/nn_coupled.pt --iterations 1000 --quiet",
        "2 of the 25 episodes: the same training code, the weights carried once"),
    "python -m sim.batch configs/sweeps/robustness.yaml": (
        "python -m sim.batch configs/sweeps/robustness.yaml --quiet", _SWEEP_WHY + " (the copy's sweep file, REWRITE)"),
    "python -m sim.run --vehicle full_bus --ctrl pid --road pothole --video": (
        "python -m sim.run --vehicle full_bus --ctrl pid --road pothole --video --duration 1.0",
        "1 s holds both axles' pass over the pothole (0.2-0.3 s and 0.8-0.9 s at 10 m/s)"),
    "python -m sim.benchmark --vehicle full_bus": (
        "python -m sim.benchmark --vehicle full_bus --duration 0.5 --seeds 1", _SHORT_WHY + ", one ISO seed"),
    "python -m sim.batch configs/sweeps/bus-robustness.yaml": (
        "python -m sim.batch configs/sweeps/bus-robustness.yaml --quiet", _SWEEP_WHY + " (the copy's sweep file, REWRITE)"),
    # docs/design.md
    "python bench/bench_design.py": ("python bench/bench_design.py --calls 20 --repeats 1", "fewer calls: a timing"),
    # docs/batch.md (my_sweep.yaml is its sweep-file block, saved with the reductions of SAVED)
    "python -m sim.batch my_sweep.yaml --out runs/sweeps/mine --workers 2": (
        "python -m sim.batch my_sweep.yaml --out runs/sweeps/mine --workers 2 --quiet", _SWEEP_WHY),
    # docs/bus.md
    "python -m sim.run --vehicle full_bus --ctrl pid --road pothole": (
        "python -m sim.run --vehicle full_bus --ctrl pid --road pothole --duration 1.0",
        "1 s holds both axles' pass over the pothole"),
    "python -m sim.run --vehicle half_bus --ctrl all --road bump": (
        f"python -m sim.run --vehicle half_bus --ctrl all --road bump {_SHORT}", _SHORT_WHY),
    "python -m sim.run --vehicle full_bus --ctrl skyhook --road kerb --set roads.kerb.side=right": (
        "python -m sim.run --vehicle full_bus --ctrl skyhook --road kerb --set roads.kerb.side=right --duration 1.0",
        "1 s holds the front wheels' kerb (0.33-0.67 s at 3 m/s)"),
    "python -m sim.run --vehicle full_bus --ctrl pd --road step --set bus.cg_x_m=-0.5 --set bus.corners.rl.k1=90000.0": (
        "python -m sim.run --vehicle full_bus --ctrl pd --road step --set bus.cg_x_m=-0.5 "
        f"--set bus.corners.rl.k1=90000.0 {_SHORT}", _SHORT_WHY),
    # docs/render.md
    "python -m sim.run --ctrl pid --road bump --video --still 0.35": (
        f"python -m sim.run --ctrl pid --road bump --video --still 0.35 {_SHORT}", "0.5 s holds the bump and the still"),
    "python -m sim.run --ctrl pid --road bump --video --video-size 640x360 --video-fps 25 --camera three_quarter": (
        f"python -m sim.run --ctrl pid --road bump --video --video-size 640x360 --video-fps 25 --camera three_quarter "
        f"{_SHORT}", "0.5 s holds the bump"),
    "python -m render.compare --ctrl passive,pid --road bump --out runs/compare-bump.mp4": (
        f"python -m render.compare --ctrl passive,pid --road bump --out runs/compare-bump.mp4 {_SHORT}",
        "0.5 s holds the bump"),
    "python -m render.still --ctrl pid --road bump --time 0.35 --out runs/pid-bump.png": (
        f"python -m render.still --ctrl pid --road bump --time 0.35 --out runs/pid-bump.png {_SHORT}",
        "0.5 s holds the frame at 0.35 s"),
    "python -m sim.run --vehicle full_bus --ctrl pid --road pothole --video --camera three_quarter": (
        "python -m sim.run --vehicle full_bus --ctrl pid --road pothole --video --camera three_quarter --duration 1.0",
        "1 s holds both axles' pass over the pothole"),
    "python -m render.still --vehicle full_bus --ctrl pid --road pothole --time 0.9 --camera three_quarter": (
        "python -m render.still --vehicle full_bus --ctrl pid --road pothole --time 0.9 --camera three_quarter "
        "--duration 1.0", "1 s holds the frame at 0.9 s"),
    "python -m render.compare --vehicle full_bus --ctrl passive,pid --road bump": (
        f"python -m render.compare --vehicle full_bus --ctrl passive,pid --road bump {_SHORT}", _SHORT_WHY),
    # docs/ride.md
    "python -m sim.run --vehicle full_bus --ctrl skyhook --road iso --duration 60": (
        "python -m sim.run --vehicle full_bus --ctrl skyhook --road iso --duration 2", "2 s of the same ISO road"),
    "python -m sim.run --vehicle full_bus --ctrl passive --road iso --set roads.iso.coherence_model=independent": (
        "python -m sim.run --vehicle full_bus --ctrl passive --road iso --set roads.iso.coherence_model=independent "
        "--duration 2", "2 s of the same ISO road"),
    "python -m sim.run --vehicle full_bus --ctrl passive --road iso --duration 600 --set actuator.force_limit_n=null": (
        "python -m sim.run --vehicle full_bus --ctrl passive --road iso --duration 2 --set actuator.force_limit_n=null",
        "2 s of the same ISO road"),
    # docs/rl.md
    "python -m sim.train --ctrl rl --minutes 15": (
        "python -m sim.train --ctrl rl --minutes 0.01 --envs 4 --episode-s 0.5 --quiet",
        "one short rollout of 4 buses trains and writes the weights like 15 minutes do"),
    "python -m sim.train --vehicle full_bus --ctrl rl --minutes 15": (
        "python -m sim.train --vehicle full_bus --ctrl rl --minutes 0.01 --envs 2 --episode-s 0.5 --quiet",
        "one short rollout of 2 full buses trains and writes the weights like 15 minutes do"),
    "python -m sim.run --ctrl rl --road bump": (f"python -m sim.run --ctrl rl --road bump {_SHORT}", _SHORT_WHY),
    "python -m sim.benchmark --ctrl passive skyhook lqr nn rl": (
        "python -m sim.benchmark --ctrl passive skyhook lqr nn rl --duration 0.5 --seeds 1", _SHORT_WHY),
    "python -m sim.batch configs/sweeps/rl.yaml": (
        "python -m sim.batch configs/sweeps/rl.yaml --quiet", _SWEEP_WHY + " (the copy's sweep file, REWRITE)"),
    "python -m render.compare --ctrl passive,lqr,rl --road bump": (
        f"python -m render.compare --ctrl passive,lqr,rl --road bump {_SHORT}", _SHORT_WHY),
    "python bench/bench_gym.py": ("python bench/bench_gym.py --sizes 4 --rounds 1 --seconds 0.5",
                                  "one small size, one round: the bench's code, not its figures"),
}

# file of the copy -> [(text, replacement)] made before the commands run (the sweeps' reductions)
REWRITE: dict[str, list[tuple[str, str]]] = {
    "configs/sweeps/robustness.yaml": [("duration_s: 5.0", "duration_s: 0.5"), ("draws: 80", "draws: 2")],
    "configs/sweeps/bus-robustness.yaml": [("duration_s: 5.0", "duration_s: 0.5"), ("draws: 16", "draws: 2")],
    "configs/sweeps/rl.yaml": [("duration_s: 5.0", "duration_s: 0.5"), ("draws: 20", "draws: 2")],
}

# command -> why it does not run here (printed as the skip reason)
NOT_HERE: dict[str, str] = {
    "python3 -m venv .venv && . .venv/bin/activate && pip install torch==2.13.0 && pip install -e '.[dev,rl]' "
    "&& python -m sim.run --ctrl pid": "installs from the package index into a new venv: CI runs it (.ci/run)",
    ". .venv/bin/activate && python -m pytest -q -n auto": "the test suite (tests/): CI runs it (.ci/run)",
    "pip install -e '.[dev,rl]'": "installs from the package index: CI's set-up command installs the same extras",
    "python -m sim.batch my_sweep.yaml --scheduler tcp://10.0.0.5:8786":
        "needs a dask.distributed cluster at that address (tests/test_batch_run.py runs a LocalCluster)",
    "python -m pytest tests/test_two_track.py": "a test file of this suite: the suite runs it",
    "python -m pytest tests/test_stationary.py": "a test file of this suite: the suite runs it",
}
# commands that CI runs as written: each must be a line of .ci/run
IN_CI = ("python3 -m venv .venv && . .venv/bin/activate && pip install torch==2.13.0 && pip install -e '.[dev,rl]' "
         "&& python -m sim.run --ctrl pid", ". .venv/bin/activate && python -m pytest -q -n auto")

# a command that another page gives too and runs there: run once (README.md runs this one)
SAME_AS_EARLIER = {("docs/batch.md", "python -m sim.batch configs/sweeps/robustness.yaml")}

# Commands that docs/checks/test_doc_figures.py (or docs/checks/test_validate_figures.py) runs whole, as the page writes them,
# checking their exit code, that they print no traceback, and their figures: not run a second time here
# (docs/design.md's took 170 s of CPU here, each study twice). Only commands whose output no later step of their
# page reads.
RUN_BY_DOC_FIGURES = {
    "README.md": {"python -m sim.frequency --ctrl passive,skyhook,lqr,pd",  # its peaks: test_doc_figures' FIGURES
                  "python -m sim.validate"},  # run as written by docs/checks/test_validate_figures.py, its figures checked
    "docs/design.md": {
        "python -m sim.design configs/design/quarter_iso_c.yaml", "python -m sim.design configs/design/full_iso_c.yaml",
        "python -m sim.design configs/design/quarter_power.yaml", "python -m sim.design.invariant",
        "python -m sim.design.bus_lq_table", "python -m sim.design.bus_lq_table --vehicle full_bus",
        "python -m sim.design.budgets", "python -m sim.design.budgets --readme",
        "python -m sim.design.budgets --vehicle full_bus", "python -m sim.design.budgets --vehicle full_bus --simulate", "python -m sim.design.budgets --simulate",
        "python -m sim.design.budgets --simulate --nine-roads", "python -m sim.design.budgets --vehicle full_bus --simulate --nine-roads", "python -m sim.design.budgets --vehicle half_bus --simulate --nine-roads",
        "python -m sim.design configs/design/full_power.yaml", "python -m sim.design configs/design/quarter_bump.yaml",
        "python -m sim.design configs/design/quarter_semi_active.yaml",
        "python -m sim.design configs/design/quarter_mpc.yaml",
        "python -m sim.design configs/design/quarter_preview.yaml", "python -m sim.design.preview",
        "python -m sim.design configs/design/quarter_onoff.yaml",
        "python -m sim.design configs/design/quarter_nonlinear.yaml"},
}

# command -> (exit code, what each of its stderr lines says, one pattern a line, in order)
EXIT: dict[str, tuple[int, tuple[str, ...]]] = {
    "python -m sim.run --ctrl all --config configs/paper.yaml": (
        1, (r"nn on step: diverged at t=0\.0130 s", r"nn_coupled on step: diverged at t=0\.0130 s")),
}

# (page, kind, n-th block of that kind on the page) -> (file name in the copy, [(text, replacement)], then run)
SAVED: dict[tuple[str, str, int], tuple[str, list[tuple[str, str]], list[str]]] = {
    ("README.md", "python", 1): ("my_ctrl.py", [], [f"python -m sim.run --plugin my_ctrl.py --ctrl soft_sky {_SHORT}"]),
    ("docs/controllers.md", "python", 0): (
        "my_ctrl.py", [], [f"python -m sim.run --plugin my_ctrl.py --ctrl my_skyhook {_SHORT}"]),
    ("docs/batch.md", "yaml", 0): ("my_sweep.yaml", [("duration_s: 5.0", "duration_s: 0.5"), ("draws: 100", "draws: 2")],
                                   []),
    ("docs/batch.md", "yaml", 1): ("bus_sweep.yaml", [("draws: 16", "draws: 2"), ("vehicle: full_bus",
                                                                                   "vehicle: full_bus\nduration_s: 0.5")],
                                   ["python -m sim.batch bus_sweep.yaml --quiet"]),
}

# The default steps: README's quick commands and the plugin example of docs/controllers.md (about 30 s of
# CPU: each command starts Python, MuJoCo and the project anew), run apart from the slow steps but themselves
# marked slow (over ~1.5 s of CPU each page: _cases); every other command is in the slow steps.
DEFAULT_PAGES = {"README.md", "docs/controllers.md"}
SLOW = {  # README's commands that take more than ~10 s
    "python -m sim.run --ctrl all --config configs/paper.yaml", "python -m sim.compare", "python -m sim.benchmark",
    "python -m sim.batch configs/sweeps/robustness.yaml", "python -m sim.run --vehicle full_bus --ctrl pid --road pothole --video",
    "python -m sim.benchmark --vehicle full_bus", "python -m sim.batch configs/sweeps/bus-robustness.yaml",
    "python -m sim.frequency --ctrl passive,skyhook,lqr,pd",
    "python -m sim.compare --vehicle full_bus --road pothole",
}


def _slow(page: str, command: str) -> bool:
    return page not in DEFAULT_PAGES or command in SLOW


# README: "python -m sim.run --config runs/pd-bump/config.yaml reproduces that run exactly": the folder
# as it was before that command, against after it: these files the same, byte for byte
REPRODUCES = {"python -m sim.run --config runs/pd-bump/config.yaml": ("runs/pd-bump", ("trace.csv", "video.mp4"))}


# (page, the text that gives the figure, the figure, command as written, a regex of its stdout whose group
# is the figure): the printed value, rounded to the figure's decimals, must be the figure
_LIFTOFF_BUMP = ("python -m sim.run --ctrl passive --road bump --config configs/paper.yaml --set nonlinear.tyre_liftoff=true "
                 "--set roads.bump.height_m=0.15 --set roads.bump.length_m=1.0 --out runs/liftoff-bump")
_LIFTOFF_STEP = "python -m sim.run --ctrl passive --config configs/paper.yaml --set nonlinear.tyre_liftoff=true --out runs/liftoff-step"
_LINEAR_FORMULA = (
    "python -c \"import pandas as pd; from models.quarter_bus import STANDARD_GRAVITY_M_S2 as g; "
    "t = pd.read_csv('runs/liftoff-{}/trace.csv'); ft = 500000.0 * (t.W - t.Y2) + 15020.0 * (t.W_dot - t.Y2_dot); "
    "print('linear formula: peak', round(float(ft.abs().max())), 'N, RMS Ft/static', "
    "round(float((ft ** 2).mean()) ** 0.5 / (2820.0 * g), 4))\"")
_RMS_TYRE = r"\| RMS Ft/static\s+\|\s+([\d.]+) \|"
FIGURES = (
    ("docs/nonlinear.md", "0.3802 before, 0.2053 now", "0.2053", _LIFTOFF_BUMP, _RMS_TYRE, 1),
    ("docs/nonlinear.md", "0.3802 before, 0.2053 now", "0.3802", _LINEAR_FORMULA.format("bump"),
     r"RMS Ft/static ([\d.]+)", 1),
    ("docs/nonlinear.md", "(0.2314 to 0.2311)", "0.2311", _LIFTOFF_STEP, _RMS_TYRE, 1),
    ("docs/nonlinear.md", "(0.2314 to 0.2311)", "0.2314", _LINEAR_FORMULA.format("step"), r"RMS Ft/static ([\d.]+)", 1),
)


# -- the pages' blocks -----------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Block:
    page: str
    line: int  # of the opening fence
    kind: str  # "shell", "python" or "file"
    number: int  # its place among the page's blocks of the same fence label
    label: str
    text: str


def code_blocks(page: str) -> list[Block]:
    """The fenced blocks of ``page`` in order (an unknown fence label fails: it must be planned)."""
    blocks, opened, lines, counts = [], None, [], {}
    for number, line in enumerate((ROOT / page).read_text().splitlines(), start=1):
        fence = _FENCE.match(line)
        if opened is None and fence:
            opened, lines = (number, fence.group(1)), []
        elif opened is not None and line.strip() == "```":
            start, label = opened
            kind = "shell" if label in SHELL else "python" if label in PYTHON else "file" if label in FILES else None
            assert kind, f"{page}:{start}: a ```{label} block: plan it in {__name__}"
            blocks.append(Block(page, start, kind, counts.get(label, 0), label, "\n".join(lines) + "\n"))
            counts[label] = counts.get(label, 0) + 1
            opened = None
        elif opened is not None:
            lines.append(line)
    assert opened is None, f"{page}:{opened[0]}: a block that is never closed"
    return blocks


def shell_commands(text: str) -> list[str]:
    """The commands of a shell block: continuation lines joined (their backslash-newline kept), blank
    lines and comment lines left out, and each command's trailing comment removed."""
    commands, pending = [], ""
    for line in text.splitlines():
        pending += line
        if line.endswith("\\"):
            pending += "\n"
            continue
        command, pending = pending, ""
        command = re.split(r"\s+#\s", command, maxsplit=1)[0].strip()
        if command and not command.startswith("#"):
            commands.append(command)
    return commands


@dataclasses.dataclass
class Step:
    written: str  # as the page gives it
    run: str  # what runs here
    why: str  # of the reduction ("" when none)
    slow: bool
    exit_code: int = 0
    stderr: tuple[str, ...] | None = None


def plan(page: str) -> tuple[list[Step], list[tuple[str, str]], dict[str, str]]:
    """The steps of ``page`` in order, the (command, reason) it cannot run here, and the files to save."""
    steps, not_here, files = [], [], {}
    for block in code_blocks(page):
        label = "python" if block.kind == "python" else block.label
        saved = SAVED.get((page, label, block.number))
        if saved:
            name, replacements, then = saved
            text = block.text
            for old, new in replacements:
                assert old in text, f"{page}:{block.line}: {old!r} is not in the block any more"
                text = text.replace(old, new)
            files[name] = text
            for command in then:
                steps.append(Step(command, command, "the command the page gives for it", _slow(page, command)))
            continue
        assert block.kind != "file", f"{page}:{block.line}: a ```{block.label} block: say in SAVED which command reads it"
        if block.kind == "python":
            name = f"doc_block_{pathlib.PurePath(page).stem}_{block.line}.py"
            files[name] = block.text
            steps.append(Step(f"{page}:{block.line} (python)", f"python {name}", "", _slow(page, "")))
            continue
        for command in shell_commands(block.text):
            if command in NOT_HERE:
                not_here.append((command, NOT_HERE[command]))
                continue
            if (page, command) in SAME_AS_EARLIER or command in RUN_BY_DOC_FIGURES.get(page, ()):
                continue
            run, why = RUN_AS.get(command, (command, ""))
            code, stderr = EXIT.get(command, (0, None))
            steps.append(Step(command, run, why, _slow(page, command), code, stderr))
    return steps, not_here, files


def _copy_checkout(target: pathlib.Path) -> None:
    """The checkout's files (tracked, and untracked ones git does not ignore) into ``target``."""
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                            capture_output=True)
    if listed.returncode == 0 and listed.stdout:
        names = [name for name in listed.stdout.decode().split("\0") if name]
    else:  # not a git checkout (an unpacked sdist): everything but outputs and caches
        skip = {".git", ".venv", "runs", "artifacts", "__pycache__", ".pytest_cache"}
        names = [str(p.relative_to(ROOT)) for p in ROOT.rglob("*")
                 if p.is_file() and not skip.intersection(p.relative_to(ROOT).parts)]
    for name in names:
        source = ROOT / name
        if source.is_file():
            (target / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target / name)


def _run_steps(tmp_path: pathlib.Path, page: str, steps: list[Step], files: dict[str, str]) -> list[dict]:
    copy, logs = tmp_path / "checkout", tmp_path / "logs"
    copy.mkdir()
    logs.mkdir()
    _copy_checkout(copy)
    for relative, replacements in REWRITE.items():
        path = copy / relative
        text = path.read_text()
        for old, new in replacements:
            assert old in text, f"{relative}: {old!r} is not in the file any more"
            text = text.replace(old, new)
        path.write_text(text)
    for name, text in files.items():
        (copy / name).write_text(text)
    script = ["cd " + shlex.quote(str(copy))]
    for k, step in enumerate(steps):
        if step.written in REPRODUCES:
            script.append(f"cp -r {REPRODUCES[step.written][0]} {logs}/before-{k}")
        script.append(f"start=$SECONDS; ( {step.run}\n) >{logs}/{k}.out 2>{logs}/{k}.err </dev/null; "
                      f"echo $? $((SECONDS - start)) >{logs}/{k}.rc")
    env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONPATH": str(copy), "PATH": _path_with_python()}
    subprocess.run(["bash", "-c", "\n".join(script)], env=env, timeout=3600, check=False)
    results = []
    for k, step in enumerate(steps):
        rc_file = logs / f"{k}.rc"
        code, seconds = rc_file.read_text().split() if rc_file.exists() else (None, None)
        print(f"{page}: {seconds} s, exit {code}: {step.run}")  # shown with -s, or on failure
        results.append({"step": step, "rc": None if code is None else int(code),
                        "out": (logs / f"{k}.out").read_text(errors="replace"),
                        "err": (logs / f"{k}.err").read_text(errors="replace")})
    for k, step in enumerate(steps):
        if step.written in REPRODUCES:
            folder, names = REPRODUCES[step.written]
            for name in names:
                before, after = logs / f"before-{k}" / name, copy / folder / name
                assert after.is_file() and after.read_bytes() == before.read_bytes(), \
                    f"{page}: {step.written!r} does not reproduce {folder}/{name} (or it is gone)"
    return results


def _path_with_python() -> str:
    """PATH with this interpreter's folder first, so that ``python`` is the one running the tests."""
    return os.pathsep.join([str(pathlib.Path(sys.executable).parent), os.environ.get("PATH", "")])


def _failures(results: list[dict]) -> list[str]:
    failures = []
    for result in results:
        step, rc, err = result["step"], result["rc"], result["err"]
        tail = "\n    ".join(err.strip().splitlines()[-6:])
        lines = [line for line in err.splitlines() if line.strip()]
        if rc != step.exit_code:
            failures.append(f"{step.run!r}: exit {rc}, expected {step.exit_code}\n    {tail}")
        elif "Traceback (most recent call last)" in err:
            failures.append(f"{step.run!r}: printed a traceback\n    {tail}")
        elif step.stderr is not None and not (len(lines) == len(step.stderr) and all(
                re.search(pattern, line) for pattern, line in zip(step.stderr, lines))):
            failures.append(f"{step.run!r}: expected {len(step.stderr)} stderr line(s) matching {step.stderr!r}, "
                            f"got\n    {tail}")
    return failures


def _check_figures(page_results: list[dict]) -> list[str]:
    problems = []
    for page, text, figure, command, pattern, group in FIGURES:
        for result in page_results:
            if result["step"].written != command or result["rc"] != 0:
                continue
            if " ".join(text.split()) not in " ".join((ROOT / page).read_text().split()):
                problems.append(f"{page} no longer says {text!r}")
            found = re.search(pattern, result["out"])
            decimals = len(figure.partition(".")[2])
            if not found or f"{float(found.group(group)):.{decimals}f}" != figure:
                problems.append(f"{page} gives {figure} ({text!r}); {command!r} prints "
                                f"{found.group(group) if found else 'no such line'}")
    return problems


# -- the tests -------------------------------------------------------------------------------------
def _cases():
    for page in PAGES:
        steps, _, _ = plan(page)
        for slow in (False, True):
            if any(step.slow == slow for step in steps):
                # README's quick commands take ~20 s together, controllers.md's plugin example 2.1 s of CPU: over
                # the fast tier's share (pyproject.toml markers)
                marks = [pytest.mark.slow] if slow or page in DEFAULT_PAGES else []
                yield pytest.param(page, slow, marks=marks, id=f"{page}-{'slow' if slow else 'default'}")


@pytest.mark.parametrize("page, slow", list(_cases()))
def test_the_pages_commands_run_as_written(tmp_path, page, slow):
    steps, _, files = plan(page)
    # No step of one tier reads what a step of the other writes: each tier runs alone, in its own copy.
    results = _run_steps(tmp_path, page, [s for s in steps if s.slow == slow], files)
    failures = _failures(results) + _check_figures(results)
    assert not failures, f"{page}:\n" + "\n".join(failures)


_NOT_HERE_CASES = [(c, r) for page in PAGES for c, r in plan(page)[1]]


@pytest.mark.parametrize("command, reason", _NOT_HERE_CASES, ids=[c[:50] for c, _ in _NOT_HERE_CASES])
def test_a_command_that_cannot_run_here_says_why(command, reason):
    if command in IN_CI:
        ci = (ROOT / ".ci" / "run").read_text().splitlines()
        assert command in ci, f"README's {command!r} is not run by .ci/run as written"
    pytest.skip(f"{command!r}: {reason}")


def test_every_entry_of_the_plan_is_a_command_of_a_page():
    """A table row for a command no page gives any more would hide that the page changed."""
    written = set()
    for page in PAGES:
        for block in code_blocks(page):
            if block.kind == "shell":
                written.update(shell_commands(block.text))
    planned = set(RUN_AS) | set(NOT_HERE) | set(EXIT) | {c for _, c in SAME_AS_EARLIER}
    planned |= {c for commands in RUN_BY_DOC_FIGURES.values() for c in commands}
    planned |= SLOW
    assert planned - written == set(), f"planned but no page gives: {sorted(planned - written)}"
    for page, _, _, command, _, _ in FIGURES:
        assert command in written, f"FIGURES: {command!r} is not a command of any page"


def test_the_plugin_examples_register_a_name_of_their_own():
    """docs/controllers.md's example once registered the built-in name skyhook and could never load."""
    import controllers

    for (page, label, number), (name, _, then) in SAVED.items():
        if name == "my_ctrl.py":
            text = next(b for b in code_blocks(page) if b.label == label and b.number == number).text
            registered = re.search(r'@register\("(\w+)"\)', text).group(1)
            assert registered not in controllers.names(), f"{page}: the plugin example registers {registered!r}"
            assert any(f"--ctrl {registered}" in command for command in then)


def test_a_command_left_to_the_figures_test_is_run_there_as_written():
    """RUN_BY_DOC_FIGURES must not hide a command: each is one of docs/checks/test_doc_figures.py's, run there whole
    (exit 0 expected there as here), or docs/checks/test_validate_figures.py's, and a command of its page."""
    import test_doc_figures  # this folder is on sys.path (pytest prepends a test file's folder without __init__.py)
    import test_validate_figures

    for page, commands in RUN_BY_DOC_FIGURES.items():
        written = {c for block in code_blocks(page) if block.kind == "shell" for c in shell_commands(block.text)}
        for command in commands:
            assert command in written, f"{page} no longer gives {command!r}"
            assert command in (*test_doc_figures.COMMANDS, test_validate_figures.COMMAND), \
                f"neither docs/checks/test_doc_figures.py nor docs/checks/test_validate_figures.py runs {command!r}"
            assert EXIT.get(command, (0,))[0] == test_doc_figures.EXIT.get(command, 0) == 0
