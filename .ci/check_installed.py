"""CI: the installed package works like the checkout (issue 9).

Builds the project as a wheel from a copy of the source (so the checkout gets no build/ folder),
installs it with ``pip install --no-deps`` into a fresh virtual environment that reuses the
dependencies of the running one through a ``.pth`` line (nothing is downloaded, torch included),
and runs, from an unrelated folder, ``python -m sim.run --ctrl nn`` (shipped weights,
configs/default.yaml) and ``python -m sim.batch`` on the shipped robustness sweep, shortened
(``--short``, the default: its base config and two of its plant groups, 0.2-s episodes, pid and nn) or whole
(``--full``). That folder holds a module or package under each of the project's top-level names
but sim (``models.py``, ``render.py``, ``configs/`` and ``controllers/`` packages, each failing on
import), as a user's working folder may (docs/guarantees.md). Checks that every module and data
file comes from the installed package, never from the checkout or that folder, and that both
commands exit 0 with their outputs written.

    python .ci/check_installed.py [--full] [--keep]
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
IGNORED = shutil.ignore_patterns(".git", ".venv", "runs", "artifacts", "build", "dist", "*.egg-info", "__pycache__",
                                 ".pytest_cache", ".hypothesis", ".benchmarks")
SHORT_SWEEP = """\
# configs/sweeps/robustness.yaml, shortened for CI: its base config (found in the package) and plants,
# 0.3-s episodes (the bump starts at 0.2 s: a shorter run is refused), two controllers (pid batched; nn, which reads the shipped weights, run alone)
description: robustness, short
base_config: configs/default.yaml
duration_s: 0.3
controllers: [pid, nn]
roads: {step: {}, bump: {}}
plants:
  - name: nominal
  - name: monte carlo
    draws: 2
    seed: 2004
    m1: {uniform: [-0.2, 0.4]}
"""
# A user's modules under the project's top-level names (``python -m`` puts the folder first on the
# path): each fails on import, so that a command that imports one fails.
SHADOWS = {"models.py": "raise ImportError('the working folder models.py was imported')\n",
           "render.py": "raise ImportError('the working folder render.py was imported')\n",
           "configs/__init__.py": "raise ImportError('the working folder configs/ was imported')\n",
           "controllers/__init__.py": "raise ImportError('the working folder controllers/ was imported')\n"}


def run(command, cwd, env, timeout=1200):
    started = time.perf_counter()
    done = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    print(f"$ {' '.join(map(str, command))}  ({time.perf_counter() - started:.1f} s, exit {done.returncode})")
    if done.returncode != 0:
        sys.stdout.write(done.stdout[-3000:] + done.stderr[-3000:])
        raise SystemExit(f"check_installed: {command[2] if len(command) > 2 else command}: exit {done.returncode}")
    return done


def main(argv: list[str]) -> int:
    full, keep = "--full" in argv, "--keep" in argv
    work = pathlib.Path(tempfile.mkdtemp(prefix="qb-installed-"))
    try:
        source, venv, elsewhere = work / "source", work / "venv", work / "elsewhere"
        shutil.copytree(ROOT, source, ignore=IGNORED)
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
        env.update(MUJOCO_GL=env.get("MUJOCO_GL", "egl"), PIP_NO_INDEX="1", PIP_DISABLE_PIP_VERSION_CHECK="1")
        # No pip of its own: this environment's pip installs into it (``pip --python``), building with
        # this environment's setuptools (no build isolation, no download).
        run([sys.executable, "-m", "venv", "--without-pip", str(venv)], work, env)
        python = venv / "bin" / "python"
        site = pathlib.Path(subprocess.run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                                           capture_output=True, text=True, check=True).stdout.strip())
        # The running environment's packages (numpy, mujoco, torch, ...), after the new venv's own.
        # A plain path line: that folder's own .pth files (an editable install of this project) are not run.
        (site / "_reuse_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
        run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "--no-build-isolation",
             "--quiet", str(source)], work, env)
        elsewhere.mkdir()
        for name, text in SHADOWS.items():
            (elsewhere / name).parent.mkdir(exist_ok=True)
            (elsewhere / name).write_text(text)
        # sim first, as every command imports it first (a script importing its own models before sim
        # gets its own: docs/guarantees.md).
        where = run([python, "-c", "import sim, configs, controllers, models, render, sim.config as c; "
                     "print(sim.__file__); print(c.DEFAULT_CONFIG_PATH); print(models.__file__); print(render.__file__); "
                     "print(configs.__file__); print(controllers.__file__); print(c.resolve_path('configs/sweeps/robustness.yaml')); "
                     "print(c.resolve_path('controllers/weights/nn_default.pt')); print(c.resolve_path('configs/roads/example_profile.csv'))"],
                    elsewhere, env).stdout.split()
        for path in where:
            if not (path.startswith(str(site)) and pathlib.Path(path).is_file()):
                raise SystemExit(f"check_installed: {path} is not a file of the installed package ({site})")
        run([python, "-m", "sim.run", "--ctrl", "nn", "--duration", "1.0"], elsewhere, env)
        metrics = json.loads((elsewhere / "runs" / "nn-step" / "metrics.json").read_text())
        config = (elsewhere / "runs" / "nn-step" / "config.yaml").read_text()
        assert metrics["status"] == "ok", metrics
        assert "controllers/weights/nn_default.pt" in config, config
        sweep = "configs/sweeps/robustness.yaml"
        if not full:
            (elsewhere / "robustness-short.yaml").write_text(SHORT_SWEEP)
            sweep = "robustness-short.yaml"
        done = run([python, "-m", "sim.batch", sweep, "--quiet", "--no-plots", "--out", "sweep"], elsewhere, env)
        table = (elsewhere / "sweep" / "results.csv").read_text().splitlines()
        print(done.stdout.splitlines()[-1])
        assert len(table) > 1, table
        print(f"check_installed: ok: the wheel, installed without the checkout, ran sim.run --ctrl nn and "
              f"sim.batch {sweep} ({len(table) - 1} runs) from {elsewhere}, beside {', '.join(SHADOWS)}")
        return 0
    finally:
        if keep:
            print(f"kept {work}")
        else:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
