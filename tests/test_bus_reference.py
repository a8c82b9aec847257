"""The bus model against its independent linear equations (sim.analysis.reference): poles, and the two exact
reductions (the reference's own checks: tests/test_reference.py).

(a) the MuJoCo model linearised at rest has the reference's state matrix and poles;
(b) on the in-phase four-post rig the symmetric full bus moves in pure heave and every
    corner is the quarter bus, trace for trace; (c) with the same road on the left and
    the right track the full bus is the half bus.
"""

from dataclasses import replace

import numpy as np
import pytest

from models import bus
from models.vehicle import from_bus
from sim.analysis import validation as bv
from sim.analysis import reference as ref
from tests.reference_support import TABLE_1, moved, relative

PERIOD_S = 0.001
BUSES = ("half_bus", "full_bus")


# -- (a) poles -------------------------------------------------------------------------------
@pytest.mark.parametrize("vehicle", BUSES)
@pytest.mark.parametrize("make", [lambda v: bus.default_parameters(v, TABLE_1), moved], ids=["default", "moved"])
def test_linearised_mujoco_poles_equal_the_reference(vehicle, make):
    params = make(vehicle)
    expected = ref.poles(from_bus(params))
    simulated = bv.linearised_poles(bus.compile_model(params, 0.001), from_bus(params))
    assert len(simulated) == len(expected) == 2 * (len(bus.body_dofs(vehicle)) + len(params.corners))
    assert np.max(np.abs(simulated - expected) / np.abs(expected)) < 1e-6


@pytest.mark.parametrize("vehicle", BUSES)
def test_linearised_mujoco_state_matrix_is_the_reference_a(vehicle):
    """Same coordinates in the same order (body, then the wheels in corner order): A itself agrees."""
    params = moved(vehicle)
    names = bv.joint_names(from_bus(params))
    jacobian = bv.linearised_state_matrix(bus.compile_model(params, 0.001), names)
    a = ref.state_matrices(from_bus(params))[0]
    assert names[:2] == ["body_heave", "body_pitch"]
    assert np.max(np.abs(jacobian - a)) < 1e-8 * np.max(np.abs(a))


# -- (b) the in-phase four-post rig, (c) the same road on both tracks: through the bus suite --
def _paper(duration_s=2.0, **bus_changes):
    from sim.config import load_config

    paper = load_config("configs/paper.yaml")
    return paper.replace(simulation=replace(paper.simulation, duration_s=duration_s),
                         bus=replace(paper.bus, **bus_changes))


# The lean loop (sim.suite.fast_episode): the episode of sim.suite.episode.run_episode bit for bit on every
# vehicle, the rig, the step and the bump included (tests/test_fast_episode.py, tests/test_bus_suite.py), at a
# fraction of its cost: these tests are about the model's reductions, not the loop.
def _bus_run(config, controller, road, vehicle):
    from sim.suite.fast_episode import run_fast_bus_episode

    result = run_fast_bus_episode(config, controller, road, vehicle=vehicle)
    assert result.ok, result.message
    return result.trace


@pytest.mark.parametrize("road", ["step", "bump"])
@pytest.mark.parametrize("controller", ["passive", "pd"])
def test_four_post_rig_moves_the_symmetric_full_bus_in_pure_heave_as_the_quarter_bus(road, controller):
    from sim.suite.fast_episode import run_fast_episode

    config = _paper()
    config = config.replace(roads=replace(config.roads, rig=replace(config.roads.rig, road=road)))
    quarter = run_fast_episode(config, controller, road)
    assert quarter.ok, quarter.message
    quarter = quarter.trace
    full = _bus_run(config, controller, "rig", "full_bus")
    assert len(full) == len(quarter) == 2000
    assert np.max(np.abs(full["pitch"])) < 1e-15 and np.max(np.abs(full["roll"])) < 1e-15
    for c in bus.CORNERS["full_bus"]:
        np.testing.assert_array_equal(full[f"W_{c}"], quarter.W)
        for name in ("Y1", "Y1_dot", "Y2", "Y2_dot", "body_acc"):
            assert relative(full[f"{name}_{c}"], getattr(quarter, name)) < 1e-9, (c, name)
        assert relative(full[f"Y1_{c}"] - full[f"Y2_{c}"], quarter.Y1 - quarter.Y2) < 1e-9
        if controller != "passive":
            assert relative(full[f"F_{c}"], quarter.F) < 1e-9


def _stations(front: bus.CornerParameters, rear: bus.CornerParameters) -> dict:
    keys = ("m2", "k1", "c1", "k2", "c2")
    as_config = lambda s: {k: getattr(s, k) for k in keys}
    return {"fl": as_config(front), "fr": as_config(front), "rl": as_config(rear), "rr": as_config(rear)}


@pytest.mark.parametrize("loaded", [False, True], ids=["default", "rear_loaded"])
@pytest.mark.parametrize("road", ["step", "bump"])
@pytest.mark.parametrize("controller", ["passive", "pd"])
def test_same_road_on_both_tracks_makes_the_full_bus_the_half_bus(loaded, road, controller):
    """The suite's step and hump lie on both tracks: the full bus is two half buses of half its mass."""
    changes = {}
    if loaded:
        from sim.config import load_config

        base = load_config("configs/paper.yaml").bus
        front = bus.CornerParameters(m2=300.0, k1=70000.0, c1=300.0, k2=450000.0, c2=14000.0)
        rear = bus.CornerParameters(m2=360.0, k1=95000.0, c1=420.0, k2=520000.0, c2=16000.0)
        corners = _stations(front, rear)
        changes = dict(cg_x_m=-0.8, mass_kg=13000.0, corners=type(base.corners)(**{
            c: type(base.corners.fl)(**values) for c, values in corners.items()}))
    config = _paper(**changes)
    full = _bus_run(config, controller, road, "full_bus")
    half = _bus_run(config, controller, road, "half_bus")
    assert np.max(np.abs(full["roll"])) < 1e-15
    for name in ("Z", "Z_dot", "pitch", "pitch_dot"):
        assert relative(full[name], half[name]) < 1e-9, name
    for left, right in (("fl", "fr"), ("rl", "rr")):
        for name in ("Y1", "Y1_dot", "Y2", "Y2_dot", "F"):
            if name == "F" and controller == "passive":
                continue
            assert relative(full[f"{name}_{left}"], half[f"{name}_{left}"]) < 1e-9, (left, name)
            assert relative(full[f"{name}_{right}"], half[f"{name}_{left}"]) < 1e-9, (right, name)


# -- the error table on short runs (the full one: python -m sim.validate) ---------------------
def _short_paper(duration_s=1.5, overrides=()):
    from sim.config import load_config

    paper = load_config("configs/paper.yaml", list(overrides))
    return paper.replace(simulation=replace(paper.simulation, duration_s=duration_s))


# The sine's and the chirp's rate jumps where a rear wheel meets them (from the level road, a wheelbase later):
# MuJoCo's step takes the road plate's velocity jump to second order (a 10x smaller step, about 30x less error),
# where the smooth roads converge at third order. The sine at 5 Hz: at its 1 Hz the 1 ms error (9e-9) is already
# at the reference's floor, so no convergence shows.
_RATE_JUMPS = {"sine": ("roads.sine.frequency_hz=5",), "chirp": ()}


@pytest.mark.parametrize("vehicle", BUSES)
@pytest.mark.parametrize("road, controller", [("step", "passive"), ("pothole", "pd"), ("bumps", "pd"), ("sine", "pd"),
                                              ("chirp", "passive")])
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_suite_runs_match_the_reference_and_converge(vehicle, road, controller):
    from sim.suite.vehicles import bus_parameters, with_vehicle

    config = with_vehicle(_short_paper(overrides=_RATE_JUMPS.get(road, ())), vehicle)
    params = bus_parameters(config, vehicle)
    fine = config.replace(simulation=replace(config.simulation, timestep_s=config.simulation.timestep_s / 10))
    coarse_error, peak = bv.run_error(config, params, road, controller)
    fine_error, _ = bv.run_error(fine, params, road, controller)
    print(f"{vehicle} {road} {controller}: peak {peak:.5f} m, {coarse_error:.2e} at 1 ms, {fine_error:.2e} at 0.1 ms")
    assert coarse_error <= 1e-5 * 2  # the quarter bus's figure, 1.2e-5 on the step
    if road in _RATE_JUMPS:
        assert fine_error < coarse_error / 20
    elif vehicle == "half_bus":  # exactly linear: third order, 1000x for a 10x smaller step
        assert fine_error < coarse_error / 500
    else:  # down to the floor of the rotation's second-order terms (sim.analysis.validation.equal_inertia_cases)
        assert fine_error < min(coarse_error / 20, 1e-7)


def test_the_comparison_sees_a_wrong_roll_inertia():
    """With Ixx 2 % off in the reference, the one-sided pothole's error is far above the bound."""
    from sim.suite.vehicles import bus_parameters, with_vehicle

    config = with_vehicle(_short_paper(), "full_bus")
    params = bus_parameters(config, "full_bus")
    wrong = replace(params, roll_inertia_kg_m2=params.roll_inertia_kg_m2 * 1.02)
    assert bv.run_error(config, params, "pothole", "passive")[0] < 1e-5
    assert bv.run_error(config, wrong, "pothole", "passive")[0] > 1e-3


def test_a_run_on_another_road_than_the_reference_is_refused():
    from sim.suite.vehicles import bus_parameters, with_vehicle

    config = with_vehicle(_short_paper(0.5), "half_bus")
    params = bus_parameters(config, "half_bus")
    deeper = config.replace(roads=replace(config.roads, pothole=replace(config.roads.pothole, depth_m=0.06)))
    original = bv.recorded_run
    try:
        bv.recorded_run = lambda c, v, r, k: original(deeper, v, r, k)
        with pytest.raises(RuntimeError, match="the run's road"):
            bv.run_error(config, params, "pothole", "passive")
    finally:
        bv.recorded_run = original


def test_with_equal_pitch_and_yaw_inertia_the_full_bus_converges_at_third_order():
    """Izz = Iyy removes the rotation's second-order terms: what is left is the integrator's error."""
    from sim.suite.vehicles import bus_parameters, with_vehicle

    config = with_vehicle(_short_paper(), "full_bus")
    config = config.replace(bus=replace(config.bus, yaw_inertia_kg_m2=config.bus.pitch_inertia_kg_m2))
    params = bus_parameters(config, "full_bus")
    fine = config.replace(simulation=replace(config.simulation, timestep_s=config.simulation.timestep_s / 10))
    coarse_error = bv.run_error(config, params, "pothole", "pd")[0]
    fine_error = bv.run_error(fine, params, "pothole", "pd")[0]
    assert 2.8 < bv.convergence_order(coarse_error, fine_error) < 3.2


def test_reference_on_the_recorded_road_is_close_to_the_exact_one():
    assert bv.trace_road_difference(_short_paper(), "full_bus", "step") < 1e-6
