"""The semi-active damper (issue 14 item 4): the damper inside the model, the force-to-coefficient map,
the semi-active laws by hand in each quadrant, and that no run ever puts energy in."""

import numpy as np
import pytest

import controllers
from models import quarter_bus as qb
from sim import run as sim_run
from sim.analysis import nonlinear
from sim.config import load_config
from sim.suite.fast_episode import run_fast_bus_episode
from sim.suite.vehicles import compile_bus
from sim.suite.episode import run_episode
from sim.suite.fast_episode import run_fast_episode

PAPER = "configs/paper.yaml"
LAWS = ("sa_skyhook", "sa_groundhook", "sa_hybrid", "sa_skyhook_onoff", "sa_groundhook_onoff", "sa_hybrid_onoff")
DAMPER = qb.SemiActiveDamper(1000.0, 25000.0, 0.01)


def _config(path=PAPER, *overrides):
    return load_config(path, ["simulation.duration_s=1.0", "nonlinear.semi_active=true", *overrides])


def test_off_in_default_paper_and_realistic_on_in_semi_active_yaml():
    for path in (None, PAPER, "configs/realistic.yaml"):
        assert load_config(path).nonlinear.semi_active is False
    assert nonlinear.semi_active_damper(load_config(None).nonlinear) is None
    shipped, realistic = load_config("configs/semi_active.yaml"), load_config("configs/realistic.yaml")
    assert nonlinear.semi_active_damper(shipped.nonlinear) == DAMPER
    # realistic.yaml's plant and sensors, the damper in place of the actuator's lag
    assert shipped.nonlinear == realistic.nonlinear.__class__(**{**realistic.nonlinear.__dict__, "semi_active": True})
    assert shipped.sensors == realistic.sensors and shipped.simulation == realistic.simulation


def test_the_actuator_becomes_a_lagged_damper_of_the_tendon_velocity():
    model = qb.compile_model(load_config(PAPER).plant, 1e-3, semi_active=DAMPER)
    actuator = model.actuator(qb.ACTIVE_FORCE)
    assert model.na == 1 and list(actuator.ctrlrange) == [1000.0, 25000.0] and actuator.dynprm[0] == 0.01
    assert list(actuator.gainprm[:3]) == [0.0, 0.0, -1.0] and model.key("rest").act[0] == 1000.0
    for name, corners in (("half_bus", 2), ("full_bus", 4)):
        bus = compile_bus(_config(PAPER, f"run.vehicle={name}"))
        assert bus.na == corners and np.all(bus.key("rest").act == 1000.0)


def test_the_coefficient_lags_its_command_as_a_first_order_filter():
    import mujoco

    model = qb.compile_model(load_config(PAPER).plant, 1e-3, semi_active=DAMPER)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    data.ctrl[model.actuator(qb.ACTIVE_FORCE).id] = 25000.0
    for _ in range(10):
        mujoco.mj_step(model, data)
    exact = 25000.0 - 24000.0 * np.exp(-10e-3 / 0.01)  # c(t) = c_cmd + (c0 - c_cmd) exp(-t / tau)
    assert data.act[0] == pytest.approx(exact, rel=1e-6)


@pytest.mark.parametrize("force, rate, expected", [
    (-500.0, 0.1, 5000.0),     # inside the range: exactly the requested force
    (-1e6, 0.1, 25000.0),      # beyond c_max: the hardest setting
    (-10.0, 0.1, 1000.0),      # below c_min: the softest
    (500.0, 0.1, 1000.0),      # would push (F v > 0): the nearest dissipative force is the softest
    (500.0, -0.1, 5000.0),
    (500.0, 0.0, 1000.0),      # v = 0: no c gives a force; the valve stays open
    (0.0, 0.0, 1000.0),
])
def test_a_requested_force_becomes_the_nearest_coefficient(force, rate, expected):
    assert DAMPER.coefficient(force, rate) == expected
    assert np.array_equal(DAMPER.coefficient(np.array([force, force]), np.array([rate, rate])), [expected] * 2)


# (Y1', Y1' - Y2') -> requested force, N, worked by hand with the default gains (module text of
# controllers/semi_active.py): c_sky 18 400, c_ground 4 000, c_on 25 000, c_off 1 000 N s/m.
QUADRANTS = ((0.5, 0.2), (0.5, -0.2), (-0.5, 0.2), (-0.5, -0.2))
BY_HAND = {
    "sa_skyhook": (-9200.0, 0.0, 0.0, 9200.0),            # -c_sky Y1' where Y1' v > 0
    "sa_groundhook": (0.0, 2800.0, -2800.0, 0.0),          # +c_ground Y2' where Y2' v < 0 (Y2' = Y1' - v)
    "sa_hybrid": (-9200.0, 2800.0, -2800.0, 9200.0),
    "sa_skyhook_onoff": (-5000.0, 200.0, -200.0, 5000.0),  # -c_on v or -c_off v
    "sa_groundhook_onoff": (-200.0, 5000.0, -5000.0, 200.0),
    "sa_hybrid_onoff": (-5000.0, 200.0, -200.0, 5000.0),   # hard where -c_sky Y1' + c_ground Y2' dissipates
}


@pytest.mark.parametrize("name", LAWS)
def test_each_law_asks_by_hand_in_each_quadrant(name):
    law = controllers.make(name, 1e-3, None)
    for (y1, v), expected in zip(QUADRANTS, BY_HAND[name]):
        force = law({"body_velocity": y1, "wheel_velocity": y1 - v, "suspension_velocity": v})
        assert force == pytest.approx(expected, abs=1e-9)
        assert force * v <= 0.0  # every request dissipates
    assert law({"body_velocity": 0.3, "wheel_velocity": 0.3, "suspension_velocity": 0.0}) == 0.0
    batch = law({"body_velocity": np.array([q[0] for q in QUADRANTS]),
                 "wheel_velocity": np.array([q[0] - q[1] for q in QUADRANTS]),
                 "suspension_velocity": np.array([q[1] for q in QUADRANTS])})
    assert np.allclose(batch, BY_HAND[name], atol=1e-9)


@pytest.mark.parametrize("name", LAWS)
def test_one_bus_s_float_path_is_the_array_path_bit_for_bit(name):
    """One bus's observation (0-d arrays) takes the laws on Python floats; the arrays' np.where gives the same
    doubles, every sign and a zero product included."""
    law = controllers.make(name, 1e-3, None, 5000.0)  # a limit: the clip of both paths too
    y1, y2, v = np.random.RandomState(3).normal(0.0, 0.4, (3, 400))
    y1[:20], y2[20:40], v[40:60] = 0.0, 0.0, 0.0
    batch = law({"body_velocity": y1, "wheel_velocity": y2, "suspension_velocity": v})
    one = [law({"body_velocity": np.array(a), "wheel_velocity": np.array(b), "suspension_velocity": np.array(c)})
           for a, b, c in zip(y1, y2, v)]
    assert all(type(f) is float for f in one)
    assert np.array_equal(np.array(one), batch) and np.signbit(one).tolist() == np.signbit(batch).tolist()


def _check_dissipative(F, rate, damper=DAMPER):
    """Independent of the model's actuator: from the trace's own F and Y1' - Y2'."""
    assert np.all(F * rate <= 0.0)
    moving = np.abs(rate) > 1e-6
    c = -F[moving] / rate[moving]
    assert c.min() >= damper.c_min_n_s_m * (1 - 1e-9) and c.max() <= damper.c_max_n_s_m * (1 + 1e-9)


@pytest.mark.parametrize("name", ["pd", "skyhook", "lqr", "sa_skyhook", "sa_hybrid_onoff"])
def test_no_force_ever_adds_energy_quarter_bus(name):
    """Any law, even one that asks to push (pd, the active skyhook), gets only dissipative forces,
    here with realistic.yaml's plant (lift-off, stops, spring, damper) and its sensor noise."""
    config = _config("configs/realistic.yaml", "actuator.bandwidth_hz=null", "actuator.rate_limit_n_s=null",
                     "simulation.duration_s=2.0")
    result = run_fast_episode(config, name, "step")
    assert result.ok, result.message
    trace = result.trace
    _check_dissipative(trace.F, trace.Y1_dot - trace.Y2_dot)


def test_no_force_ever_adds_energy_full_bus():
    config = _config(PAPER, "run.vehicle=full_bus")
    for name in ("pd", "sa_hybrid"):
        result = run_fast_bus_episode(config, name, "pothole")
        assert result.ok, result.message
        for corner in ("fl", "fr", "rl", "rr"):
            trace = result.trace
            _check_dissipative(trace[f"F_{corner}"], trace[f"Y1_dot_{corner}"] - trace[f"Y2_dot_{corner}"])


def test_the_fast_loop_is_the_dm_control_episode_bit_for_bit():
    config = _config()
    fast, slow = run_fast_episode(config, "sa_skyhook", "bump"), run_episode(config, "sa_skyhook", "bump")
    assert np.array_equal(fast.trace.to_array(), slow.trace.to_array())


def test_the_damper_helps_and_the_laws_differ():
    """The semi-active skyhook lowers the body's Wk RMS acceleration on the bump against the damper
    held soft (passive: c_min), and its on-off form is a different law."""
    config = _config()
    soft, sky, onoff = (run_fast_episode(config, n, "bump") for n in ("passive", "sa_skyhook", "sa_skyhook_onoff"))
    assert sky.metrics["wk_rms_body_acc_m_s2"] < soft.metrics["wk_rms_body_acc_m_s2"]
    assert not np.array_equal(sky.trace.F, onoff.trace.F)


@pytest.mark.parametrize("options, words", [
    (["nonlinear.semi_active_c_min_n_s_m=30000"], "must be <= nonlinear.semi_active_c_max_n_s_m"),
    (["nonlinear.semi_active_c_min_n_s_m=-1"], "must be >= 0"),
    (["nonlinear.semi_active_c_max_n_s_m=-5"], "must be > 0"),
    (["nonlinear.semi_active_response_time_s=0.0005"], "must be >= simulation.control_period_s"),
    (["actuator.bandwidth_hz=10"], "must be null with nonlinear.semi_active on"),
])
def test_bad_damper_is_one_line_and_exit_2(tmp_path, capsys, options, words):
    argv = ["--set", "nonlinear.semi_active=true", "--out", str(tmp_path / "out")]
    for option in options:
        argv += ["--set", option]
    assert sim_run.main(argv) == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 1 and words in lines[0], lines
    assert not (tmp_path / "out").exists()


def test_configured_but_off_is_the_actuator_bit_for_bit():
    on_keys = load_config(PAPER, ["simulation.duration_s=0.5", "nonlinear.semi_active_c_min_n_s_m=3000"])
    plain = load_config(PAPER, ["simulation.duration_s=0.5"])
    assert np.array_equal(run_fast_episode(on_keys, "pd", "step").trace.to_array(),
                          run_fast_episode(plain, "pd", "step").trace.to_array())


@pytest.mark.parametrize("name", ["sa_skyhook", "pd"])
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_the_model_damper_meets_the_independent_reference(name):
    """sim.analysis.nonlinear integrates c' = (c_cmd - c) / tau and F = -c v without MuJoCo."""
    from sim.analysis import nonlinear_validation

    config = load_config(PAPER, ["simulation.duration_s=1.0"])
    case = nonlinear_validation.case(config, "step", name, "semi-active damper")
    assert case.relative_error < 1e-4  # measured 1.2e-5 (sa_skyhook), 1.7e-5 (pd) over 5 s
    # Really tested: the same law through the ideal actuator misses the damper's solution by far more.
    active = run_fast_episode(config, name, "step").trace.deflection
    expected = nonlinear_validation.reference(nonlinear_validation.with_plant(config, "semi-active damper"), "step",
                                              name)
    miss = np.max(np.abs(active - (expected["Y1"] - expected["Y2"])))
    assert miss / case.peak_deflection_m > 100 * case.relative_error


@pytest.mark.parametrize("option", ["nonlinear.semi_active=true", "nonlinear.damper_quadratic=true"])
def test_the_batched_model_and_the_environments_leave_the_new_plants_to_the_single_loop(option):
    """sim.batch mirrors the linear plant only: with either switch it runs the episodes one by one
    (run_fast_episode, which honours the switch), and the Gymnasium environments refuse it."""
    from sim.batch.eligibility import can_batch
    from sim.envs.setup import nonlinear_options

    config = load_config(PAPER, [option])
    assert can_batch(load_config(PAPER), "sa_skyhook") and not can_batch(config, "sa_skyhook")
    assert nonlinear_options(config) == [option.split(".")[1].split("=")[0]]


@pytest.mark.parametrize("config_file, overrides", [("configs/semi_active.yaml", []),
                                                    (None, ["nonlinear.bump_stops=true"])])
def test_the_benchmark_gives_no_linear_value_for_a_nonlinear_plant(config_file, overrides):
    """sim.benchmark's exact stationary column is the linear actuator loop's: not the damper's, nor that
    of a plant with stops (or lift-off, a nonlinear spring or damper)."""
    from sim.benchmark import tables

    config = load_config(config_file, ["simulation.duration_s=2.0", "roads.iso.road_class=D",
                                       "roads.iso.speed_m_s=10", *overrides])
    results = [run_fast_episode(config, "passive", "iso", seed=seed) for seed in (0, 1)]
    cells = tables.stationary_cells(config, "passive", results)
    assert cells[::2] == ["nonlinear plant"] * len(tables.STATIONARY_COLUMNS)
    mean = sum(r.metrics["wk_rms_body_acc_m_s2"] for r in results) / 2
    assert cells[1].startswith(f"{mean:.3f} ± ")


ON_OFF = {  # the switching surface of each on-off law, written independently of the module: "hard" where
    # the ideal active force would dissipate (sign tests on Y1', Y2' = Y1' - v and v)
    "sa_skyhook_onoff": lambda y1, y2, v: np.sign(y1) == np.sign(v),
    "sa_groundhook_onoff": lambda y1, y2, v: np.sign(y2) == -np.sign(v),
    "sa_hybrid_onoff": lambda y1, y2, v: np.sign(-18400.0 * y1 + 4000.0 * y2) == -np.sign(v),
}


@pytest.mark.parametrize("name", ON_OFF)
def test_an_on_off_law_dissipates_and_is_c_on_or_c_off_either_side_of_its_surface(name):
    """10 000 random states: F v <= 0 always (F on the body, v = Y1' - Y2'), F = -c_on v where the ideal law
    dissipates and -c_off v elsewhere; and on a line across the surface the force jumps from one to the other."""
    rng = np.random.default_rng(7)
    y1, v = rng.normal(0, 0.5, 10_000), rng.normal(0, 0.3, 10_000)
    law = controllers.make(name, 1e-3, None)
    force = law({"body_velocity": y1, "wheel_velocity": y1 - v, "suspension_velocity": v})
    assert np.all(force * v <= 0.0)
    hard = ON_OFF[name](y1, y1 - v, v) & (v != 0)
    assert 0.2 < hard.mean() < 0.8  # both sides drawn
    assert np.array_equal(force, np.where(hard, -25000.0 * v, -1000.0 * v))
    # across the surface at v = 0.2 m/s: the body's velocity from just below to just above where it switches
    switch = {"sa_skyhook_onoff": 0.0, "sa_groundhook_onoff": 0.2, "sa_hybrid_onoff": -4000.0 * 0.2 / 14400.0}[name]
    sides = [law({"body_velocity": switch + d, "wheel_velocity": switch + d - 0.2, "suspension_velocity": 0.2})
             for d in (-1e-6, 1e-6)]
    assert sorted(sides) == [-25000.0 * 0.2, -1000.0 * 0.2]
