"""sim.design.nn_roads: the NN placed on a road other than ISO C at 20 m/s, its runs on that road (the paper's PID
simulated there meets its exact row), the class-scaled grid values the exact ones on each road, and the option
refused in one line without --simulate."""

import numpy as np
import pytest

from sim.design import budgets, nn_roads
from sim.design.budget_verify import study_of
from sim.design.families import FAMILIES, context_for

B10, C20 = ("B", 10.0), ("C", 20.0)
STUDY = study_of("quarter_bus")
CONTEXT = context_for(STUDY)


def _exact(family: str, road) -> np.ndarray:
    rms = nn_roads.exact_on_roads(CONTEXT, "quarter_bus", family, FAMILIES[family].defaults(STUDY.config))
    return rms[budgets.ROADS.index(road)]


def test_class_scaled_values_are_the_exact_evaluation_on_each_road():
    values = {**FAMILIES["lqr"].defaults(STUDY.config), "travel_ref_m": 0.03}
    scaled = nn_roads.exact_on_roads(CONTEXT, "quarter_bus", "lqr", values)
    direct = budgets.evaluate(CONTEXT, "lqr", values, budgets._roads())
    np.testing.assert_allclose(scaled, direct, rtol=1e-12)


@pytest.mark.slow  # ~4 s of CPU: 6 quarter-bus runs of 10 s in the compiled loop (more when numba compiles)
def test_the_pid_and_the_nn_are_run_on_b_at_10_m_s():
    """The road the runs cross is B at 10 m/s: the PID (linear) simulated there meets its exact B 10 row (3 x 10 s:
    the sample's spread, some 5 %), not its C 20 row (2.9 times higher); the NN, a P-term teacher's network, sits
    near the PID's exact B 10 row (0.54 against 0.52 at 3 x 60 s) and far from the C 20 one."""
    pid_b10, pid_c20 = _exact("pid", B10), _exact("pid", C20)
    mean, half = nn_roads.simulated_on_roads(STUDY, "pid", roads=(B10,), duration_s=10.0)
    np.testing.assert_allclose(mean[0], pid_b10, rtol=0.12)
    assert np.all(half[0] > 0) and mean[0, 0] < 0.5 * pid_c20[0]
    nn_mean, nn_half = nn_roads.simulated_on_roads(STUDY, "nn", roads=(B10,), duration_s=10.0)
    assert abs(nn_mean[0, 0] / pid_b10[0] - 1) < 0.15 and nn_mean[0, 0] < 0.5 * pid_c20[0]
    assert np.all(np.isfinite(nn_half)) and nn_mean[0, 1] > pid_b10[1]  # the NN lets more travel through


def test_nine_roads_without_simulate_is_one_line_and_exit_2(capsys):
    assert budgets.main(["--nine-roads"]) == 2
    err = capsys.readouterr()
    assert err.out == "" and len(err.err.strip().splitlines()) == 1 and "--nine-roads" in err.err


def test_the_iso_d_nonlinear_study_and_its_linear_twin_differ_only_by_the_plant():
    """configs/design/quarter_nonlinear_d.yaml and its twin draw the same designs (docs/design.md, "Where the
    nonlinearities bind"): the same road, families, ranges, search and constraints, the stops and lift-off on in
    one only."""
    from sim.design.study import load_study

    nonlinear = load_study("configs/design/quarter_nonlinear_d.yaml")
    linear = load_study("configs/design/quarter_nonlinear_d_linear.yaml")
    assert [(r.road_class, r.speed_m_s) for r in nonlinear.roads] == [("D", 20.0)]
    for field in ("vehicle", "roads", "objectives", "constraints", "families", "search", "verify"):
        assert getattr(nonlinear, field) == getattr(linear, field), field
    assert set(nonlinear.nonlinear) == {"bump_stops", "tyre_liftoff"} and linear.nonlinear == ()
    # there the linear plant's passive bus breaks both limits it would need: 3 sigma of travel and of tyre load
    passive = _exact("passive", ("D", 20.0))
    assert 3 * passive[1] > 3 * 0.08 and 3 * passive[2] > 1.0


def test_a_failed_episode_is_one_line_and_exit_1_not_an_internal_error(monkeypatch, capsys):
    """A diverged NN run on one road ends the nine-road table with one line naming the road and seed, exit 1,
    nothing on stdout and no traceback (before, a RuntimeError: the 'internal error' path)."""
    from types import SimpleNamespace

    monkeypatch.setattr(nn_roads, "_runs", lambda configs, seeds, controller: [
        SimpleNamespace(ok=k != 1, metrics={}) for k in range(len(configs))])
    assert budgets.main(["--simulate", "--nine-roads"]) == 1
    err = capsys.readouterr()
    assert err.out == "" and "Traceback" not in err.err and "internal error" not in err.err
    assert len(err.err.strip().splitlines()) == 1 and "nn: episodes failed on" in err.err and "seed" in err.err


@pytest.mark.slow  # ~8 s of CPU: 3 quarter-bus runs of 60 s and the 1 kHz loop's exact value
def test_a_roads_lowest_design_is_simulated_on_that_road():
    """verify_lowest runs the design on the road it was chosen on (B 10 m/s here), not the study's C 20: its exact
    Wk is the B 10 value of the nine-road evaluation (C 20's is 3 times higher), and the runs sit near the 1 kHz
    sampled loop's value there (3 x 60 s: within 2 %)."""
    values = {**FAMILIES["lqr"].defaults(STUDY.config), "travel_ref_m": 0.03}
    rows = nn_roads.verify_lowest(STUDY, {budgets.ROADS.index(B10): ("lqr", values)})
    assert [(r["road"], r["objective"]) for r in rows] == [(0, o) for o in budgets.OBJECTIVES[:2]]
    on_roads = nn_roads.exact_on_roads(CONTEXT, "quarter_bus", "lqr", values)
    assert rows[0]["exact"] == pytest.approx(on_roads[0, 0], rel=1e-9)
    assert rows[0]["exact"] < 0.5 * on_roads[budgets.ROADS.index(C20), 0]
    for r in rows:
        assert abs(r["simulated_mean"] / r["sampled_exact"] - 1) < 0.02, r["objective"]


def test_a_failed_verification_run_stops_with_its_road_and_seed(monkeypatch):
    """A lowest design whose run of seed 1 fails gives no row and no verdict: RunsFailedError names the family, the
    road and the seed (sim.cli prints it in one line, exit 1). Before, the failed run's empty metrics raised a
    KeyError (the internal-error path), or, on seed 0, the road counted as keeping the verdict with no row."""
    import sim.suite.fast_episode
    from types import SimpleNamespace

    from sim.errors import RunsFailedError

    def failing(config, controller, road, seed, *args, **kwargs):
        return SimpleNamespace(ok=seed != 1, message="diverged at t=1.2 s", metrics={})

    monkeypatch.setattr(sim.suite.fast_episode, "run_fast_episode", failing)
    values = FAMILIES["lqr"].defaults(STUDY.config)
    with pytest.raises(RunsFailedError, match=r"lqr .* on ISO B at 10 m/s: .*seed 1 \(diverged at t=1.2 s\)"):
        nn_roads.verify_lowest(STUDY, {budgets.ROADS.index(B10): ("lqr", values)})


def test_a_design_study_keeps_a_point_whose_runs_failed_as_not_inside(monkeypatch):
    """sim.design's verification (``verify_point_kept``) does not stop the study on a failed run: the point's rows
    have no value (NaN, 0 seeds, not inside) and the table prints them as '-', so the fronts already computed are
    kept and the count of values inside says the point failed."""
    import math

    import sim.suite.fast_episode
    from types import SimpleNamespace

    from sim.design import verify
    from sim.design.summary import verification_table

    monkeypatch.setattr(sim.suite.fast_episode, "run_fast_episode", lambda config, controller, road, seed, *a, **k:
                        SimpleNamespace(ok=seed != 2, message="diverged", metrics={}))
    values = FAMILIES["lqr"].defaults(STUDY.config)
    rows = verify.verify_point_kept(STUDY, "lqr", values, budgets.OBJECTIVES[:2])
    assert [r["objective"] for r in rows] == list(budgets.OBJECTIVES[:2])
    assert all(r["seeds"] == 0 and not r["inside"] and math.isnan(r["simulated_mean"]) for r in rows)
    assert all(line.endswith("| - | - | - | - | - | - | no |") for line in verification_table(rows, "sampled exact")[2:])
