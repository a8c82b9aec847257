"""Bus sweeps (sim.batch with vehicle: full_bus): the plants, the same runs as sim.run, controllers
designed on the nominal bus, resume, dask, and one-line errors for bad input."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from sim import run as sim_run
from sim.batch import __main__ as batch
from sim.batch import rows as batch_rows
from sim.batch import results as batch_results
from sim.batch import sweep
from sim.suite.episode import build_bus_controller
from sim.suite.fast_episode import run_fast_bus_episode
from tests.test_batch_run import _table, _write

_SWEEP = """
vehicle: full_bus
duration_s: 0.3
controllers: [pid, nn, modal_skyhook, full_lqr]
roads: {pothole: {}}
plants:
  - name: nominal
  - name: loaded rear
    mass_kg: {values: [0.2]}
    cg_x_m: {values: [-0.6]}
"""
_ARGV = ["--quiet", "--no-plots"]


def test_the_plants_of_a_bus_sweep_change_the_bus_as_the_file_says(tmp_path):
    text = """
    vehicle: full_bus
    duration_s: 0.3
    controllers: all
    roads: {pothole: {}, bump: {}, iso: {road_class: C, speed_m_s: 20.0}}
    plants:
      - name: nominal
      - name: heavy
        mass_kg: {values: [-0.2, 0.2]}
      - name: crowd left
        cg_y_m: {values: [0.4]}
      - name: soft springs
        k1: {values: [-0.1]}
      - name: worn damper
        fl.c1: {values: [-0.5]}
      - name: mc
        draws: 3
        seed: 2
        cg_x_m: {uniform: [-0.5, 0.5]}
        rr.k2: {uniform: [-0.1, 0.1]}
    """
    result = sweep.load_sweep(_write(tmp_path, text))
    names = {r.controller for r in result.runs}
    assert {"passive", "lqr", "nn", "skyhook", "modal_skyhook", "roll_skyhook", "full_lqr"} <= names
    plants = {(r.plant_group, r.draw): r for r in result.runs if r.controller == "pid" and r.road == "pothole"}
    assert len(plants) == 1 + 2 + 1 + 1 + 1 + 3
    bus = lambda g, d=0: plants[(g, d)].config.bus  # noqa: E731
    assert [bus("heavy", d).mass_kg for d in (0, 1)] == [pytest.approx(8000.0), pytest.approx(12000.0)]
    assert bus("crowd left").cg_y_m == 0.4 and bus("crowd left").mass_kg == 10000.0
    assert all(getattr(bus("soft springs").corners, c).k1 == pytest.approx(72000.0) for c in ("fl", "fr", "rl", "rr"))
    worn = bus("worn damper").corners
    assert worn.fl.c1 == pytest.approx(175.0) and worn.fr.c1 is None
    cg = [bus("mc", d).cg_x_m for d in range(3)]
    assert len(set(cg)) == 3 and all(-0.5 <= x <= 0.5 for x in cg)
    assert result.swept_parameters == ("mass_kg", "cg_x_m", "cg_y_m", "k1", "fl.c1", "rr.k2")
    # Every run is designed on the nominal bus, the base config's.
    assert all(r.design.bus == plants[("nominal", 0)].config.bus for r in result.runs)
    row = plants[("worn damper", 0)].parameters()
    assert row["fl.c1"] == pytest.approx(175.0) and row["fr.c1"] == 350.0 and not row["nominal_plant"]
    assert plants[("nominal", 0)].parameters()["nominal_plant"]
    assert len({r.run_id for r in result.runs}) == len(result.runs)


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_a_bus_sweep_gives_what_sim_run_gives_and_designs_on_the_nominal_bus(tmp_path):
    path = _write(tmp_path, _SWEEP)
    assert batch.main([str(path), "--out", str(tmp_path / "out"), "--workers", "1", *_ARGV]) == 0
    table = _table(tmp_path / "out")
    assert len(table) == 4 * 2 and (table["status"] == "ok").all()
    runs = {run.run_id: run for run in sweep.load_sweep(path).runs}
    names = batch_rows.metric_names(next(iter(runs.values())))
    for row in table.to_dict("records"):
        run = runs[row["run_id"]]
        where = tmp_path / f"run-{row['index']}"
        argv = ["--vehicle", "full_bus", "--ctrl", run.controller, "--road", "pothole", "--out", str(where),
                "--set", "simulation.duration_s=0.3"]
        if not row["nominal_plant"]:
            argv += ["--set", "bus.mass_kg=12000", "--set", "bus.cg_x_m=-0.6"]
        assert sim_run.main(argv) == 0
        alone = json.loads((where / "metrics.json").read_text())["metrics"]
        designed_here = run_fast_bus_episode(run.config, build_bus_controller(run.design, run.controller),
                                             compiled=False)  # the Python loop: not the batch's own kernel
        # Bit for bit; the whole-vehicle modal_skyhook and full_lqr run in the compiled batched loop by their
        # matrices (sim.batch.vehicle_law), whose products are summed in another order: to 1e-12 relative.
        rel = 1e-12 if row["scheme"] == "coupled" else 0.0
        same = lambda got, value: (np.isnan(got) and value is None) or got == pytest.approx(value, rel=rel, abs=0.0)  # noqa: E731
        for name in names:
            assert same(row[name], designed_here.metrics[name]), name
        if row["nominal_plant"] or row["scheme"] == "decoupled":
            # sim.run on the same config: the same controller (a decoupled one's parameters never
            # depend on the bus), so the same numbers.
            assert all(same(row[n], alone[n]) for n in names), run.controller
        else:
            # sim.run designs the coupled controller on the bus it is given (the loaded one); the
            # sweep designs it on the nominal bus and runs it on the loaded one: they differ.
            assert row["rms_heave_acc_m_s2"] != alone["rms_heave_acc_m_s2"], run.controller


def test_the_quarter_bus_lqr_of_a_sweep_is_designed_on_its_own_table_1_not_on_the_perturbed_plant(tmp_path):
    from controllers.lqr import LQRParams, lqr_gain
    from sim.suite.episode import build_controller, run_episode

    path = _write(tmp_path, """
    duration_s: 0.2
    controllers: [lqr]
    plants:
      - name: heavy
        m1: {values: [0.3]}
    """)
    assert batch.main([str(path), "--out", str(tmp_path / "out"), "--workers", "1", *_ARGV]) == 0
    row = _table(tmp_path / "out").iloc[0]
    run = sweep.load_sweep(path).runs[0]
    assert run.config.plant.m1 == pytest.approx(3250.0)
    assert np.array_equal(build_controller(run.config, "lqr").gain, lqr_gain(LQRParams()))  # Table 1
    nominal_design = run_episode(run.config, "lqr")
    assert row["rms_body_acc_m_s2"] == pytest.approx(nominal_design.metrics["rms_body_acc_m_s2"], rel=1e-9)
    on_the_plant = run.config.replace(controllers={**run.config.controllers,
                                                   "lqr": {**run.config.controllers["lqr"], "m1": 3250.0}})
    redesigned = run_episode(on_the_plant, "lqr")
    assert abs(row["rms_body_acc_m_s2"] / redesigned.metrics["rms_body_acc_m_s2"] - 1) > 1e-6


@pytest.mark.cluster
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_a_bus_sweep_gives_one_table_locally_in_a_pool_and_on_a_cluster(tmp_path):
    from distributed import LocalCluster

    path = _write(tmp_path, _SWEEP.replace("[pid, nn, modal_skyhook, full_lqr]", "[skyhook, roll_skyhook]"))
    assert batch.main([str(path), "--out", str(tmp_path / "one"), "--workers", "1", *_ARGV]) == 0
    assert batch.main([str(path), "--out", str(tmp_path / "pool"), "--workers", "2", *_ARGV]) == 0
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        assert batch.main([str(path), "--out", str(tmp_path / "cluster"), "--scheduler", cluster.scheduler_address,
                           *_ARGV]) == 0
    one = _table(tmp_path / "one")
    pd.testing.assert_frame_equal(one, _table(tmp_path / "pool"))
    pd.testing.assert_frame_equal(one, _table(tmp_path / "cluster"))


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_a_bus_sweep_resumes_after_ctrl_c_and_after_a_kill_with_the_identical_table(tmp_path, monkeypatch, capsys):
    text = _SWEEP.replace("[pid, nn, modal_skyhook, full_lqr]", "[nn, full_lqr]").replace(
        "    cg_x_m: {values: [-0.6]}", "    cg_x_m: {values: [-0.6, -0.3, 0.3]}")
    path = _write(tmp_path, text)
    whole = tmp_path / "whole"
    argv = ["--workers", "1", *_ARGV]
    assert batch.main([str(path), "--out", str(whole), *argv]) == 0
    chunks = len(list((whole / "chunks").glob("*.parquet")))
    assert chunks == 2  # 4 runs a chunk

    real = batch_results.write_chunk
    written = []

    def interrupt_after_one(out, chunk_id, rows):
        real(out, chunk_id, rows)
        written.append(chunk_id)
        raise KeyboardInterrupt

    monkeypatch.setattr(batch_results, "write_chunk", interrupt_after_one)
    resumed = tmp_path / "resumed"
    assert batch.main([str(path), "--out", str(resumed), *argv]) == batch.INTERRUPTED_EXIT
    assert "interrupted" in capsys.readouterr().err
    monkeypatch.setattr(batch_results, "write_chunk", real)
    assert batch.main([str(path), "--out", str(resumed), *argv]) == 0
    pd.testing.assert_frame_equal(_table(whole), _table(resumed))

    killed = tmp_path / "killed"
    process = subprocess.Popen([sys.executable, "-m", "sim.batch", str(path), "--out", str(killed), *argv],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not (killed / "chunks").exists() or not list((killed / "chunks").glob("[!.]*.parquet")):
        assert process.poll() is None and time.monotonic() < deadline, "the sweep ended before it could be killed"
        time.sleep(0.01)
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert len(list((killed / "chunks").glob("[!.]*.parquet"))) == 1
    assert batch.main([str(path), "--out", str(killed), *argv]) == 0
    pd.testing.assert_frame_equal(_table(whole), _table(killed))


_BAD = [
    ("plants:\n  - {m1: {values: [0.1]}}", r"plants\[0\]\.m1: unknown key; allowed: name, draws, seed, mass_kg"),
    ("plants:\n  - {fl.k9: {values: [0.1]}}", r"plants\[0\]\.fl\.k9: unknown key"),
    ("plants:\n  - {name: far back, cg_x_m: {values: [-3.2]}}",
     r"plants\[0\]\.cg_x_m: -3\.2 puts the centre of mass outside the bus: \|cg_x_m\| < bus\.wheelbase_m / 2 = 3 m "
     r"\(draw 0 of group 'far back'\)"),
    ("plants:\n  - {draws: 50, cg_y_m: {uniform: [-1.2, 1.2]}}", r"plants\[0\]\.cg_y_m: .* outside the bus: \|cg_y_m\| < bus\.track_m / 2"),
    ("plants:\n  - {cg_x_m: {values: [0.1], relative: true}}", r"plants\[0\]\.cg_x_m\.relative: True must be false"),
    ("plants:\n  - {fl.c1: {values: [-1.5]}}", r"plants\[0\]\.fl\.c1: -175\.0 must be > 0"),
    ("plants:\n  - {pitch_inertia_kg_m2: {values: [0.2]}}",
     r"plants\[0\]\.pitch_inertia_kg_m2: 153000\.0 exceeds roll_inertia_kg_m2 \+ yaw_inertia_kg_m2 = 138338 kg m\^2"),
    ("controllers: [modal_skyhookk]", r"controllers\[0\]: 'modal_skyhookk' is not a controller of the full_bus; choose from"),
    ("roads: {gravel: {}}", r"roads\.gravel: unknown key; allowed: step, bump, bumps, pothole"),
    ("vehicle: truck", r"vehicle: 'truck' is not a vehicle; choose one of quarter_bus, half_bus, full_bus"),
]


@pytest.mark.parametrize("change, message", _BAD, ids=[
    "quarter parameter", "corner parameter", "cg outside wheelbase", "cg drawn outside track", "cg relative",
    "damper below zero", "inertia triangle", "unknown controller", "unknown road", "unknown vehicle"])
def test_bad_bus_sweep_input_is_one_line_and_exit_code_2_before_any_work(tmp_path, capsys, change, message):
    base = {"vehicle": "vehicle: full_bus", "controllers": "controllers: [pid]", "roads": "roads: {pothole: {}}",
            "plants": "plants:\n  - name: nominal"}
    base[change.split(":")[0]] = change
    path = _write(tmp_path, "duration_s: 0.3\n" + "\n".join(base.values()) + "\n")
    out = tmp_path / "out"
    assert batch.main([str(path), "--out", str(out), "--workers", "1", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    import re

    assert re.search(message, err), err
    assert not out.exists()


def test_the_half_bus_refuses_a_roll_plant_parameter(tmp_path, capsys):
    path = _write(tmp_path, "vehicle: half_bus\ncontrollers: [pid]\nduration_s: 0.3\nroads: {bump: {}}\n"
                            "plants:\n  - {cg_y_m: {values: [0.2]}}\n", "half.yaml")
    assert batch.main([str(path), "--out", str(tmp_path / "b"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "plants[0].cg_y_m: unknown key" in err and "rr.c2" not in err


def test_the_robustness_summary_is_each_plant_over_the_same_controllers_nominal_run_by_hand():
    from sim.batch import summary

    rows = []
    for controller, heave, roll in (("skyhook", (1.0, 1.2, 0.9), (0.0, 0.01, 0.02)),
                                    ("full_lqr", (2.0, 2.2, 3.0), (0.5, 0.5, 0.4))):
        for draw, (group, h, r) in enumerate(zip(("nominal", "heavy", "light"), heave, roll)):
            rows.append({"controller": controller, "road": "pothole", "seed": 0, "road.depth_m": 0.05,
                         "plant_group": group, "draw": 0, "nominal_plant": group == "nominal", "vehicle": "full_bus",
                         "scheme": "coupled" if controller == "full_lqr" else "decoupled", "status": "ok",
                         "rms_heave_acc_m_s2": h, "rms_roll_rad": r})
    long = summary.records(pd.DataFrame(rows)).set_index(["controller", "metric"])
    heave = long.loc[("skyhook", "rms_heave_acc_m_s2")]
    assert heave["nominal"] == 1.0 and heave["worst"] == 1.2 and heave["worst_plant"] == "heavy"
    assert heave["spread_pct"] == pytest.approx(100 * np.std([1.0, 1.2, 0.9]))
    assert heave["worst_change_pct"] == pytest.approx(20.0) and heave["worst_change_plant"] == "heavy"
    lqr = long.loc[("full_lqr", "rms_heave_acc_m_s2")]
    assert lqr["worst_change_pct"] == pytest.approx(50.0) and lqr["worst_change_plant"] == "light"
    assert lqr["mean"] == pytest.approx(7.2 / 3) and lqr["p95"] == pytest.approx(np.percentile([2.0, 2.2, 3.0], 95))
    # A nominal roll of 0 gives no ratio: no spread, no change; the worst value stays.
    roll = long.loc[("skyhook", "rms_roll_rad")]
    assert np.isnan(roll["spread_pct"]) and np.isnan(roll["worst_change_pct"]) and roll["worst"] == 0.02
    assert long.loc[("full_lqr", "rms_roll_rad")]["worst_change_pct"] == pytest.approx(0.0)
    text, _ = summary.summary(pd.DataFrame(rows))
    assert "| skyhook | decoupled | 1; ±12.5 %; +20.0 % (heavy) |" in text
