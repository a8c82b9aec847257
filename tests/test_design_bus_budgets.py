"""sim.design.bus_budgets (python -m sim.design.budgets --vehicle half_bus/full_bus): one design on the nine
roads is the full-bus study's exact value on each road, the class scaling included; the budget columns pick
the right design on a case whose answer is known; a family without a bus grid and an unknown vehicle are
refused in one line, exit code 2."""

import numpy as np
import pytest

from sim.config import load_config
from sim.design import budgets, bus_budgets
from sim.design.bus import BusContext
from sim.design.exact import Road
from sim.design.families import FAMILIES

CONFIG = load_config()


@pytest.fixture(scope="module")
def full_bus():
    return BusContext.of(CONFIG, "full_bus")


@pytest.mark.parametrize("family, values", [("skyhook", {"c_sky": 30000.0}),
                                            ("modal_skyhook", {"c_heave": 50000.0, "c_roll": 2e5})])
def test_one_design_on_the_nine_roads_is_the_study_s_exact_value_on_each(full_bus, family, values):
    values = {**FAMILIES[family].defaults(CONFIG), **values}
    table = bus_budgets.evaluate(full_bus, family, values)
    assert table.shape == (9, len(budgets.OBJECTIVES))
    for k, (road_class, speed) in enumerate(budgets.ROADS):  # the study's entry: one road at a time, that class
        exact = full_bus.evaluate(FAMILIES[family], values, [Road(road_class, speed)], budgets.OBJECTIVES)[0]
        np.testing.assert_allclose(table[k], [exact[o] for o in budgets.OBJECTIVES], rtol=1e-12)


def test_a_design_unstable_at_1_khz_is_left_out_on_the_bus(full_bus):
    values = {**FAMILIES["pd"].defaults(CONFIG), "kp": 1e4, "kd": 1e6}  # stable in continuous time only
    assert bus_budgets.evaluate(full_bus, "pd", values) is None


def test_the_budget_columns_pick_the_known_best_design():
    passive = np.array([0.5, 0.04, 0.2, 0.0])   # Wk, travel, tyre load, force
    pid = np.array([1.5, 0.002, 0.25, 6000.0])
    rms = np.array([[0.01, 0.030, 0.25, 4000.0],  # best Wk, within the passive travel, over its tyre load, 4 kN
                    [0.02, 0.030, 0.19, 1500.0],  # within passive travel and tyre load, 1.5 kN
                    [0.03, 0.001, 0.10, 900.0],   # within the PID's travel, 0.9 kN
                    [0.001, 0.05, 0.10, 100.0],   # the lowest Wk but over the passive travel
                    [0.0001, 0.001, 0.10, 10.0]])  # the lowest of all, infeasible
    ok = np.array([True, True, True, True, False])
    picked = [budgets.best_within(rms, ok, limits) for limits in bus_budgets.budget_limits(passive, pid)]
    # at passive travel, at passive travel and tyre load, at PID travel, force <= 1, 2, 5 kN
    assert picked == [0, 1, 2, 3, 3, 3]
    assert budgets.best_within(rms, ok, ((1, 0.0005),)) is None
    assert budgets.best_within(rms, ok, ((1, 0.001),)) == 2  # a limit equal to a design's own value admits it


def test_the_half_bus_has_no_roll_gain_and_the_full_bus_grids_have_the_coupled_families():
    assert "c_roll" not in bus_budgets.bus_grids("half_bus")["modal_skyhook"]
    assert {"full_lqr", "modal_skyhook"} <= set(bus_budgets.bus_grids("full_bus"))
    assert "full_lqr" not in budgets.GRIDS


@pytest.mark.parametrize("argv, words", [
    (["--vehicle", "full_bus", "--families", "skyhook,preview_lqr"], "'preview_lqr': has no grid on the full_bus"),
    (["--vehicle", "half_bus", "--families", "sa_skyhook"], "'sa_skyhook': has no grid on the half_bus"),
    (["--families", "full_lqr"], "'full_lqr': has no grid on the quarter_bus"),
    (["--vehicle", "tram"], "argument --vehicle: invalid choice: 'tram'"),
    (["--families", "lqr"], "--families: takes --simulate or a bus"),
    (["--readme", "--vehicle", "full_bus"], "--readme: prints the quarter and the full bus's README table"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, argv, words):
    assert budgets.main(argv) == 2
    err = capsys.readouterr()
    assert err.out == "" and len(err.err.strip().splitlines()) == 1 and words in err.err


def test_the_half_bus_table_of_one_family_prints_its_nine_roads(capsys):
    assert budgets.main(["--vehicle", "half_bus", "--families", "skyhook"]) == 0
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if line.startswith("| ") and "| skyhook |" in line]
    assert [r.split(" | ")[0][2:] for r in rows] == [f"{c} {v} m/s" for c in "BCD" for v in (10, 20, 30)]
    assert rows[-1].count("| - ") == len(bus_budgets.COLUMNS)  # ISO D at 30 m/s: the tyres lift, none feasible
