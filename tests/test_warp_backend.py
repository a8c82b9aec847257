"""``--backend warp`` (sim.batch.warp_backend): MuJoCo Warp's float32 worlds against the C float64 loop.

The reference is the C batched loop (``run_batched_episodes``, bit for bit the episode loop:
tests/test_compiled_loop.py) on the same plants, roads and controllers. The Warp
traces are float32 arithmetic: the error of every column, as a fraction of that column's
peak in the C trace, is held to ``TOLERANCE`` (measured on Warp's CPU device: at most
1.2e-5, the PID's force on the bump, docs/warp.md). The tests that run Warp are slow (its CPU
device costs about 13 ms per physics step whatever the worlds, and its kernels compile for
about 30 s on first use); they skip, saying why, where mujoco_warp is not installed.
"""

import dataclasses
import importlib.util
import sys

import numpy as np
import pytest

from sim.batch.__main__ import main

HAS_WARP = importlib.util.find_spec("mujoco_warp") is not None


def needs_warp(test):
    """Skipped, saying why, without mujoco_warp; and in the slow tier: mujoco_warp's import and Warp's start cost
    about 7 s of CPU in each process that runs one (measured: 7.3 s of 15.9 for these files' fast cases)."""
    skip = pytest.mark.skipif(not HAS_WARP, reason="mujoco_warp is not installed (the warp extra: pip install -e '.[warp]')")
    return pytest.mark.slow(skip(test))


TOLERANCE = 5e-5  # of each column's peak: float32 state and kernels against float64 (measured: up to 1.2e-5)
COLUMNS = ("Y1", "Y1_dot", "Y2", "Y2_dot", "F", "body_acc")

SWEEP = """description: a small sweep for the warp backend's tests
base_config: configs/default.yaml
duration_s: {duration}
controllers: [{controllers}]
roads:
  step: {{}}
seeds: [0]
plants:
  - name: nominal
  - name: m1 +/-20 %
    m1: {{values: [-0.2, 0.2]}}
"""


def _sweep(tmp_path, controllers="passive, pid, skyhook", duration=0.05):
    path = tmp_path / "sweep.yaml"
    path.write_text(SWEEP.format(controllers=controllers, duration=duration))
    return path


def _refused(capsys, tmp_path, argv, start):
    out = tmp_path / "out"
    code = main([*argv, "--out", str(out), "--quiet", "--no-plots"])
    err = capsys.readouterr().err
    lines = err.splitlines()  # Warp's own line on a machine without a GPU is not among them (require_warp)
    assert code == 2, err
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("python -m sim.batch: error: " + start), err
    assert not out.exists()  # before any work
    return lines[0]


def test_without_mujoco_warp_the_option_says_how_to_install_it(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "mujoco_warp", None)
    line = _refused(capsys, tmp_path, [str(_sweep(tmp_path)), "--backend", "warp"],
                    "--backend warp needs the warp extra (mujoco_warp is not installed)")
    assert "pip install -e '.[warp]' in a checkout, or pip install 'quarter-bus[warp]'" in line


@needs_warp
def test_a_controller_the_warp_loop_cannot_run_is_refused(capsys, tmp_path):
    line = _refused(capsys, tmp_path, [str(_sweep(tmp_path, "pid, lqr")), "--backend", "warp"],
                    "--backend warp: lqr on quarter_bus: ")
    assert "use --backend c" in line
    line = _refused(capsys, tmp_path, [str(_sweep(tmp_path, "pid, sa_skyhook")), "--backend", "warp"],
                    "--backend warp: sa_skyhook on quarter_bus: its law (a semi-active one) has no Warp kernel")
    assert "use --backend c" in line


def test_a_compiled_law_without_a_warp_kernel_is_no_law_of_the_warp_loop():
    """lqr has a compiled law (the linear state-space one), which warp_kernels does not write out: the Warp
    loop must not take it (it would run as no force at all)."""
    from sim.batch import warp_backend
    from sim.batch.compiled_loop import law_of
    from sim.config import load_config
    from sim.suite.episode import build_controller

    config = load_config(None)
    for name in ("lqr", "preview_lqr", "sa_skyhook", "sa_hybrid_onoff"):  # linear or semi-active: no Warp kernel
        assert law_of(build_controller(config, name)) is not None, name
        assert warp_backend.law_and_limit(build_controller(config, name)) is None, name
    assert warp_backend.law_and_limit(build_controller(config, "pid")) is not None


@needs_warp
def test_the_bus_robustness_sweep_is_refused_at_its_first_controller_without_a_warp_kernel(capsys, tmp_path):
    """The half and full bus run (tests/test_warp_bus.py); the sweep's nn, whose law has no Warp kernel, does not."""
    line = _refused(capsys, tmp_path, ["configs/sweeps/bus-robustness.yaml", "--backend", "warp"],
                    "--backend warp: nn on full_bus: its law (the nn's) has no Warp kernel")
    assert "the warp loop runs passive, the PID family and the sky/ground dampers" in line


@needs_warp
def test_workers_do_not_apply_to_the_warp_backend(capsys, tmp_path):
    _refused(capsys, tmp_path, [str(_sweep(tmp_path)), "--backend", "warp", "--workers", "2"],
             "--backend warp runs its chunks on one device in this process: --workers does not apply")


@needs_warp
def test_a_chunk_beyond_the_free_memory_is_refused(monkeypatch, capsys, tmp_path):
    from sim.batch import warp_cli

    monkeypatch.setattr(warp_cli, "host_memory", lambda: 10_000)  # 10 kB: no copy fits
    monkeypatch.setattr(warp_cli, "free_memory", lambda device: 10_000)
    line = _refused(capsys, tmp_path, [str(_sweep(tmp_path)), "--backend", "warp"],
                    "--backend warp: a chunk of 3 copies needs about ")
    assert "lower --chunk-size" in line


@needs_warp
def test_a_model_with_nq_not_nv_is_refused_by_the_warp_loop(monkeypatch, capsys, tmp_path):
    """Its kernels read qvel at qpos's addresses, as the C batched loops do (``dofs_reason``); no project model
    has a ball or free joint: one given in place of the vehicle's."""
    import mujoco

    from sim.batch import warp_cli

    free = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body><freejoint/><geom size=".1" mass="1"/></body></worldbody></mujoco>')
    monkeypatch.setattr(warp_cli, "_host_and_bytes", lambda run, steps: (free, (1, 1)))
    line = _refused(capsys, tmp_path, [str(_sweep(tmp_path)), "--backend", "warp"],
                    "--backend warp: quarter_bus: nq 7 != nv 6 (a ball or free joint)")
    assert "use --backend c" in line


def test_refusing_a_warp_law_leaves_torch_unimported():
    """The Warp refusal asks each controller for its compiled law; the nn's check must not import torch (the
    nn's module, and with it torch, is loaded only where an nn controller exists)."""
    import subprocess

    code = ("import sys\n"
            "from sim.batch.compiled_loop import law_and_reason\n"
            "from sim.config import load_config\n"
            "from sim.suite.episode import build_controller\n"
            "config = load_config(None)\n"
            "for name in ('pid', 'lqr', 'skyhook'):\n"
            "    law_and_reason(build_controller(config, name))\n"
            "print('torch' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False"]


@needs_warp
def test_the_memory_estimate_per_copy_is_the_worlds_data_and_the_trace():
    from sim.batch import warp_backend
    from sim.config import load_config

    host = warp_backend.plant_model(load_config("configs/default.yaml").plant, 0.001, "RK4")
    (device, host_rows), (device_long, host_long) = (warp_backend.bytes_per_world(host, s) for s in (0, 5000))
    assert 1_000 < device < 1_000_000 and host_rows == 0  # a 3-dof model's data per world: kilobytes
    assert device_long - device == 5000 * 5 * 4 and host_long == 5000 * 10 * 8  # the rows, float32 and float64


def _plants(config):
    p = config.plant
    return [p, dataclasses.replace(p, m1=p.m1 * 1.2, k1=p.k1 * 0.8, c2=p.c2 * 1.5),
            dataclasses.replace(p, m1=p.m1 * 0.8, m2=p.m2 * 1.1, c1=p.c1 * 1.2, k2=p.k2 * 0.9)]


def _worst_errors(reference, warp):
    """{column: the largest |warp - C| over the copies, as a fraction of that copy's C peak}."""
    worst = {}
    for column in COLUMNS:
        fractions = []
        for c, w in zip(reference, warp):
            a, b = getattr(c.trace, column), getattr(w.trace, column)
            assert a.shape == b.shape
            fractions.append(np.abs(a - b).max() / np.abs(a).max())
        worst[column] = max(fractions)
    return worst


# Shorter lead-ins, the same events (Warp's CPU device costs ~40 ms of CPU a control step here): the bump
# starts 0.5 m ahead (the default 2 m: 0.15 s more of the bus at rest on level road), the window still ending
# 0.1 s after it; the ISO road's amplitude ramps in over 2 m (the default 5 m: 0.15 s more of a faint road),
# the window still holding 0.35 s of the whole road after the ramp.
BUMP_NEAR = ["roads.bump.start_m=0.5"]
ISO_SHORT_RAMP = ["roads.iso.fade_in_m=2.0"]


@needs_warp
@pytest.mark.slow
@pytest.mark.parametrize("road, controller, duration, overrides", [
    ("step", "pid", 0.4, []), ("bump", "pid", 0.45, BUMP_NEAR), ("iso", "pid", 0.45, ISO_SHORT_RAMP),
    ("bump", "skyhook", 0.45, BUMP_NEAR),
])
def test_warp_traces_match_the_c_float64_loop_to_float32_rounding(road, controller, duration, overrides):
    from sim.batch import warp_loop
    from sim.batch.batched import run_batched_episodes
    from sim.config import load_config

    config = load_config("configs/default.yaml", [f"simulation.duration_s={duration}", *overrides])
    plants = _plants(config)  # each world its own plant: the per-world model fields are exercised
    reference = run_batched_episodes(config, plants, controller, road, 0)
    warp = warp_loop.run(config, plants, controller, road, 0)
    for c, w in zip(reference, warp):
        assert w.status == "ok"
        assert np.array_equal(c.trace.t, w.trace.t) and np.array_equal(c.trace.W, w.trace.W)
        assert np.abs(c.trace.Y1).max() > 0.005  # the road moved the bus within the window
    worst = _worst_errors(reference, warp)
    assert max(worst.values()) < TOLERANCE, worst
    assert max(worst.values()) > 1e-9, worst  # float32: were it bit for bit, the C loop ran twice
    # different plants give different traces, so a world did not run another's plant
    assert np.abs(warp[0].trace.Y1 - warp[1].trace.Y1).max() > 100 * TOLERANCE * np.abs(warp[0].trace.Y1).max()
    for c, w in zip(reference, warp):
        assert w.metrics["rms_body_acc_m_s2"] == pytest.approx(c.metrics["rms_body_acc_m_s2"], rel=1e-4)
        assert w.metrics["peak_deflection_m"] == pytest.approx(c.metrics["peak_deflection_m"], rel=1e-4)


@needs_warp
@pytest.mark.slow
def test_the_sweep_through_warp_gives_the_c_sweep_s_metrics(tmp_path, capsys):
    import pandas as pd

    # 50 ms of the step (its 20-ms rise within): the test is the CLI's way through Warp, each run's row and its
    # metrics in C's table; how well float32 follows float64 over a window is the trace test's above
    sweep = _sweep(tmp_path, duration=0.05)
    assert main([str(sweep), "--backend", "warp", "--out", str(tmp_path / "w"), "--quiet", "--no-plots"]) == 0
    err = capsys.readouterr().err
    assert "  pid on quarter_bus, 3 runs: warp batched loop on cpu" in err or "on cuda" in err, err
    assert main([str(sweep), "--out", str(tmp_path / "c"), "--quiet", "--no-plots", "--workers", "1"]) == 0
    warp = pd.read_parquet(tmp_path / "w" / "results.parquet").set_index("run_id").sort_index()
    c = pd.read_parquet(tmp_path / "c" / "results.parquet").set_index("run_id").sort_index()
    assert list(warp.index) == list(c.index) and len(c) == 9
    assert (warp["status"] == "ok").all()
    for column in ("rms_body_acc_m_s2", "peak_deflection_m", "peak_dynamic_tyre_force_n"):
        np.testing.assert_allclose(warp[column], c[column], rtol=1e-4)
    # a C run's folder is another sweep's for the warp backend: the two never mix
    code = main([str(sweep), "--backend", "warp", "--out", str(tmp_path / "c"), "--quiet", "--no-plots"])
    assert code == 2 and "holds the output of a different sweep" in capsys.readouterr().err


@needs_warp
@pytest.mark.slow
def test_a_copy_past_the_divergence_bound_is_run_alone_by_the_c_episode_loop(monkeypatch):
    from sim.batch import warp_loop
    from sim.batch.eligibility import ALONE, TAKEN
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_episode

    config = load_config("configs/default.yaml", ["simulation.duration_s=0.05"])
    plants = _plants(config)
    monkeypatch.setattr(warp_loop, "DIVERGED_LIMIT", 0.05)  # the step's 0.1 m drives every wheel past it
    before = TAKEN[("pid", ALONE)]
    results = warp_loop.run(config, plants, "pid", "step", 0)
    assert TAKEN[("pid", ALONE)] - before == len(plants)
    for plant, result in zip(plants, results):
        alone = run_fast_episode(warp_loop.copy_config(config, plant), "pid", "step", 0)
        assert np.array_equal(result.trace.Y1, alone.trace.Y1) and result.metrics == alone.metrics


@needs_warp
def test_a_plant_field_that_is_not_per_world_in_mujoco_warp_is_refused():
    import mujoco_warp

    from sim.batch import warp_backend
    from sim.config import load_config

    plants = _plants(load_config("configs/default.yaml"))
    host = warp_backend.plant_model(plants[0], 0.001, "RK4")
    fields = {f.name for f in dataclasses.fields(mujoco_warp.Model)}
    per_world = {f.name for f in dataclasses.fields(mujoco_warp.Model) if warp_backend.per_world(f.type)}
    rows = warp_backend.plant_fields(host, plants, 0.001, "RK4", fields, per_world)
    assert {"body_mass", "tendon_stiffness", "tendon_damping", "tendon_lengthspring"} <= set(rows)
    assert all(len(values) == len(plants) for values in rows.values())
    with pytest.raises(ValueError, match=r"model field \w+ differs between the plants and is not per world"):
        warp_backend.plant_fields(host, plants, 0.001, "RK4", fields, per_world - {"body_mass"})
