"""The MuJoCo model against an independent scipy solution of Appendix A."""

import numpy as np
import pytest

from models.vehicle import from_plant
from sim.analysis import reference, validation
from sim.config import load_config
from sim.suite.episode import run_episode

PAPER = load_config("configs/paper.yaml")
TOLERANCE = 1e-3  # of max(peak |Y1 - Y2|, road height), at the default time step


class _References(dict):
    """``validation.reference`` of PAPER per (road, controller), each solved the first time a test asks for it
    (0.8 s of CPU each: the fast tier's one user needs one of the four)."""

    def __missing__(self, key):
        road, controller = key
        self[key] = value = validation.reference(PAPER, road, controller)
        return value


@pytest.fixture(scope="module")
def references():
    return _References()


@pytest.mark.parametrize("road", ["step", "bump"])
@pytest.mark.parametrize("controller", ["passive", "pd"], ids=["open_loop", "pd_closed_loop"])
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_model_matches_appendix_a_and_converges(references, road, controller):
    expected = references[road, controller]
    coarse, peak = validation.relative_error(PAPER, road, controller, expected)
    fine_config = PAPER.replace(simulation=validation._with_timestep(PAPER, PAPER.simulation.timestep_s / 10))
    fine, _ = validation.relative_error(fine_config, road, controller, expected)
    print(f"{road} {controller}: peak {peak:.5f} m, error {coarse:.2e} at 1 ms, {fine:.2e} at 0.1 ms")
    assert coarse <= TOLERANCE
    assert fine < coarse / 10  # RK4 with a third-order road converges faster than linearly


@pytest.mark.slow  # over ~1.5 s of CPU with its module fixture's run (it alone in the fast tier paid for it)
def test_reference_sees_the_tyre_damper_term(references):
    """Without c2 (W' - Y2') the reference would differ from the model by far more than the tolerance,
    so the comparison above does test that term."""
    plant = PAPER.plant
    no_road_damping = reference.simulate(
        from_plant(plant), reference.profile_road(validation._road_of(PAPER, "step")),
        PAPER.simulation.control_period_s, 2000)
    a, b = reference.paired_state_matrices(from_plant(plant))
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

    wrong = reference.simulate(from_plant(plant), reference.profile_road(RateFree()), PAPER.simulation.control_period_s,
                               2000)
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
    poles = validation.quarter_poles(PAPER)
    print("MuJoCo model poles:", validation.format_poles(poles))
    np.testing.assert_allclose(poles, EXPECTED_POLES, atol=6e-4)


@pytest.mark.slow  # ~3 s of CPU beyond its module fixture (measured 3.1-3.2 s at load 6-7): the road drives' runs
def test_the_simulators_road_drive_is_what_makes_the_model_accurate(references):
    errors = validation.road_drive_errors(PAPER, "step", references["step", "passive"])
    print("road drive errors:", errors)
    assert errors["hold"] > 10 * TOLERANCE  # the obvious method fails the tolerance
    assert errors["secant"] < TOLERANCE and errors["drive"] < errors["secant"] / 10


def _light_plate_error(expected, cancel: bool, mass_kg: float = 1000.0) -> float:
    from models import quarter_bus as qb
    from sim.suite.physics import Physics
    from sim.suite.tasks import VehicleTask
    from sim.suite.trace import TraceRecorder

    class Uncancelled(Physics):
        def drive_road(self):  # the same drive without the tyre-reaction term
            super().drive_road()
            h, t = self.model.opt.timestep, self.data.time
            height, rate = self.road.at(t)
            self.data.ctrl[self.layout.road_actuator] = 2.0 * (self.road.at(t + h)[0] - height - rate * h) / (h * h)

    spec = qb.build_spec(PAPER.plant, PAPER.simulation.timestep_s)
    spec.body("road_plate").mass = mass_kg
    spec.actuator(qb.ROAD_DRIVE).gear = [mass_kg, 0, 0, 0, 0, 0]
    physics = (Physics if cancel else Uncancelled).from_mujoco_model(spec.compile())
    task = VehicleTask(validation._road_of(PAPER, "step"))
    task.recorder = TraceRecorder(5000)
    with physics.reset_context():
        task.initialize_episode(physics)
    for _ in range(5000):
        task.before_step(np.zeros(1), physics)
        physics.step()
    reference = expected["Y1"] - expected["Y2"]
    return float(np.max(np.abs(task.recorder.trace().deflection - reference)) / np.max(np.abs(reference)))


def test_tyre_reaction_is_cancelled(references):
    """On a 1 t road plate the tyre force would move the road; the drive cancels its reaction.
    (The shipped 1e8 kg plate makes the reaction negligible either way.)"""
    expected = references["step", "passive"]
    assert _light_plate_error(expected, cancel=True) < TOLERANCE
    assert _light_plate_error(expected, cancel=False) > 3 * TOLERANCE


@pytest.mark.parametrize("road", ["step", "bump"])
def test_wheel_rows_satisfy_the_second_equation_with_the_tyre_damper(road):
    """m2 Y2'' = c1 (Y1' - Y2') + k1 (Y1 - Y2) + c2 (W' - Y2') + k2 (W - Y2) - F, step by step."""
    import controllers
    import sim

    env = sim.load(road, {"config": PAPER, "record": True})
    controller = controllers.make("pd", 0.001, PAPER.controllers["pd"])
    p, physics = PAPER.plant, env.physics
    timestep, worst, scale = env.reset(), 0.0, 0.0
    for _ in range(1500):
        env.task.before_step(np.array([controller(timestep.observation)]), physics)  # forwards with F_k
        y1, y1d, y2, y2d = (physics.body_displacement(), physics.body_velocity(),
                            physics.wheel_displacement(), physics.wheel_velocity())
        w, wd, force = physics.road_height(), physics.road_rate(), physics.active_force()
        expected = (p.c1 * (y1d - y2d) + p.k1 * (y1 - y2) + p.c2 * (wd - y2d) + p.k2 * (w - y2) - force) / p.m2
        worst = max(worst, abs(physics.wheel_acceleration() - expected))
        scale = max(scale, abs(expected))
        timestep = env.step(np.array([force]))
    assert worst <= 1e-9 * scale


def test_linearised_mujoco_state_matrix_is_the_references_a():
    """The one linearisation (sim.analysis.validation.linearised_state_matrix) on the one station:
    the MuJoCo quarter bus's d(x')/dx, x = (Y1, Y2, Y1', Y2'), is the reference's A itself."""
    from models import quarter_bus as qb

    vehicle = from_plant(PAPER.plant)
    names = validation.joint_names(vehicle)
    assert names == [qb.BODY_JOINT, qb.WHEEL_JOINT]
    jacobian = validation.linearised_state_matrix(qb.compile_model(PAPER.plant, PAPER.simulation.timestep_s), names)
    a = reference.state_matrices(vehicle)[0]
    assert np.max(np.abs(jacobian - a)) < 1e-8 * np.max(np.abs(a))


@pytest.mark.parametrize("road", ["pothole", "kerb"])
@pytest.mark.parametrize("controller", ["passive", "pd"], ids=["open_loop", "pd_closed_loop"])
def test_the_quarter_bus_on_the_pothole_and_the_kerb_matches_appendix_a(road, controller):
    """The bus's one-sided roads under the quarter bus's one wheel (the left track), against Appendix A on
    the road written here from the config's figures, not by sim.roads."""
    from sim.suite.episode import build_controller

    config = PAPER
    r = getattr(config.roads, road)
    height = -r.depth_m if road == "pothole" else r.height_m
    profile = reference.cosine_bump(height, r.length_m, r.speed_m_s, r.start_m)
    steps = round(config.simulation.duration_s / config.simulation.control_period_s)
    laws = None if controller == "passive" else [build_controller(config, controller)]
    expected = reference.simulate(from_plant(config.plant), lambda t: tuple(np.array([v]) for v in profile(t)),
                                  config.simulation.control_period_s, steps, laws,
                                  force_limit_n=config.actuator.force_limit_n)
    result = run_episode(config, controller, road)
    assert result.ok
    deflection = expected["Y1"] - expected["Y2"]
    scale = max(float(np.max(np.abs(deflection))), abs(height))
    error = float(np.max(np.abs(result.trace.deflection - deflection))) / scale
    print(f"{road} {controller}: peak {np.max(np.abs(deflection)):.5f} m, error {error:.2e} at 1 ms")
    assert error <= TOLERANCE
    np.testing.assert_allclose(result.trace.W, [profile(t)[0] for t in result.trace.t], rtol=0, atol=1e-12)
