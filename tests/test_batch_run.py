"""sim.batch end to end: the same metrics alone, in a local batch and on a cluster; interruptions
and resumes; a diverging run recorded while the rest finish; another sweep's output kept."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pandas as pd
import pytest

from sim.batch import __main__ as batch
from sim.batch import results as batch_results
from sim.batch import sweep
from sim.suite.episode import run_episode
from sim.analysis.metrics import METRICS

_SWEEP = """
duration_s: 0.3
controllers: [passive, pid, nn]
roads: {step: {}, bump: {}}
plants:
  - name: nominal
  - name: mc
    draws: 3
    seed: 5
    m1: {uniform: [-0.2, 0.4]}
    c1: {normal: [0.0, 0.1]}
"""


def _write(tmp_path, text, name="sweep.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def _table(out) -> pd.DataFrame:
    return pd.read_parquet(out / "results.parquet").drop(columns="wall_time_s")


@pytest.mark.cluster
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_a_run_gives_the_same_metrics_alone_in_a_local_batch_and_on_a_cluster(tmp_path):
    from distributed import LocalCluster

    path = _write(tmp_path, _SWEEP)
    assert batch.main([str(path), "--out", str(tmp_path / "one"), "--workers", "1", "--quiet", "--no-plots"]) == 0
    assert batch.main([str(path), "--out", str(tmp_path / "pool"), "--workers", "2", "--chunk-size", "2",
                       "--quiet", "--no-plots"]) == 0
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        assert batch.main([str(path), "--out", str(tmp_path / "cluster"), "--scheduler", cluster.scheduler_address,
                           "--quiet", "--no-plots"]) == 0
    one = _table(tmp_path / "one")
    assert len(one) == 3 * 2 * 4 and (one["status"] == "ok").all()
    # The same code path on every executor: bit for bit (chunks of 2 or 256 buses included).
    pd.testing.assert_frame_equal(one, _table(tmp_path / "pool"))
    pd.testing.assert_frame_equal(one, _table(tmp_path / "cluster"))
    # Alone through run_episode: to 1e-9 relative (batched copies); nn's, whose batched copies have
    # the single run's states and forces bit for bit, exactly but for the body acceleration's figures
    # (the batch computes Y1'' from the suspension force, the single run reads the accelerometer).
    from_body_acc = {"rms_body_acc_m_s2", "peak_body_acc_m_s2", "wk_rms_body_acc_m_s2", "vdv_m_s1_75"}
    runs = {run.run_id: run for run in sweep.load_sweep(path).runs}
    for row in one.itertuples(index=False):
        run = runs[row.run_id]
        alone = run_episode(run.config, run.controller, run.road, run.seed)
        for name in METRICS:
            value = alone.metrics[name]
            got = getattr(row, name)
            if value is None:
                assert np.isnan(got), (row.run_id, name)
            elif run.controller == "nn" and name not in from_body_acc:
                assert got == value, (row.run_id, name)
            else:
                assert got == pytest.approx(value, rel=1e-9, abs=1e-300), (row.run_id, name)


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_ctrl_c_keeps_the_finished_chunks_and_the_same_command_computes_only_the_rest(tmp_path, monkeypatch, capsys):
    path = _write(tmp_path, _SWEEP)
    whole, resumed = tmp_path / "whole", tmp_path / "resumed"
    argv = ["--workers", "1", "--chunk-size", "2", "--quiet", "--no-plots"]
    assert batch.main([str(path), "--out", str(whole), *argv]) == 0
    total_chunks = len(list((whole / "chunks").glob("*.parquet")))

    written = []
    real = batch_results.write_chunk

    def interrupt_after_three(out, chunk_id, rows):
        real(out, chunk_id, rows)
        written.append(chunk_id)
        if len(written) == 3:
            raise KeyboardInterrupt

    monkeypatch.setattr(batch_results, "write_chunk", interrupt_after_three)
    assert batch.main([str(path), "--out", str(resumed), *argv]) == batch.INTERRUPTED_EXIT
    assert "interrupted" in capsys.readouterr().err
    assert sorted(p.stem for p in (resumed / "chunks").glob("*.parquet")) == sorted(written)
    assert not (resumed / "results.parquet").exists()

    written.clear()
    monkeypatch.setattr(batch_results, "write_chunk", lambda out, chunk_id, rows: (written.append(chunk_id),
                                                                                   real(out, chunk_id, rows)))
    assert batch.main([str(path), "--out", str(resumed), *argv]) == 0
    assert len(written) == total_chunks - 3  # only what was missing
    pd.testing.assert_frame_equal(_table(whole), _table(resumed))


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_a_killed_process_leaves_complete_chunks_and_a_rerun_gives_the_identical_table(tmp_path):
    text = _SWEEP.replace("controllers: [passive, pid, nn]", "controllers: [nn]").replace("draws: 3", "draws: 9")
    path = _write(tmp_path, text)
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    argv = ["--workers", "1", "--quiet", "--no-plots"]
    assert batch.main([str(path), "--out", str(whole), *argv]) == 0
    process = subprocess.Popen([sys.executable, "-m", "sim.batch", str(path), "--out", str(killed), *argv],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               env={**os.environ, "MUJOCO_GL": "egl"})
    deadline = time.monotonic() + 120
    while not list((killed / "chunks").glob("[!.]*.parquet")) if (killed / "chunks").exists() else True:
        assert process.poll() is None and time.monotonic() < deadline, "the sweep ended before it could be killed"
        time.sleep(0.01)
    process.send_signal(signal.SIGKILL)
    process.wait()
    on_disk = list((killed / "chunks").glob("[!.]*.parquet"))
    assert 0 < len(on_disk) < len(list((whole / "chunks").glob("*.parquet")))
    for file in on_disk:  # every file there is complete
        assert len(pd.read_parquet(file)) > 0
    assert batch.main([str(path), "--out", str(killed), *argv]) == 0
    pd.testing.assert_frame_equal(_table(whole), _table(killed))


def test_a_diverging_run_is_recorded_as_failed_and_the_rest_finish(tmp_path, capsys):
    # PD with the paper's unlimited force on a 1 kg body: Kd / m1 is far beyond RK4 at 1 ms.
    path = _write(tmp_path, """
        base_config: configs/paper.yaml
        duration_s: 0.3
        controllers: [pd, passive]
        plants:
          - name: nominal
          - name: feather
            m1: {values: [1.0, 1200.0], relative: false}
        """)
    out = tmp_path / "out"
    assert batch.main([str(path), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    table = pd.read_parquet(out / "results.parquet")
    failed = table[table["status"] == "failed"]
    assert list(zip(failed["controller"], failed["m1"])) == [("pd", 1.0)]
    assert failed["message"].str.startswith("diverged at t=").all()
    assert failed["overshoot_pct"].isna().all()
    ok = table[table["status"] == "ok"]
    assert len(ok) == 5 and ok["overshoot_pct"].notna().all()
    summary = (out / "summary.md").read_text()
    assert "| pd | 3 | 1 |" in summary and "| passive | 3 | 0 |" in summary
    assert sorted(p.name for p in (out / "plots").iterdir()) == ["distribution-step.png", "metrics-vs-m1.png"]
    assert "| pd | 3 | 1 |" in capsys.readouterr().out


def test_output_of_a_different_sweep_is_kept_without_force(tmp_path, capsys):
    first = _write(tmp_path, "controllers: [pid]\nduration_s: 0.1\n", "first.yaml")
    second = _write(tmp_path, "controllers: [passive]\nduration_s: 0.1\n", "second.yaml")
    out = tmp_path / "out"
    argv = ["--out", str(out), "--workers", "1", "--quiet", "--no-plots"]
    assert batch.main([str(first), *argv]) == 0
    before = _table(out)
    capsys.readouterr()
    assert batch.main([str(second), *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds the output of a different sweep" in err and "--force" in err
    pd.testing.assert_frame_equal(before, _table(out))
    assert batch.main([str(second), *argv, "--force"]) == 0
    assert list(_table(out)["controller"]) == ["passive"]
    assert json.loads((out / "sweep.json").read_text())["source"] == str(second)


def test_a_finished_sweep_run_again_computes_nothing_and_writes_the_same_table(tmp_path, capsys):
    path = _write(tmp_path, "controllers: [pid]\nduration_s: 0.1\nplants:\n  - {m1: {values: [0, 0.1]}}\n")
    out = tmp_path / "out"
    argv = ["--out", str(out), "--workers", "1", "--quiet", "--no-plots"]
    assert batch.main([str(path), *argv]) == 0
    before = _table(out)
    assert batch.main([str(path), *argv]) == 0
    assert "0 to run in 0 chunks" in capsys.readouterr().err
    pd.testing.assert_frame_equal(before, _table(out))


_FALLBACK_SWEEP = """
duration_s: 0.3
controllers: [pid]
roads: {{step: {{}}}}
plants:
  - name: mc
    draws: 3
    seed: 5
    {parameter}: {{uniform: [-0.2, 0.4]}}
"""


@pytest.mark.parametrize("vehicle, parameter", [("quarter_bus", "m1"), ("full_bus", "mass_kg")])
def test_a_batched_chunk_that_falls_back_is_run_bus_by_bus_and_a_bug_raises(tmp_path, monkeypatch, vehicle,
                                                                            parameter):
    from sim.batch import batched
    from sim.batch import execute as batch_exec
    from sim.batch.eligibility import Fallback

    text = f"vehicle: {vehicle}" + _FALLBACK_SWEEP.format(parameter=parameter)
    runs = sweep.load_sweep(_write(tmp_path, text)).runs
    expected = batch_exec.run_chunk(runs)
    where, name = ((batched, "run_batched_episodes") if vehicle == "quarter_bus"
                   else (batched.BatchedEpisodes, "run_batched"))

    def falls_back(*args, **kwargs):
        raise Fallback("a copy diverged")

    monkeypatch.setattr(where, name, falls_back)
    rows = batch_exec.run_chunk(runs)  # each run alone: its result of record
    assert [row["status"] for row in rows] == ["ok"] * 3
    for row, reference in zip(rows, expected):
        for key, value in reference.items():
            if key != "wall_time_s" and isinstance(value, float):
                assert row[key] == pytest.approx(value, rel=1e-9, nan_ok=True), key

    def bug(*args, **kwargs):
        raise RuntimeError("a bug in the batched model")

    monkeypatch.setattr(where, name, bug)
    with pytest.raises(RuntimeError, match="a bug in the batched model"):
        batch_exec.run_chunk(runs)
