"""Road profiles: exact rates, shapes, and the scalar fast path agreeing with the arrays."""

import re

import numpy as np
import pytest

from sim.errors import ConfigError
from sim.roads.base import BumpRoad, StepRoad

ROADS = {
    "step": StepRoad(step_height_m=0.1, rise_time_s=0.02, start_s=0.1),
    "pothole": StepRoad(step_height_m=-0.05, rise_time_s=0.01),
    "bump": BumpRoad(bump_height_m=0.08, length_m=3.0, speed_m_s=10.0, start_m=2.0),
}


@pytest.mark.parametrize("name", list(ROADS))
def test_rate_is_the_derivative_of_height(name):
    road = ROADS[name]
    t = np.linspace(0.0, 1.0, 20001)
    h = 1e-7
    numeric = (road.height(t + h) - road.height(t - h)) / (2 * h)
    # The second derivative jumps at the ends of a rise: allow h |W''| there.
    np.testing.assert_allclose(road.rate(t), numeric, atol=1e-4 * np.max(np.abs(numeric)))


@pytest.mark.parametrize("name", list(ROADS))
def test_scalar_path_equals_the_array_path(name):
    road = ROADS[name]
    for t in np.linspace(-0.1, 1.0, 2201):
        height, rate = road.at(float(t))
        assert height == pytest.approx(float(road.height(t)), rel=1e-14, abs=1e-17)
        assert rate == pytest.approx(float(road.rate(t)), rel=1e-14, abs=1e-15)


def test_step_rises_by_its_height_over_the_rise_time():
    road = ROADS["step"]
    assert road.height(0.1) == 0.0 and road.height(0.12) == pytest.approx(0.1)
    assert road.height(0.11) == pytest.approx(0.05)
    assert road.rate(0.11) == pytest.approx(0.5 * np.pi * 0.1 / 0.02)
    assert road.height_m == 0.1 and ROADS["pothole"].height_m == 0.05


def test_bump_is_crossed_at_speed():
    road = ROADS["bump"]
    start, duration = 2.0 / 10.0, 3.0 / 10.0
    assert road.duration_s == pytest.approx(duration)
    assert road.height(start) == 0.0 and road.height(start + duration) == pytest.approx(0.0, abs=1e-15)
    assert road.height(start + duration / 2) == pytest.approx(0.08)
    assert road.rate(start + duration / 4) == pytest.approx(np.pi * 0.08 / duration)


@pytest.mark.parametrize("overrides, key", [
    (["roads.step.rise_time_s=0.002"], "roads.step.rise_time_s"),
    (["roads.step.rise_time_s=0.02", "simulation.timestep_s=0.01", "simulation.control_period_s=0.01"],
     "roads.step.rise_time_s"),
    (["run.road=bump", "roads.bump.length_m=0.05"], "roads.bump.length_m / speed_m_s / 2"),
    (["run.road=bumps", "roads.bumps.length_m=0.05"], "roads.bumps.length_m / speed_m_s / 2"),
], ids=["step-2-steps", "coarse-timestep", "bump", "bumps"])
def test_a_rise_shorter_than_five_physics_steps_is_one_line(tmp_path, capsys, overrides, key):
    from sim import run

    road = next((o.split("=")[1] for o in overrides if o.startswith("run.road=")), "step")
    argv = ["--ctrl", "passive", "--road", road, "--out", str(tmp_path / "o")]
    for override in overrides:
        if not override.startswith("run.road="):
            argv += ["--set", override]
    assert run.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{key}: the rise lasts" in err and "needs at least 5" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("overrides, where", [
    (["roads.step.rise_time_s=0.002"], "--set roads.step.rise_time_s=0.002"),
    (["roads.step.rise_time_s=0.02", "simulation.timestep_s=0.01", "simulation.control_period_s=0.01"],
     "--set roads.step.rise_time_s=0.02, --set simulation.timestep_s=0.01"),
    (["roads.step.rise_time_s=0.5", "roads.step.rise_time_s=0.003"], "--set roads.step.rise_time_s=0.003"),
], ids=["rise", "rise-and-timestep", "set-twice"])
def test_a_too_short_rise_names_the_set_options_it_came_from(overrides, where):
    from sim.config import load_config
    from sim.suite.roads import step_road

    with pytest.raises(ConfigError) as error:
        step_road(load_config(None, overrides), None)
    assert str(error.value).startswith(f"{where}: roads.step.rise_time_s: the rise lasts")


def test_a_too_short_rise_from_a_file_names_the_file(tmp_path):
    from sim.config import load_config
    from sim.suite.roads import step_road

    path = tmp_path / "short.yaml"
    path.write_text("roads:\n  step:\n    rise_time_s: 0.002\n")
    with pytest.raises(ConfigError, match=rf"^{re.escape(str(path))}: roads.step.rise_time_s: the rise lasts"):
        step_road(load_config(path, ["run.seed=3"]), None)  # a --set of another key is not blamed


def test_a_rise_of_five_steps_runs():
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_episode

    config = load_config(None, ["roads.step.rise_time_s=0.005", "simulation.duration_s=0.05"])
    assert run_fast_episode(config, "passive", "step", 0).ok
