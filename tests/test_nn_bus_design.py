"""bench/nn_bus_design.py: the bus's networks on full_iso_c's axes (issue 24)."""

from __future__ import annotations

import math
import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

import nn_bus_design as bench  # noqa: E402


def test_the_interval_is_student_t_over_the_seeds():
    mean, half = bench.interval([1.0, 2.0, 3.0])
    assert mean == 2.0 and half == pytest.approx(4.302653 / math.sqrt(3), rel=1e-6)


def test_the_seed_files_are_the_no_p_full_bus_ones_in_seed_order(tmp_path):
    for name in ("full_bus_nop_nb_10.pt", "full_bus_nop_nb_2.pt", "half_bus_nop_nb_0.pt", "full_bus_1.pt"):
        (tmp_path / name).write_bytes(b"")
    (tmp_path / "full_bus_nop_4.pt").write_bytes(b"")
    assert [p.name for p in bench.seed_files(tmp_path)] == ["full_bus_nop_nb_2.pt", "full_bus_nop_nb_10.pt"]
    assert [p.name for p in bench.seed_files(tmp_path, "nop")] == ["full_bus_nop_4.pt"]  # the barrier's variant
    assert bench.seed_files(None) == []


def test_a_point_is_the_study_s_road_and_seed_the_worst_seat_and_corner():
    """simulate() against the same runs set up by hand: the full bus on ISO C at 20 m/s, run.seed k, the worst
    seat's Wk RMS and the largest corner RMS force taken from the metrics here."""
    from sim.config import load_config
    from sim.design.study import load_study
    from sim.suite.fast_episode import run_fast_bus_episode

    study = load_study(bench.STUDY)
    study.verify["duration_s"] = 0.5
    runs = bench.simulate(study, "skyhook", {})
    assert len(runs) == 3
    for seed, point in enumerate(runs):
        config = load_config(None, ["run.vehicle=full_bus", "run.road=iso", "roads.iso.road_class=C",
                                    "roads.iso.speed_m_s=20.0", "simulation.duration_s=0.5", f"run.seed={seed}"])
        m = run_fast_bus_episode(config, "skyhook", "iso", seed, "full_bus").metrics
        assert point["wk_rms_body_acc_m_s2"] == max(v for k, v in m.items() if k.startswith("seat_")
                                                    and k.endswith("_wk_rms_m_s2"))
        assert point["rms_force_n"] == max(m[f"{c}_rms_force_n"] for c in ("fl", "fr", "rl", "rr"))
    assert runs[0]["rms_force_n"] != runs[1]["rms_force_n"]  # each seed its own road


def test_a_folder_that_is_not_one_is_one_line_and_exit_2(tmp_path, capsys):
    assert bench.main(["--folder", str(tmp_path / "missing")]) == 2
    printed = capsys.readouterr()
    assert printed.out == "" and printed.err.count("\n") == 1 and "missing" in printed.err
