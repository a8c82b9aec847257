"""The quadratic damper (issue 14 item 3) inside the model against the event-located reference, and the
tyre metrics on a plant that lifts off (the one-sided tyre's force, not the linear formula)."""

import numpy as np
import pytest

from models import quarter_bus as qb
from sim import run as sim_run
from models.vehicle import from_plant
from sim.analysis import reference, nonlinear, nonlinear_validation
from sim.config import load_config
from sim.suite.fast_episode import run_fast_bus_episode
from sim.suite.fast_episode import run_fast_episode
from sim.suite.tasks import TASKS

PAPER = "configs/paper.yaml"


def _config(path=PAPER, *overrides):
    return load_config(path, ["simulation.duration_s=1.0", *overrides])


def test_off_in_every_shipped_config():
    for path in (None, PAPER, "configs/realistic.yaml"):
        assert load_config(path).nonlinear.damper_quadratic is False


def test_the_table_meets_the_quadratic_at_its_points_and_is_odd():
    n = nonlinear.suspension_nonlinearity(_config(PAPER, "nonlinear.damper_quadratic=true").nonlinear)
    assert n.epsilon_1_m2 is None and n.rebound_ratio is None and n.quadratic_n_s2_m2 == 2000.0
    table = n.damper_table()
    points = n.quadratic_step_m_s * np.arange(n.quadratic_stages + 1)
    for sign in (1.0, -1.0):  # the force on the body opposes the deflection rate
        assert np.allclose(-table.force_n(sign * points), sign * 2000.0 * points**2, rtol=1e-12, atol=1e-9)
    mid = 0.5 * (points[3] + points[4])  # linear between points: above the parabola (it is convex)
    assert -table.force_n(mid) > 2000.0 * mid**2
    model = qb.compile_model(load_config(PAPER).plant, 1e-3, suspension=n)
    assert model.nu == 2 + 2 * n.quadratic_stages  # a rebound and a compression actuator per segment


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_the_model_quadratic_damper_meets_the_reference():
    config = _config()
    case = nonlinear_validation.case(config, "step", "passive", "quadratic damper")
    assert case.relative_error < 1e-4  # measured 1.46e-5 over 5 s
    # Really tested: the linear damper's solution misses by far more.
    linear = reference.simulate(from_plant(config.plant), reference.profile_road(TASKS["step"](config).task.road), 1e-3, 1000)
    expected = nonlinear_validation.reference(nonlinear_validation.with_plant(config, "quadratic damper"), "step",
                                              "passive")
    miss = np.max(np.abs(linear["Y1"] - linear["Y2"] - (expected["Y1"] - expected["Y2"])))
    assert miss / case.peak_deflection_m > 100 * case.relative_error


def test_the_bus_corners_carry_the_same_damper():
    overrides = ("nonlinear.damper_quadratic=true", "nonlinear.damper_asymmetric=true")
    quarter = run_fast_episode(_config(PAPER, *overrides), "passive", "step")
    bus = run_fast_bus_episode(_config(PAPER, *overrides, "run.vehicle=half_bus", "roads.rig.road=step"),
                               "passive", "rig")
    for corner in ("fl", "rl"):
        assert np.max(np.abs(bus.trace[f"Y1_{corner}"] - bus.trace[f"Y2_{corner}"] - quarter.trace.deflection)) < 1e-12


@pytest.mark.parametrize("option, words", [
    ("nonlinear.damper_quadratic_n_s2_m2=-1", "must be > 0"),
    ("nonlinear.damper_quadratic_table_stages=0", "must be in 1..200"),
])
def test_bad_quadratic_damper_is_one_line_and_exit_2(tmp_path, capsys, option, words):
    assert sim_run.main(["--set", option, "--out", str(tmp_path / "out")]) == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 1 and words in lines[0], lines


# -- the tyre metrics with lift-off ---------------------------------------------------------
def test_the_tyre_metrics_use_the_force_the_lifting_tyre_has():
    """A sharp bump (0.15 m over 1 m at 10 m/s) throws the wheel off the road: in flight the linear
    formula's pull (-121 kN, measured) is not a force the plant has; its peak is then the push (54 kN)."""
    config = _config(PAPER, "nonlinear.tyre_liftoff=true", "roads.bump.height_m=0.15", "roads.bump.length_m=1.0")
    result = run_fast_episode(config, "passive", "bump")
    trace, plant = result.trace, config.plant
    static = (plant.m1 + plant.m2) * qb.STANDARD_GRAVITY_M_S2
    linear = plant.k2 * (trace.W - trace.Y2) + plant.c2 * (trace.W_dot - trace.Y2_dot)
    assert result.metrics["airborne_count"] >= 1 and linear.min() < -2 * static  # the linear tyre would pull hard
    # The plant's tyre: the tendon's k2 d + c2 d' plus the clipped actuator, max(0, total); dynamic part:
    total = np.maximum(static + linear, 0.0)
    assert result.metrics["peak_dynamic_tyre_force_n"] == pytest.approx(np.max(np.abs(total - static)), rel=1e-12)
    assert result.metrics["peak_dynamic_tyre_force_n"] < 0.5 * np.max(np.abs(linear))
    assert result.metrics["rms_tyre_load_ratio"] == pytest.approx(
        np.sqrt(np.mean((total - static) ** 2)) / static, rel=1e-12)
    assert result.metrics["tyre_lift_off_fraction"] == pytest.approx(np.mean(total <= 0.0))
    assert result.metrics["tyre_lift_off_fraction"] * 1e-3 * len(trace) == pytest.approx(
        result.metrics["airborne_time_s"])


def test_the_tyre_force_metric_matches_mujocos_own_tyre_force():
    """Independent of the formula: step the model and read MuJoCo's tyre tendon plus clipped actuator."""
    import mujoco

    config = _config(PAPER, "nonlinear.tyre_liftoff=true", "simulation.duration_s=0.2")
    env = TASKS["step"](config)
    env.reset()
    physics = env.physics
    model, data = physics.model.ptr, physics.data.ptr
    tyre, actuator = model.tendon(qb.TYRE_TENDON).id, model.actuator(qb.TYRE_FORCE).id
    plant = config.plant
    static = (plant.m1 + plant.m2) * qb.STANDARD_GRAVITY_M_S2
    forces, metric = [], []
    for _ in range(200):
        env.step(0.0)
        mujoco.mj_forward(model, data)
        # the tendon's passive force (+: pushing the wheel up) plus the clipped actuator's
        spring = -model.tendon_stiffness[tyre] * (data.ten_length[tyre] - model.tendon_lengthspring[tyre, 0])
        damper = -model.tendon_damping[tyre] * data.ten_velocity[tyre]
        forces.append(spring + damper + data.actuator_force[actuator])
        linear = plant.k2 * (physics.road_height() - physics.wheel_displacement()) + plant.c2 * (
            physics.road_rate() - physics.wheel_velocity())
        metric.append(static + max(linear, -static))  # what the metrics now take as the tyre's force
    forces = np.array(forces)
    assert forces.min() >= -1e-6 and np.any(forces < 1e-6)  # it never pulls, and it did lift off
    assert np.max(np.abs(np.array(metric) - forces)) < 1e-6 * static
