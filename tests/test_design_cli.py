"""python -m sim.design end to end: the outputs, a front point's config reproducing it, a rerun that
computes nothing, a killed study resumed, bad input refused in one line, an all-infeasible study."""

import os
import pathlib
import signal
import subprocess
import sys
import textwrap
import time

import pandas as pd
import pytest

from sim.config import load_config
from sim.design import __main__ as design
from sim.design import exact as ex
from sim.design.families import FAMILIES, Context
from tests.design_support import use_small_lq_sweep

ROOT = pathlib.Path(__file__).resolve().parents[1]
_STUDY = """
name: tiny
roads: [{road_class: C, speed_m_s: 20.0}]
objectives: [wk_rms_body_acc_m_s2, rms_suspension_travel_m]
families:
  skyhook: {c_sky: [100.0, 200000.0]}
  pd: {kp: [100.0, 1000000.0], kd: [100.0, 300000.0]}
search: {trials: TRIALS, population: 8, seed: 3}
verify: {points: 0}
"""


def _write(tmp_path, text, name="study.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def _complete(out) -> set:
    """(study, trial number) of every complete trial in the output's journal, read by Optuna's own reader."""
    import optuna

    done = set()
    for path in sorted((out / "study").glob("*.journal")):  # one file per family (sim.design.journal)
        storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(path)))
        done |= {(name, t.number) for name in optuna.get_all_study_names(storage)
                 for t in optuna.load_study(study_name=name, storage=storage).get_trials(
                     deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))}
    return done


def _study(tmp_path, trials=24, **replace):
    text = _STUDY.replace("TRIALS", str(trials))
    for old, new in replace.items():
        text = text.replace(old, new)
    return _write(tmp_path, text)


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """(the study file, its output folder, what it printed): the 24-trial study run once, figures included, for the
    tests that read a finished study's output or run a command on a copy of it (shutil.copytree: the same study
    file, another output folder)."""
    import contextlib
    import io

    folder = tmp_path_factory.mktemp("design_cli")
    study, out, printed = _study(folder), folder / "out", io.StringIO()
    with contextlib.redirect_stdout(printed), pytest.MonkeyPatch.context() as patcher:
        use_small_lq_sweep(patcher)  # not this module's subject (tests/design_support.py)
        assert design.main([str(study), "--out", str(out), "--quiet"]) == 0
    return study, out, printed.getvalue()


def _copy(finished, tmp_path):
    import shutil

    study, out, _ = finished
    return study, shutil.copytree(out, tmp_path / "out")


@pytest.mark.slow  # two searches, the LQ sweep (cut to 18 designs), the figures (the module's one study)
def test_a_study_writes_fronts_configs_figures_and_each_config_reproduces_its_point(finished):
    _, out, printed = finished
    for name in ("fronts.csv", "fronts.parquet", "lq_front.csv", "references.csv", "summary.md",
                 "study/skyhook.journal", "study/pd.journal",
                 "figures/wk_rms_body_acc_m_s2__rms_suspension_travel_m.png"):
        assert (out / name).is_file(), name
    fronts = pd.read_csv(out / "fronts.csv")
    assert set(fronts["family"]) == {"skyhook", "pd"}
    assert (fronts.filter(like="margin_") <= 0).all().all()  # every front point is feasible
    exact = pd.read_parquet(out / "fronts.parquet")  # every bit; the CSV holds 12 digits
    assert exact.shape == fronts.shape
    pd.testing.assert_frame_equal(fronts, exact, rtol=1e-11)
    for family, rows in exact.groupby("family", sort=False):
        row = rows.iloc[-1]
        config = load_config(out / "configs" / f"{family}_{len(rows) - 1:03d}.yaml")
        spec = FAMILIES[family]
        assert config.run.controller == spec.controller and config.run.road == "iso"
        values = spec.defaults(config)  # the design read back from the config alone
        again = Context.of(config).evaluate(spec, values, [ex.Road("C", 20.0)])[0]
        for objective in ("wk_rms_body_acc_m_s2", "rms_suspension_travel_m", "rms_force_n"):
            assert again[objective] == pytest.approx(row[objective], rel=1e-12)
    assert "Equal budgets" in printed


@pytest.mark.slow  # ~3 s: the finished study (the module's) run again on a copy
@pytest.mark.usefixtures("small_lq_sweep")  # as the finished study's run: its lq_front.csv the same
def test_a_finished_study_run_again_computes_nothing_and_writes_the_same_front(finished, tmp_path):
    study, out = _copy(finished, tmp_path)
    first = (out / "fronts.csv").read_text()
    assert len(_complete(out)) == 48
    assert design.main([str(study), "--out", str(out), "--quiet", "--no-plots"]) == 0
    assert (out / "fronts.csv").read_text() == first
    assert len(_complete(out)) == 48


@pytest.mark.slow
@pytest.mark.parametrize("workers", ["1", "2"])
def test_a_killed_study_resumes_with_only_the_missing_trials(tmp_path, workers):
    out = tmp_path / "out"
    study = _study(tmp_path, trials=150)  # 300 trials: the kill comes after 30, far from the end
    # sim.design's main in a process of its own, as python -m sim.design runs it, with the LQ sweep cut (written after
    # the searches, not this test's subject: tests/design_support.py); docs/checks runs python -m sim.design itself
    main = ("import sys, types; from sim.design.__main__ import main; from tests.design_support import "
            "use_small_lq_sweep; use_small_lq_sweep(types.SimpleNamespace(setattr=setattr)); sys.exit(main(sys.argv[1:]))")
    command = [sys.executable, "-c", main, str(study), "--out", str(out), "--quiet", "--no-plots", "--workers", workers]
    process = subprocess.Popen(command, env={**os.environ, "PYTHONPATH": str(ROOT)}, stderr=subprocess.DEVNULL,
                               stdout=subprocess.DEVNULL)
    done = 0
    deadline = time.monotonic() + 120
    while done < 30 and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.2)
        done = len(_complete(out)) if (out / "study").is_dir() else 0
    assert process.poll() is None, "the study finished before it could be killed"
    process.send_signal(signal.SIGKILL)
    process.wait()
    time.sleep(0.5)  # a worker ends the moment the study does (sim.design.parallel), not a trial later
    sizes = {p.name: p.stat().st_size for p in (out / "study").glob("*.journal")}
    time.sleep(1.0)  # and none outlives it, still appending to a journal
    assert {p.name: p.stat().st_size for p in (out / "study").glob("*.journal")} == sizes
    kept = _complete(out)
    assert 30 <= len(kept) < 300
    assert subprocess.run(command, env={**os.environ, "PYTHONPATH": str(ROOT)}).returncode == 0
    complete = _complete(out)
    assert len(complete) == 300 and set(kept) <= set(complete)


@pytest.mark.parametrize("old, new, pattern", [
    ("skyhook:", "flyhook:", r"families\.flyhook: unknown key; allowed: passive"),
    ("c_sky:", "c_skye:", r"families\.skyhook\.c_skye: unknown key; allowed: c_sky"),
    ("[wk_rms_body_acc_m_s2,", "[comfort,", r"objectives: 'comfort' is not an objective"),
    ("verify:", "constraints: {rattle: {}}\nverify:", r"constraints\.rattle: unknown key; allowed: travel"),
    ("[100.0, 200000.0]", "[100.0, 100.0]", r"empty or inverted range"),
    ("[100.0, 200000.0]", "[200000.0, 100.0]", r"empty or inverted range"),
    ("verify:", "constraints: {travel: {limit_m: 0.0}}\nverify:", r"limit_m: 0\.0 must be > 0: no design can meet it"),
    ("road_class: C", "road_class: Z", r"roads\[0\]\.road_class: 'Z' must be one of"),
])
def test_bad_input_is_one_line_and_exit_2_before_any_work(tmp_path, capsys, old, new, pattern):
    import re

    out = tmp_path / "out"
    code = design.main([str(_study(tmp_path, **{old: new})), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and re.search(pattern, err), err
    assert not out.exists()


@pytest.mark.parametrize("text, pattern", [
    ("- skyhook\n- pd\n", r"study\.yaml: top level must be a mapping of keys, not list"),
    ("families: {skyhook: [\n", r"not valid YAML at line \d+"),
    (_STUDY.replace("speed_m_s: 20.0", "speed_m_s: 1e3"), r"speed_m_s: '1e3' must be a finite number \(YAML reads"),
    (_STUDY.replace("TRIALS", "1"), r"search\.trials: 1 must be >= 2"),
])
def test_a_study_file_no_study_can_use_is_one_line(tmp_path, capsys, text, pattern):
    import re

    study = _write(tmp_path, text.replace("TRIALS", "8"))
    code = design.main([str(study), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and re.search(pattern, err), err
    assert not (tmp_path / "out").exists()


def test_a_missing_study_file_is_one_line(tmp_path, capsys):
    assert design.main([str(tmp_path / "none.yaml"), "--quiet"]) == 2
    assert "none.yaml: no such study file" in capsys.readouterr().err


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
@pytest.mark.usefixtures("small_lq_sweep")  # the LQ sweep cut: not this test's subject (tests/design_support.py)
def test_a_study_whose_every_design_is_infeasible_says_so_and_exits_1(tmp_path, capsys):
    study = _study(tmp_path, trials=8, **{"verify:": "constraints: {travel: {limit_m: 1.0e-5}}\nverify:"})
    code = design.main([str(study), "--out", str(tmp_path / "out"), "--quiet"])
    assert code == 1 and "every design of every family is infeasible" in capsys.readouterr().err
    assert "Every design is infeasible" in (tmp_path / "out" / "summary.md").read_text()


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
@pytest.mark.usefixtures("small_lq_sweep")  # the LQ sweep cut: not this test's subject (tests/design_support.py)
def test_the_output_of_another_study_is_kept_without_force(finished, tmp_path, capsys):
    _, out = _copy(finished, tmp_path)  # the output of the module's 24-trial study
    other = _study(tmp_path, trials=10)
    assert design.main([str(other), "--out", str(out), "--quiet"]) == 2
    assert "holds the output of a different study" in capsys.readouterr().err
    assert design.main([str(other), "--out", str(out), "--quiet", "--no-plots", "--force"]) == 0
    assert len(_complete(out)) == 20  # the other study's trials alone: the kept one's journals replaced


@pytest.mark.slow  # ~15 s: four 30-s MuJoCo episodes and the sampled loop's exact values
@pytest.mark.usefixtures("small_lq_sweep")  # the LQ sweep cut: not this test's subject (tests/design_support.py)
def test_the_front_points_simulated_in_mujoco_hold_the_sampled_loops_exact_value(tmp_path):
    study = _study(tmp_path, **{"verify: {points: 0}": "verify: {points: 1, seeds: 2, duration_s: 30.0}",
                                "rms_suspension_travel_m]": "rms_suspension_travel_m, mean_actuator_power_w]"})
    out = tmp_path / "out"
    assert design.main([str(study), "--out", str(out), "--quiet", "--no-plots"]) == 0
    rows = pd.read_parquet(out / "verification.parquet")
    assert set(rows["family"]) == {"skyhook", "pd"} and len(rows) == 2 * 5  # objectives and constrained ones
    assert (rows["objective"] == "mean_actuator_power_w").sum() == 2  # the power too, against its sampled value
    # a 30-s run from rest falls short of the stationary value by its start-up transient (measured: 0.2 to
    # 3.7 %, the most for a lightly damped body mode): within 5 %, and never above it by more than 0.5 %
    assert (rows["sim_over_sampled"].abs() < 0.05).all(), rows[["family", "objective", "sim_over_sampled"]]
    assert (rows["sim_over_sampled"] < 0.005).all(), rows[["family", "objective", "sim_over_sampled"]]
