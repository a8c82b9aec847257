"""--plugin everywhere: README's example as written, sim.batch (its local and dask workers), sim.compare,
render.compare (sim.benchmark's is in tests/test_benchmark.py)."""

import pathlib
import re
import shlex
import textwrap

import pandas as pd
import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent


def _readme_example():
    """(file name, code, command, config text) of README's plugin example, read from README.md itself."""
    text = (ROOT / "README.md").read_text()
    start = text.index("Your own controller is one registered class")
    block = text[start:]
    name = re.search(r"save as `([^`]+\.py)`", block).group(1)
    command = re.search(r"`(python -m sim\.run --plugin [^`]+)`", block).group(1)
    config = re.search(r"`(controllers: \{[^`]+\})`", block).group(1)
    code = re.search(r"```python\n(.*?)```", block, re.S).group(1)
    return name, code, command, config


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_readmes_plugin_example_runs_as_written(tmp_path):
    """In a fresh folder, as a reader would: the file README names, the command it prints with its config line.
    The command as printed, without the config, is docs/checks/test_docs_examples.py's (README's saved block,
    its exit code and stderr): here it runs once, with the config file, whose values must reach the run."""
    import os
    import subprocess
    import sys

    name, code, command, config = _readme_example()
    (tmp_path / name).write_text(code)
    (tmp_path / "mine.yaml").write_text(config + "\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    argv = [sys.executable, *shlex.split(command)[1:]]  # "python" is this interpreter
    done = subprocess.run([*argv, "--config", "mine.yaml", "--duration", "0.5", "--out", "o2"], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "soft_sky" in done.stdout
    written = (tmp_path / "o2" / "config.yaml").read_text()
    assert "soft_sky" in written and "5000" in written


_PLUGIN = textwrap.dedent('''
    from dataclasses import dataclass
    from controllers import Controller, register

    @register("plugin_sky")
    class PluginSky(Controller):
        @dataclass(frozen=True)
        class Params:
            c_sky: float = 4000.0
        def __call__(self, observation):
            return self.clip(-self.params.c_sky * observation["body_velocity"])
''')

_SWEEP = """
duration_s: 0.2
controllers: [plugin_sky, passive]
roads: {step: {}}
seeds: [0, 1]
plants:
  - name: nominal
"""


@pytest.mark.cluster
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_a_plugin_controller_runs_in_a_sweep_on_local_workers_and_on_dask(tmp_path):
    from distributed import LocalCluster

    from sim.batch import __main__ as batch

    plugin = tmp_path / "plugin_sky.py"
    plugin.write_text(_PLUGIN)
    path = tmp_path / "sweep.yaml"
    path.write_text(_SWEEP)
    common = ["--plugin", str(plugin), "--quiet", "--no-plots", "--chunk-size", "1"]
    assert batch.main([str(path), "--out", str(tmp_path / "pool"), "--workers", "2", *common]) == 0
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        assert batch.main([str(path), "--out", str(tmp_path / "dask"), "--scheduler", cluster.scheduler_address,
                           *common]) == 0
    pool = pd.read_parquet(tmp_path / "pool" / "results.parquet").drop(columns="wall_time_s")
    assert (pool["status"] == "ok").all() and set(pool["controller"]) == {"plugin_sky", "passive"}
    assert (pool[pool["controller"] == "plugin_sky"]["peak_force_n"] > 0).all()
    dask = pd.read_parquet(tmp_path / "dask" / "results.parquet").drop(columns="wall_time_s")
    pd.testing.assert_frame_equal(pool, dask)
    assert "repeated runs" in (tmp_path / "pool" / "summary.md").read_text()


def test_a_sweep_naming_a_plugin_controller_without_plugin_is_one_line(tmp_path, capsys):
    from sim.batch import __main__ as batch

    path = tmp_path / "sweep.yaml"
    path.write_text(_SWEEP.replace("plugin_sky", "plugin_missing"))
    assert batch.main([str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


@pytest.mark.render
@pytest.mark.parametrize("road", ["iso", "sine", "chirp", "bumps", "csv"])
def test_render_compare_takes_every_road_of_sim_run_and_a_plugin(tmp_path, capsys, road):
    from render import compare

    plugin = tmp_path / f"render_sky_{road}.py"
    plugin.write_text(_PLUGIN.replace("plugin_sky", f"render_sky_{road}"))
    out = tmp_path / f"{road}.mp4"
    code = compare.main(["--plugin", str(plugin), "--ctrl", f"passive,render_sky_{road}", "--road", road,
                         "--duration", "0.3", "--video-size", "320x180", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 0, err  # without an OpenGL backend this fails with its one line, as every render test
    assert out.stat().st_size > 0


@pytest.mark.render
def test_render_draws_the_iso_road_the_episode_drove():
    from render.episodes import episode_road
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_episode

    config = load_config(None, ["run.road=iso", "run.seed=7", "simulation.duration_s=0.2"])
    drawn = episode_road(config, "iso")
    trace = run_fast_episode(config, "passive", "iso", 7).trace
    assert [drawn.height(t) for t in trace.t[::50]] == pytest.approx(list(trace.W[::50]), abs=1e-12)


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_sim_compare_takes_a_plugin_controller(tmp_path, capsys):
    from sim import compare

    plugin = tmp_path / "compare_sky.py"
    plugin.write_text(_PLUGIN.replace("plugin_sky", "compare_sky"))
    out = tmp_path / "cmp"
    assert compare.main(["--plugin", str(plugin), "--ctrl", "compare_sky", "--duration", "0.3", "--no-robustness",
                         "--out", str(out)]) == 0, capsys.readouterr().err
    text = (out / "comparison.md").read_text()
    assert len(re.findall(r"^\| compare_sky +\|", text, re.M)) == 2  # the paper's plant and the 20 kN one
