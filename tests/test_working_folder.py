"""The commands work whatever the user's working folder holds (issue 20).

``python -m sim.X`` puts the working folder first on sys.path, ahead of where the project is
installed; a user's ``models.py``, ``render.py``, ``configs/`` or ``controllers/`` package there
used to replace the project's and break every command. The commands run here as a user runs
them: a subprocess in such a folder, the project after it on the path (``PYTHONPATH``, where a
wheel's site-packages would be). ``sim.py`` or a ``sim/`` package cannot be protected, nor
``render.py`` for ``python -m render.X`` (docs/layout.md): Python imports it before any of the
project's code runs.
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import pytest
import yaml

from sim import config as config_module
from sim.batch import sweep as sweep_module

ROOT = pathlib.Path(__file__).resolve().parent.parent

_PLUGIN = """\
from dataclasses import dataclass
from controllers import Controller, register

@register("folder_sky")
class FolderSky(Controller):
    @dataclass(frozen=True)
    class Params:
        c_sky: float = 4000.0
    def __call__(self, observation):
        return self.clip(-self.params.c_sky * observation["body_velocity"])
"""


@pytest.fixture()
def crowded(tmp_path) -> pathlib.Path:
    """A working folder holding a module or package under each of the project's top-level names
    but sim, an unrelated configs/default.yaml, a config of the user's own and a plugin."""
    folder = tmp_path / "work"
    folder.mkdir()
    (folder / "models.py").write_text("raise ImportError('the user models.py was imported')\n")
    (folder / "render.py").write_text("raise ImportError('the user render.py was imported')\n")
    for package in ("configs", "controllers"):
        (folder / package).mkdir()
        (folder / package / "__init__.py").write_text(f"raise ImportError('the user {package}/ was imported')\n")
    (folder / "configs" / "default.yaml").write_text("name: the user's own project\n")
    (folder / "configs" / "mine.yaml").write_text("simulation: {duration_s: 0.15}\n")
    (folder / "my_ctrl.py").write_text(_PLUGIN)
    return folder


def _command(folder: pathlib.Path, *argv: str) -> subprocess.CompletedProcess:
    env = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    env.update(PYTHONPATH=str(ROOT), MUJOCO_GL=env.get("MUJOCO_GL", "egl"))
    return subprocess.run([sys.executable, "-m", *argv], cwd=folder, env=env, capture_output=True, text=True,
                          timeout=300)


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_sim_run_beside_the_users_models_render_configs_and_controllers(crowded):
    # The user's config path resolves from the working folder; the plugin there still imports.
    done = _command(crowded, "sim.run", "--plugin", "my_ctrl", "--ctrl", "folder_sky", "--config",
                    "configs/mine.yaml", "--out", "out")
    assert done.returncode == 0, done.stderr[-2000:]
    written = yaml.safe_load((crowded / "out" / "config.yaml").read_text())
    assert written["simulation"]["duration_s"] == 0.15  # configs/mine.yaml, the user's
    metrics = json.loads((crowded / "out" / "metrics.json").read_text())
    assert metrics["status"] == "ok" and metrics["rows"] == 150  # 0.15 s at the 1-ms control period
    assert metrics["metrics"]["peak_force_n"] > 0  # the plugin's law, not passive


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_sim_batch_and_its_workers_beside_the_users_modules(crowded):
    (crowded / "sweep.yaml").write_text("duration_s: 0.1\ncontrollers: [folder_sky, passive]\nroads: {step: {}}\n")
    done = _command(crowded, "sim.batch", "sweep.yaml", "--plugin", "my_ctrl", "--workers", "2",
                    "--chunk-size", "1", "--quiet", "--no-plots", "--out", "sweep")
    assert done.returncode == 0, done.stderr[-2000:]
    rows = (crowded / "sweep" / "results.csv").read_text().splitlines()
    assert len(rows) == 3 and all(",ok," in row for row in rows[1:]), rows


@pytest.mark.render
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_render_still_beside_the_users_models_configs_and_controllers(crowded):
    # render.py itself is the one name render's commands cannot protect, as sim.py is for sim's.
    (crowded / "render.py").unlink()
    done = _command(crowded, "render.still", "--ctrl", "pid", "--duration", "0.3", "--time", "0.1",
                    "--video-size", "64x48", "--out", "still.png")
    assert done.returncode == 0, done.stderr[-2000:]
    assert (crowded / "still.png").stat().st_size > 0


def test_a_shipped_sweep_takes_the_shipped_base_config_beside_a_users_configs_default(crowded, monkeypatch):
    monkeypatch.chdir(crowded)
    sweep = sweep_module.load_sweep("configs/sweeps/robustness.yaml")
    assert sweep.runs and sweep.runs[0].config.actuator.force_limit_n == 20000.0  # the shipped default's
    # The user's own sweep naming configs/default.yaml means the user's file: the working folder first.
    (crowded / "sweep.yaml").write_text("base_config: configs/default.yaml\ncontrollers: [passive]\n")
    with pytest.raises(ValueError, match=r"configs/default.yaml: name: unknown key"):
        sweep_module.load_sweep("sweep.yaml")


def test_resolve_path_prefers_the_shipped_file_only_for_paths_written_in_shipped_files(crowded, monkeypatch):
    monkeypatch.chdir(crowded)
    shipped = config_module.CONFIG_DIR / "default.yaml"
    assert config_module.resolve_path("configs/default.yaml") == pathlib.Path("configs/default.yaml")
    assert config_module.resolve_path("configs/default.yaml", written_in="sweep.yaml") == pathlib.Path(
        "configs/default.yaml")
    written_in = config_module.CONFIG_DIR / "sweeps" / "robustness.yaml"
    assert config_module.resolve_path("configs/default.yaml", written_in=written_in) == shipped
    assert config_module.resolve_path("configs/paper.yaml") == config_module.CONFIG_DIR / "paper.yaml"


@pytest.mark.parametrize("stem, taken", [
    ("controllers", "the project's controllers package"),
    ("models", "the project's models package"),
    ("sim", "the project's sim package"),
    ("json", "the module json ("),
], ids=["controllers", "models", "sim", "stdlib-json"])
def test_a_plugin_file_named_like_a_package_in_use_is_refused_in_one_line(tmp_path, capsys, stem, taken):
    # Imported under its stem, controllers.py would replace the project's controllers for all after it.
    plugin = tmp_path / f"{stem}.py"
    plugin.write_text(_PLUGIN)
    from sim import run

    assert run.main(["--plugin", str(plugin), "--ctrl", "folder_sky", "--duration", "0.1",
                     "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--plugin {str(plugin)!r}: its module name {stem!r} is taken by {taken}" in err
    assert err.rstrip().endswith("rename the file (e.g. my_ctrl.py)") and not (tmp_path / "out").exists()
    assert sys.modules[stem].__file__ != str(plugin)

