"""Tyre lift-off (issue 14): the one-sided tyre inside the MuJoCo model against its event-located reference."""

import numpy as np
import pytest

from models import quarter_bus as qb
from models.vehicle import from_plant
from sim.analysis import reference, liftoff_mechanisms, nonlinear, nonlinear_validation
from sim.config import load_config
from sim.suite.fast_episode import run_fast_bus_episode
from sim.suite.vehicles import compile_bus
from sim.suite.fast_episode import run_fast_episode
from sim.suite.tasks import TASKS

PAPER = "configs/paper.yaml"


def _config(path=PAPER, *overrides):
    return load_config(path, ["simulation.duration_s=1.0", *overrides])


def test_off_in_default_and_paper_on_in_realistic():
    assert load_config(None).nonlinear.tyre_liftoff is False
    assert load_config(PAPER).nonlinear.tyre_liftoff is False
    assert load_config("configs/realistic.yaml").nonlinear.tyre_liftoff is True


def test_off_leaves_the_model_linear_and_on_moves_the_tyre_into_a_clipped_actuator():
    plant = load_config(PAPER).plant
    off = qb.compile_model(plant, 1e-3)
    on = qb.compile_model(plant, 1e-3, tyre_liftoff=True)
    tyre = off.tendon(qb.TYRE_TENDON).id
    assert off.nu == 2 and off.tendon_stiffness[tyre] == plant.k2
    assert on.nu == 3 and on.tendon_stiffness[tyre] == plant.k2 and on.tendon_damping[tyre] == plant.c2
    actuator = on.actuator(qb.TYRE_FORCE)  # adds max(0, -T) to the tendon's T
    assert actuator.forcerange[0] == 0.0 and actuator.biasprm[1] == plant.k2 and actuator.biasprm[2] == plant.c2
    for name in ("half_bus", "full_bus"):
        assert compile_bus(_config(PAPER, f"run.vehicle={name}")).nu == 2 * (2 if name == "half_bus" else 4)
        model = compile_bus(_config(PAPER, f"run.vehicle={name}", "nonlinear.tyre_liftoff=true"))
        assert sum(model.actuator(i).name.endswith("_" + qb.TYRE_FORCE) for i in range(model.nu)) == (
            2 if name == "half_bus" else 4)


def test_the_paper_step_lifts_the_wheel_and_the_model_meets_the_reference():
    config = nonlinear_validation.with_liftoff(_config())
    expected = nonlinear_validation.reference(config, "step", "passive")
    assert len(expected["events"]) == 2 and list(expected["events"][:, 1]) == [0.0, 1.0]  # one flight, landed
    result = run_fast_episode(config, "passive", "step")
    deflection = expected["Y1"] - expected["Y2"]
    error = np.max(np.abs(result.trace.deflection - deflection)) / np.max(np.abs(deflection))
    assert error < 1e-4  # measured 1.2e-5; the bound is 1e-3
    assert result.metrics["airborne_count"] == 1
    airborne, _ = nonlinear_validation.flights(expected["events"], config.simulation.duration_s)
    assert abs(result.metrics["airborne_time_s"] - airborne) <= config.simulation.control_period_s
    # The lift-off is really tested: the linear tyre's solution misses by far more than the tolerance.
    linear = reference.simulate(from_plant(config.plant), reference.profile_road(TASKS["step"](config).task.road), 1e-3, len(deflection))
    assert np.max(np.abs(linear["Y1"] - linear["Y2"] - deflection)) / np.max(np.abs(deflection)) > 100 * error


def test_the_flying_wheel_feels_no_tyre_force():
    config = nonlinear_validation.with_liftoff(_config())
    result = run_fast_episode(config, "passive", "step")
    trace, plant = result.trace, config.plant
    static = (plant.m1 + plant.m2) * qb.STANDARD_GRAVITY_M_S2
    would = nonlinear.total_tyre_force_n(plant.k2, plant.c2, static, trace.W, trace.W_dot, trace.Y2, trace.Y2_dot)
    flying = np.flatnonzero(would < -1000.0)
    assert flying.size > 3
    # Free flight between rows: Y2'' = -(m1 + m2) g / m2 + suspension / m2 (no tyre term).
    k = flying[len(flying) // 2]
    h = trace.t[1] - trace.t[0]
    suspension = plant.k1 * trace.deflection[k] + plant.c1 * (trace.Y1_dot[k] - trace.Y2_dot[k])
    free = (suspension - static) / plant.m2
    measured = (trace.Y2_dot[k + 1] - trace.Y2_dot[k - 1]) / (2 * h)
    assert measured == pytest.approx(free, rel=2e-2)


def test_the_bus_corners_carry_the_same_tyre():
    """On the in-phase rig the symmetric full bus is four quarter buses: the same flights, the same motion."""
    quarter = run_fast_episode(_config(PAPER, "nonlinear.tyre_liftoff=true"), "passive", "step")
    bus = run_fast_bus_episode(_config(PAPER, "nonlinear.tyre_liftoff=true", "run.vehicle=full_bus",
                                       "roads.rig.road=step"), "passive", "rig")
    for corner in ("fl", "fr", "rl", "rr"):
        assert np.max(np.abs(bus.trace[f"Y1_{corner}"] - bus.trace[f"Y2_{corner}"] - quarter.trace.deflection)) < 1e-12
        assert bus.metrics[f"{corner}_airborne_count"] == quarter.metrics["airborne_count"] == 1
        assert bus.metrics[f"{corner}_airborne_time_s"] == quarter.metrics["airborne_time_s"]


def test_the_actuator_is_the_most_exact_of_the_three_mechanisms():
    errors = liftoff_mechanisms.errors(duration_s=0.5)
    assert errors["actuator"] < errors["contact"] < errors["deadband"]
    assert errors["actuator"] < 5e-5


# -- bump stops ---------------------------------------------------------------------------
def test_stops_are_off_in_default_and_paper_on_in_realistic():
    assert load_config(None).nonlinear.bump_stops is False
    assert load_config(PAPER).nonlinear.bump_stops is False
    assert load_config("configs/realistic.yaml").nonlinear.bump_stops is True
    assert nonlinear.bump_stops(load_config(None).nonlinear) is None
    assert qb.compile_model(load_config(PAPER).plant, 1e-3).ntendon == 2


def test_the_stop_law_is_progressive_and_zero_inside_the_rattle_space():
    stops = nonlinear.bump_stops(load_config("configs/realistic.yaml").nonlinear)
    assert stops.force_n(0.0) == 0.0 and stops.force_n(-stops.compression_m + 1e-9) == 0.0
    assert stops.force_n(stops.rebound_m - 1e-9) == 0.0
    beyond = np.array([0.005, 0.015, 0.025])
    compression = stops.force_n(-stops.compression_m - beyond)
    rebound = stops.force_n(stops.rebound_m + beyond)
    assert np.all(compression > 0) and np.all(rebound < 0)  # the compression stop pushes the body up
    rates = np.diff(compression) / np.diff(beyond)
    assert rates[1] > rates[0]  # stiffens


def test_the_model_stops_meet_the_reference_on_the_paper_step():
    config = nonlinear_validation.with_plant(_config(), "bump stops")
    expected = nonlinear_validation.reference(config, "step", "passive")
    deflection = expected["Y1"] - expected["Y2"]
    result = run_fast_episode(config, "passive", "step")
    error = np.max(np.abs(result.trace.deflection - deflection)) / np.max(np.abs(deflection))
    assert error < 1e-4  # measured 4.2e-5; the bound is 1e-3
    assert result.metrics["stop_hits"] >= 1 and result.metrics["peak_stop_force_n"] > 10000.0
    stops = nonlinear.bump_stops(config.nonlinear)
    assert result.metrics["peak_stop_force_n"] == pytest.approx(np.max(np.abs(stops.force_n(deflection))), rel=1e-2)
    # The stops are really tested: the travel without them goes 9 mm further.
    linear = reference.simulate(from_plant(config.plant), reference.profile_road(TASKS["step"](config).task.road), 1e-3, len(deflection))
    assert np.max(np.abs(linear["Y1"] - linear["Y2"] - deflection)) / np.max(np.abs(deflection)) > 100 * error


def test_the_bus_corners_carry_the_same_stops():
    overrides = ("nonlinear.tyre_liftoff=true", "nonlinear.bump_stops=true")
    quarter = run_fast_episode(_config(PAPER, *overrides), "passive", "step")
    bus = run_fast_bus_episode(_config(PAPER, *overrides, "run.vehicle=full_bus", "roads.rig.road=step"),
                               "passive", "rig")
    assert quarter.metrics["stop_hits"] >= 1
    for corner in ("fl", "fr", "rl", "rr"):
        assert np.max(np.abs(bus.trace[f"Y1_{corner}"] - bus.trace[f"Y2_{corner}"] - quarter.trace.deflection)) < 1e-12
        assert bus.metrics[f"{corner}_stop_hits"] == quarter.metrics["stop_hits"]
        assert bus.metrics[f"{corner}_peak_stop_force_n"] == pytest.approx(quarter.metrics["peak_stop_force_n"])


@pytest.mark.parametrize("option, words", [
    ("nonlinear.compression_travel_m=0", "inside the static deflection"),
    ("nonlinear.rebound_travel_m=-0.01", "rest state already violates"),
    ("nonlinear.stop_stiffness_n_m=[1000000.0, -1.0]", "rates > 0"),
])
def test_bad_stops_are_one_line_and_exit_2(tmp_path, capsys, option, words):
    from sim import run  # in-process main(argv): tests/test_cli_run.py runs sim.run across the process boundary

    code = run.main(["--set", option, "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and words in lines[0], err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("option", ["nonlinear.tyre_liftoff=true", "nonlinear.bump_stops=true"])
def test_configured_but_never_engaged_is_the_linear_model_bit_for_bit(option):
    """The paper's PD on the step keeps the wheel on the road and inside the rattle space."""
    linear = run_fast_episode(_config(), "pd", "step")
    configured = run_fast_episode(_config(PAPER, option), "pd", "step")
    assert configured.metrics["airborne_count"] == 0 and configured.metrics.get("stop_hits", 0) == 0
    assert np.array_equal(configured.trace.to_array(), linear.trace.to_array())


# -- hardening spring and asymmetric damper -----------------------------------------------
def test_spring_and_damper_are_off_in_default_and_paper_on_in_realistic():
    for path, on in ((None, False), (PAPER, False), ("configs/realistic.yaml", True)):
        n = load_config(path).nonlinear
        assert n.spring_hardening is on and n.damper_asymmetric is on
    assert nonlinear.suspension_nonlinearity(load_config(None).nonlinear) is None


def test_the_spring_table_meets_the_cubic_at_its_points_and_hardens():
    n = nonlinear.suspension_nonlinearity(load_config("configs/realistic.yaml").nonlinear)
    k1 = 80000.0
    table = n.spring_table(k1)
    points = n.table_start_m + n.table_step_m * np.arange(1, n.table_stages + 1)
    for sign in (1.0, -1.0):  # symmetric: the body is pushed back towards rest
        assert np.allclose(-sign * table.force_n(sign * points), k1 * n.epsilon_1_m2 * points**3, rtol=1e-12)
    assert table.force_n(0.5 * n.table_start_m) == 0.0 and all(r > 0 for r in table.stiffness_n_m)


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_the_model_spring_and_damper_meet_the_reference():
    config = _config()
    case = nonlinear_validation.case(config, "step", "passive", "spring + damper")
    assert case.relative_error < 1e-4  # measured 1.25e-5
    # Really tested: the linear plant's solution misses by far more.
    linear = reference.simulate(from_plant(config.plant), reference.profile_road(TASKS["step"](config).task.road), 1e-3, 1000)
    expected = nonlinear_validation.reference(nonlinear_validation.with_plant(config, "spring + damper"), "step",
                                              "passive")
    miss = np.max(np.abs(linear["Y1"] - linear["Y2"] - (expected["Y1"] - expected["Y2"])))
    assert miss / case.peak_deflection_m > 100 * case.relative_error


def test_all_four_on_the_bus_corners_are_the_quarter_bus():
    overrides = ("nonlinear.tyre_liftoff=true", "nonlinear.bump_stops=true", "nonlinear.spring_hardening=true",
                 "nonlinear.damper_asymmetric=true")
    quarter = run_fast_episode(_config(PAPER, *overrides), "passive", "step")
    bus = run_fast_bus_episode(_config(PAPER, *overrides, "run.vehicle=half_bus", "roads.rig.road=step"),
                               "passive", "rig")
    for corner in ("fl", "rl"):
        assert np.max(np.abs(bus.trace[f"Y1_{corner}"] - bus.trace[f"Y2_{corner}"] - quarter.trace.deflection)) < 1e-12


def test_a_rebound_ratio_below_one_is_one_line_and_exit_2(tmp_path, capsys):
    from sim import run  # in-process main(argv), as above

    code = run.main(["--set", "nonlinear.damper_rebound_ratio=0.5", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2 and len(lines) == 1 and "at least the compression damping" in lines[0], err
    assert not (tmp_path / "out").exists()
