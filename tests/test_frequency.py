"""sim.analysis.frequency: the linearised MuJoCo loop equals Appendix A; the sampled loop equals the simulator."""

import contextlib
import csv
import io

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
    from models.vehicle import from_plant
    from sim.analysis.reference import poles

    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(PLANT.a)),
                               np.sort_complex(poles(from_plant(CONFIG.plant))), rtol=1e-9)
    resonance = fr.resonances_hz(PLANT)
    assert resonance["body"] == pytest.approx(0.836, abs=1e-3)
    assert resonance["wheel_hop"] == pytest.approx(6.777, abs=1e-3)


@pytest.mark.parametrize("name", ["passive", "p", "pi", "pd", "pid", "skyhook", "groundhook", "hybrid", "lqr"])
def test_continuous_loop_equals_the_python_control_reference(name):
    controller = build_controller(CONFIG, name)
    from sim.analysis.frequency_reference import reference_difference

    assert reference_difference(CONFIG.plant, controller, PLANT, FREQUENCIES) < 1e-8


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


@pytest.fixture(scope="module")
def entry_point_run(tmp_path_factory):
    """One run of the entry point (some 14 s), shared by the tests that read what it writes."""
    out = tmp_path_factory.mktemp("frequency") / "freq"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = entry.main(["--ctrl", "passive,skyhook,lqr,pd", "--points", "30", "--out", str(out)])
    return code, out, printed.getvalue()


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_the_entry_point_writes_figures_and_csv(entry_point_run):
    code, out, printed = entry_point_run
    assert code == 0
    assert (out / "transmissibility.png").stat().st_size > 10_000
    assert (out / "bode.png").stat().st_size > 10_000
    rows = list(csv.DictReader((out / "frequency_response.csv").open()))
    assert len(rows) == 4 * 2 * 30
    assert {row["controller"] for row in rows} == {"passive", "skyhook", "lqr", "pd"}
    assert "wheel hop 6.777 Hz" in printed


def test_a_nonlinear_controller_is_one_line(tmp_path, capsys):
    assert entry.main(["--ctrl", "nn", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no linear state-space form" in err


def _appendix_a_response(f_hz, k_susp, c_susp, c_sky=0.0):
    """The outputs per metre of road W at f, from Appendix A solved by hand (Cramer's rule):
        (m1 s^2 + (c + c_sky) s + k) Y1 - (c s + k) Y2 = 0
        -((c + c_sky) s + k) Y1 + (m2 s^2 + (c + c2) s + k + k2) Y2 = (c2 s + k2) W
    with the suspension's k, c (k1 + Kp and c1 + Kd for a PD: F = -(Kp + Kd s)(Y1 - Y2)) and a
    skyhook F = -c_sky Y1' (+F on the body, -F on the wheel)."""
    p = CONFIG.plant
    s = 2j * np.pi * np.asarray(f_hz)
    a11, a12 = p.m1 * s**2 + (c_susp + c_sky) * s + k_susp, -(c_susp * s + k_susp)
    a21, a22 = -((c_susp + c_sky) * s + k_susp), p.m2 * s**2 + (c_susp + p.c2) * s + k_susp + p.k2
    road = p.c2 * s + p.k2
    det = a11 * a22 - a12 * a21
    y1, y2 = -a12 * road / det, a11 * road / det
    return {"body_acc": s**2 * y1, "suspension_travel": y1 - y2,
            "dynamic_tyre_force": p.k2 * (1 - y2) + p.c2 * s * (1 - y2), "tyre_deflection": y2 - 1}


def _wk_by_hand(f_hz):
    """|Wk| of ISO 2631-1 Annex A, its four sections written out (f1 0.4, f2 100, f3 = f4 12.5 Hz, Q4 0.63,
    f5 2.37, Q5 0.91, f6 3.35 Hz, Q6 0.91)."""
    s = 2j * np.pi * np.asarray(f_hz)
    w1, w2, w3, w4, w5, w6 = (2 * np.pi * f for f in (0.4, 100.0, 12.5, 12.5, 2.37, 3.35))
    high = 1 / (1 + np.sqrt(2) * w1 / s + (w1 / s) ** 2)
    low = 1 / (1 + np.sqrt(2) * s / w2 + (s / w2) ** 2)
    transition = (1 + s / w3) / (1 + s / (0.63 * w4) + (s / w4) ** 2)
    step = (1 + s / (0.91 * w5) + (s / w5) ** 2) / (1 + s / (0.91 * w6) + (s / w6) ** 2) * (w5 / w6) ** 2
    return np.abs(high * low * transition * step)


@pytest.mark.slow  # over ~1.5 s of CPU with its module fixture's run (it alone in the fast tier paid for it)
def test_every_csv_column_is_appendix_a_at_its_frequency(entry_point_run):
    # The entry point's CSV, column by column, against the hand-written transfer functions: passive,
    # PD (Kp, Kd added to k1, c1) and skyhook; continuous loop to the CSV's 8 digits; the sampled loop
    # of the passive bus is the same (no controller samples it), the controllers' within the
    # 1 ms sampling's few per cent below 2 Hz; W' columns are the W columns over omega.
    code, out, _ = entry_point_run
    assert code == 0
    rows = [row for row in csv.DictReader((out / "frequency_response.csv").open()) if row["controller"] != "lqr"]
    grid = np.logspace(-1, 2, 30)  # the entry point's frequencies (--fmin 0.1, --fmax 100); the CSV has 6 digits
    pd_gains, c_sky = CONFIG.controllers["pd"], CONFIG.controllers["skyhook"]["c_sky"]
    p = CONFIG.plant
    laws = {"passive": (p.k1, p.c1, 0.0), "pd": (p.k1 + pd_gains["kp"], p.c1 + pd_gains["kd"], 0.0),
            "skyhook": (p.k1, p.c1, c_sky)}
    checked = 0
    for row in rows:
        f = grid[np.argmin(np.abs(grid - float(row["frequency_hz"])))]
        assert float(row["frequency_hz"]) == pytest.approx(f, rel=1e-5)
        exact = row["loop"] == "continuous" or row["controller"] == "passive"
        if not exact and f > 2.0:
            continue
        expected = _appendix_a_response(f, *laws[row["controller"]])
        magnitude_tol, phase_tol = (2e-7, 1e-3) if exact else (0.05, 3.0)
        for output, unit in fr.OUTPUT_UNITS.items():
            value = expected[output]
            assert float(row[f"{output}_per_m_road ({unit}/m)"]) == pytest.approx(abs(value), rel=magnitude_tol), \
                (row["controller"], row["loop"], f, output)
            phase = float(row[f"{output}_phase_deg"]) - np.degrees(np.angle(value))
            assert abs((phase + 180) % 360 - 180) < phase_tol, (row["controller"], row["loop"], f, output)
            assert float(row[f"{output}_per_m_s_road_rate ({unit}/(m/s))"]) == pytest.approx(
                abs(value) / (2 * np.pi * f), rel=magnitude_tol), (row["controller"], row["loop"], f, output)
        if f <= 31.5:
            assert float(row["wk_gain"]) == pytest.approx(_wk_by_hand(f), rel=0.005)
        checked += 1
    assert checked > 3 * 30 + 20
