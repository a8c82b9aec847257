"""bench/nn_comfort_bus.py's variants (issue 24): the no-P-term variant's plumbing through the bus's rollout."""

from __future__ import annotations

import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

import nn_comfort_bus as bench  # noqa: E402

from controllers import recurrent_hybrid as rh  # noqa: E402
from sim import run, train  # noqa: E402


def test_the_no_p_variant_is_the_quarter_bus_s_option_after_the_default_command(tmp_path):
    out = tmp_path / "w.pt"
    default = bench.training_argv("half_bus", 3, 2000, out)
    assert bench.training_argv("half_bus", 3, 2000, out, "no_p") == [*default, "--set", "controllers.nn.kp=0.0",
                                                                      "--no-barrier"]
    assert default[-2:] == ["--set", "controllers.nn.init_seed=3"]


def test_only_the_p_variant_s_seed_0_is_a_shipped_file(tmp_path):
    paths = bench.trained_files(["full_bus"], ["p", "no_p"], 2, False, tmp_path)
    assert paths[("full_bus", "p", 0)] == bench.shipped("full_bus")
    assert paths[("full_bus", "p", 1)] == tmp_path / "full_bus_1.pt"
    assert paths[("full_bus", "no_p", 0)] == tmp_path / "full_bus_nop_nb_0.pt"
    assert bench.trained_files(["half_bus"], ["no_p"], 1, False, tmp_path) == {
        ("half_bus", "no_p", 0): tmp_path / "half_bus_nop_nb_0.pt"}
    assert bench.trained_files(["half_bus"], ["p"], 1, True, tmp_path)[("half_bus", "p", 0)] == tmp_path / "half_bus_0.pt"


def test_a_no_p_training_on_the_bus_drops_the_p_term_and_the_barrier_and_runs_frozen_without_it(tmp_path, capsys):
    """Two gradient steps of the variant's command on the half bus: the file says kp 0 and no barrier, the bench
    finds it made by that command (a long run resumes), and it runs frozen beside no P term only."""
    out = tmp_path / "half_nop.pt"
    argv = bench.training_argv("half_bus", 0, 2, out, "no_p")
    assert train.main(argv) == 0
    training = rh.load_weights(out)["training"]
    assert training["kp"] == 0.0 and training["cost_weights"]["barrier"] is False
    assert training["vehicle"] == "half_bus" and training["cost_last"] < training["cost_first"]
    assert bench.trained_by(out, argv) and not bench.trained_by(out, bench.training_argv("half_bus", 0, 2, out))
    capsys.readouterr()
    common = ["--vehicle", "half_bus", "--ctrl", "nn", "--road", "bump", "--duration", "0.3", "--out", str(tmp_path / "r")]
    sets = ["controllers.nn.learn_online=false", f"controllers.nn.weights={out}"]
    assert run.main([*common, *(a for s in sets for a in ("--set", s)), "--set", "controllers.nn.kp=0.0"]) == 0
    capsys.readouterr()
    assert run.main([*common, *(a for s in sets for a in ("--set", s))]) == 2  # beside the default P term: refused
    assert "kp" in capsys.readouterr().err


@pytest.mark.parametrize("argv, named", [(["--variant", "no_barrier"], "--variant"), (["--seeds", "0"], "--seeds"),
                                         (["--vehicle", "quarter_bus"], "--vehicle")])
def test_bad_input_is_one_line_and_exit_2_before_any_training(argv, named, capsys, monkeypatch):
    monkeypatch.setattr(bench, "train", lambda *a: pytest.fail("trained after bad input"))
    assert bench.main(argv) == 2
    printed = capsys.readouterr()
    assert printed.out == "" and printed.err.count("\n") == 1 and named in printed.err


def test_the_no_p_variant_with_the_barrier_drops_only_the_p_term_and_is_named_as_bus_objectives_reads_it(tmp_path):
    from sim.analysis import bus_seed_rows

    out = tmp_path / "w.pt"
    default = bench.training_argv("full_bus", 2, 2000, out)
    assert bench.training_argv("full_bus", 2, 2000, out, "no_p_barrier") == [*default, "--set", "controllers.nn.kp=0.0"]
    paths = bench.trained_files(["full_bus"], ["no_p_barrier", "no_p"], 1, False, tmp_path)
    assert paths == {("full_bus", "no_p_barrier", 0): tmp_path / "full_bus_nop_0.pt",
                     ("full_bus", "no_p", 0): tmp_path / "full_bus_nop_nb_0.pt"}
    # sim.analysis.bus_objectives --folder finds these files by the same tags and labels them alike
    assert [(tag + "_", label) for tag, label, _ in bus_seed_rows.VARIANTS] == \
        [(bench.VARIANTS[n][3], bench.VARIANTS[n][0]) for n in ("no_p_barrier", "no_p")]
    assert list(bench.VARIANTS) == ["p", "no_p_barrier", "no_p"]  # the default prints all three, the quarter bus's order
