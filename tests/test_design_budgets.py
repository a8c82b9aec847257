"""sim.design.budgets: its constraints are the study's defaults, an unstable 1 kHz loop is left out,
and one design's values on the nine roads are the exact evaluation's on each road."""

import numpy as np

from sim.config import load_config
from sim.design import budgets
from sim.design import exact as ex
from sim.design.families import FAMILIES, Context

CONFIG = load_config()
CONTEXT = Context.of(CONFIG)


def test_the_constraints_are_three_sigma_of_the_rattle_space_the_static_load_and_the_actuator():
    rms = np.array([[[0.1, 0.08 / 3, 1 / 3, 20000 / 3]],         # every limit met exactly
                    [[0.1, 0.08 / 3 * 1.001, 0.1, 100.0]],       # travel over
                    [[0.1, 0.01, 1 / 3 * 1.001, 100.0]],         # tyre load over
                    [[0.1, 0.01, 0.1, 20000 / 3 * 1.001]]])      # force over
    assert budgets.feasible_mask(rms, CONFIG)[:, 0].tolist() == [True, False, False, False]


def test_a_design_unstable_at_1_khz_is_left_out():
    values = {**FAMILIES["pd"].defaults(CONFIG), "kp": 1e4, "kd": 1e6}  # stable in continuous time only
    assert budgets.evaluate(CONTEXT, "pd", values, budgets._roads()) is None


def test_one_design_on_every_road_is_the_exact_evaluation_on_that_road():
    values = {**FAMILIES["skyhook"].defaults(CONFIG), "c_sky": 30000.0}
    roads = budgets._roads()
    table = budgets.evaluate(CONTEXT, "skyhook", values, roads)
    assert table.shape == (9, len(budgets.OBJECTIVES))
    for k, road in enumerate(roads):
        exact = ex.exact_rms(*CONTEXT.design(FAMILIES["skyhook"], values), road, CONTEXT.static_load_n,
                             budgets.OBJECTIVES)
        np.testing.assert_allclose(table[k], [exact[o] for o in budgets.OBJECTIVES], rtol=1e-12)
    # a class up is four times the PSD: every RMS doubles at the same speed
    np.testing.assert_allclose(table[3:6], 2 * table[:3], rtol=1e-12)


def test_an_unknown_budgets_option_is_one_line_and_exit_2(capsys):
    from sim.design import budgets

    assert budgets.main(["--readme", "--bus"]) == 2
    err = capsys.readouterr()
    assert err.out == "" and len(err.err.strip().splitlines()) == 1 and "unrecognized arguments: --bus" in err.err
