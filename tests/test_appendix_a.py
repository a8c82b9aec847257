"""The MuJoCo model against an independent scipy solution of Appendix A."""

import numpy as np
import pytest

from sim import appendix_a, validation
from sim.config import load_config
from sim.episode import run_episode

PAPER = load_config("configs/paper.yaml")
TOLERANCE = 1e-3  # of max(peak |Y1 - Y2|, road height), at the default time step


@pytest.fixture(scope="module")
def references():
    return {(road, ctrl): validation.reference(PAPER, road, ctrl)
            for road in ("step", "bump") for ctrl in ("passive", "pd")}


@pytest.mark.parametrize("road", ["step", "bump"])
@pytest.mark.parametrize("controller", ["passive", "pd"], ids=["open_loop", "pd_closed_loop"])
def test_model_matches_appendix_a_and_converges(references, road, controller):
    expected = references[road, controller]
    coarse, peak = validation.relative_error(PAPER, road, controller, expected)
    fine_config = PAPER.replace(simulation=validation._with_timestep(PAPER, PAPER.simulation.timestep_s / 10))
    fine, _ = validation.relative_error(fine_config, road, controller, expected)
    print(f"{road} {controller}: peak {peak:.5f} m, error {coarse:.2e} at 1 ms, {fine:.2e} at 0.1 ms")
    assert coarse <= TOLERANCE
    assert fine < coarse / 10  # RK4 with a third-order road converges faster than linearly


def test_reference_sees_the_tyre_damper_term(references):
    """Without c2 (W' - Y2') the reference would differ from the model by far more than the tolerance,
    so the comparison above does test that term."""
    plant = PAPER.plant
    no_road_damping = appendix_a.simulate(
        plant, validation._road_of(PAPER, "step"), PAPER.simulation.control_period_s, 2000,
        controller=None)
    a, b = appendix_a.state_matrices(plant)
    assert b[3, 2] == pytest.approx(plant.c2 / plant.m2)
    result = run_episode(PAPER, "passive", "step")
    # Same road, but drop c2 W' from the reference: rebuild it with W' = 0.
    road = validation._road_of(PAPER, "step")

    class RateFree:
        height_m = road.height_m
        height = staticmethod(road.height)

        @staticmethod
        def rate(t):
            return 0.0 * np.asarray(t, dtype=float)

    wrong = appendix_a.simulate(plant, RateFree(), PAPER.simulation.control_period_s, 2000)
    error = np.max(np.abs((wrong["Y1"] - wrong["Y2"]) - result.trace.deflection[:2000])) / 0.1098
    good = np.max(np.abs((no_road_damping["Y1"] - no_road_damping["Y2"]) - result.trace.deflection[:2000])) / 0.1098
    assert error > 100 * TOLERANCE and good < TOLERANCE


@pytest.mark.parametrize("road", ["step", "bump"])
def test_trace_rows_satisfy_appendix_a(road):
    """Each row's body_acc is Y1'' of Appendix A with that row's force (and F acts +1 on the body)."""
    trace = run_episode(PAPER, "pid", road).trace
    p = PAPER.plant
    expected = (-p.c1 * (trace.Y1_dot - trace.Y2_dot) - p.k1 * (trace.Y1 - trace.Y2) + trace.F) / p.m1
    scale = np.max(np.abs(expected))
    assert np.max(np.abs(trace.body_acc - expected)) <= 1e-9 * scale


def test_recorded_road_is_the_profile():
    trace = run_episode(PAPER, "passive", "bump").trace
    road = validation._road_of(PAPER, "bump")
    np.testing.assert_allclose(trace.W, road.height(trace.t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(trace.W_dot, road.rate(trace.t), rtol=0, atol=1e-9)


EXPECTED_POLES = np.array([-23.976 - 35.187j, -23.976 + 35.187j, -0.1098 - 5.2504j, -0.1098 + 5.2504j])


def test_poles_of_the_linearised_mujoco_model():
    poles = validation.linearised_poles(PAPER)
    print("MuJoCo model poles:", validation.format_poles(poles))
    np.testing.assert_allclose(poles, EXPECTED_POLES, atol=6e-4)


def test_poles_of_appendix_a():
    np.testing.assert_allclose(appendix_a.open_loop_poles(PAPER.plant), EXPECTED_POLES, atol=6e-4)
