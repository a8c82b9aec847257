"""sim.analysis.frequency: the linearised MuJoCo loop equals Appendix A; the sampled loop equals the simulator."""

import csv

import numpy as np
import pytest

from sim import frequency as entry
from sim.analysis import frequency as fr
from sim.config import load_config
from sim.roads.profiles import SineRoad
from sim.suite.episode import build_controller
from sim.suite.fast_episode import run_fast_episode

CONFIG = load_config(None, ["actuator.force_limit_n=null"])
PLANT = fr.linearise(CONFIG.plant)
FREQUENCIES = np.logspace(-1, 2, 40)


def test_the_linearised_model_is_appendix_a():
    from sim.analysis.appendix_a import open_loop_poles

    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(PLANT.a)),
                               np.sort_complex(open_loop_poles(CONFIG.plant)), rtol=1e-9)
    resonance = fr.resonances_hz(PLANT)
    assert resonance["body"] == pytest.approx(0.836, abs=1e-3)
    assert resonance["wheel_hop"] == pytest.approx(6.777, abs=1e-3)


@pytest.mark.parametrize("name", ["passive", "p", "pi", "pd", "pid", "skyhook", "groundhook", "hybrid", "lqr"])
def test_continuous_loop_equals_the_python_control_reference(name):
    pytest.importorskip("control")
    controller = build_controller(CONFIG, name)
    assert fr.reference_difference(CONFIG.plant, controller, PLANT, FREQUENCIES) < 1e-8


def test_velocity_input_is_displacement_over_jw():
    form = fr.linear_form(build_controller(CONFIG, "skyhook"))
    displacement = fr.response(PLANT, form, FREQUENCIES, "displacement")
    velocity = fr.response(PLANT, form, FREQUENCIES, "velocity")
    for output in fr.OUTPUTS:
        np.testing.assert_allclose(velocity[output] * 2j * np.pi * FREQUENCIES, displacement[output], rtol=1e-10)


@pytest.mark.parametrize("name, frequency_hz", [("pid", 6.8), ("pid", 20.0), ("lqr", 6.8)])
def test_the_sampled_loop_is_the_simulators_sine_response(name, frequency_hz):
    """The 1 kHz PID: the discrete loop predicts the simulated sine to 1e-4; the continuous one is off by > 1 %."""
    config = CONFIG.replace(simulation=type(CONFIG.simulation)(**{**CONFIG.simulation.__dict__, "duration_s": 6.0}))
    controller = build_controller(config, name)
    trace = run_fast_episode(config, name, "step", 0, road_profile=SineRoad(0.001, frequency_hz)).trace
    window = trace.t >= 4.0
    series = entry.sine_outputs(trace, config.plant)
    sampled = fr.response(PLANT, fr.linear_form(controller, sampled=True), [frequency_hz])
    continuous = fr.response(PLANT, fr.linear_form(controller, sampled=False), [frequency_hz])
    simulated = fr.sine_fit(trace.t[window], series["body_acc"][window], frequency_hz) / (-1j * 0.001)
    assert abs(simulated / sampled["body_acc"][0] - 1) < 1e-4
    if name == "pid":
        assert abs(simulated / continuous["body_acc"][0] - 1) > 0.01


def test_a_plugin_declares_its_linear_form_and_the_nn_is_refused():
    from controllers.skyhook import Skyhook, SkyhookParams

    class Declared(Skyhook):
        def linear_form(self, sampled):
            return fr.LinearController.static({"body_velocity": -self.params.c_sky}, sampled)

    declared = Declared(SkyhookParams(c_sky=18400.0), 0.001)
    ours = fr.response(PLANT, fr.linear_form(declared), FREQUENCIES)
    builtin = fr.response(PLANT, fr.linear_form(Skyhook(SkyhookParams(c_sky=18400.0), 0.001)), FREQUENCIES)
    np.testing.assert_allclose(ours["body_acc"], builtin["body_acc"])

    class Nonlinear:
        control_period_s = 0.001

    with pytest.raises(fr.NotLinearError, match="no linear state-space form"):
        fr.linear_form(Nonlinear())


def test_the_entry_point_writes_figures_and_csv(tmp_path, capsys):
    out = tmp_path / "freq"
    assert entry.main(["--ctrl", "passive,skyhook,lqr,pd", "--points", "30", "--out", str(out)]) == 0
    assert (out / "transmissibility.png").stat().st_size > 10_000
    assert (out / "bode.png").stat().st_size > 10_000
    rows = list(csv.DictReader((out / "frequency_response.csv").open()))
    assert len(rows) == 4 * 2 * 30
    assert {row["controller"] for row in rows} == {"passive", "skyhook", "lqr", "pd"}
    printed = capsys.readouterr().out
    assert "wheel hop 6.777 Hz" in printed


def test_a_nonlinear_controller_is_one_line(tmp_path, capsys):
    assert entry.main(["--ctrl", "nn", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no linear state-space form" in err
