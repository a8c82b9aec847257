"""The controller interface, the registry and the PID family."""

import collections

import numpy as np
import pytest

import controllers
from controllers.base import Controller
from controllers.pid import PID
from sim.config import load_config
from sim.suite.episode import run_episode
from sim.errors import ConfigError, UserError

PAPER_GAINS = {"kp": 126143.0, "ki": 167433.0, "kd": 283452.0}


def observation(deflection, velocity=0.0):
    return {"suspension_deflection": np.asarray(deflection, dtype=float),
            "suspension_velocity": np.asarray(velocity, dtype=float)}


def test_pid_terms_by_hand():
    pid = controllers.make("pid", 0.001, PAPER_GAINS)
    force = pid(observation(0.01, -0.2))  # e = -0.01, de/dt = +0.2
    p, i, d = -1261.43, 167433.0 * -0.01 * 0.001, 283452.0 * 0.2
    assert pid.components == pytest.approx((p, i, d))
    assert force == pytest.approx(p + i + d)
    force = pid(observation(0.01, 0.0))
    assert pid.components[1] == pytest.approx(2 * i)


@pytest.mark.parametrize("name, gains, expected", [
    ("p", {"kp": 10.0}, -10.0 * 0.5),
    ("pi", {"kp": 10.0, "ki": 4.0}, -10.0 * 0.5 - 4.0 * 0.5 * 0.01),
    ("pd", {"kp": 10.0, "kd": 3.0}, -10.0 * 0.5 - 3.0 * 2.0),
], ids=["P", "PI", "PD"])
def test_presets_are_one_pid_with_gains_left_out(name, gains, expected):
    controller = controllers.make(name, 0.01, gains)
    assert isinstance(controller, PID)
    assert controller(observation(0.5, 2.0)) == pytest.approx(expected)


def test_preset_rejects_a_gain_it_does_not_have():
    with pytest.raises(ConfigError, match=r"controllers.pi.kd: unknown key; allowed: kp, ki, setpoint_m"):
        controllers.make("pi", 0.001, {"kp": 1.0, "ki": 1.0, "kd": 1.0})


@pytest.mark.parametrize("params, message", [
    ({"kp": -1.0, "ki": 0.0, "kd": 0.0}, r"controllers.pid.kp: -1.0 must be >= 0"),
    ({"kp": "big", "ki": 0.0, "kd": 0.0}, r"controllers.pid.kp: 'big' must be a finite number"),
    ({"kp": float("nan"), "ki": 0.0, "kd": 0.0}, r"controllers.pid.kp: nan must be a finite number"),
    ({"kp": 1.0, "ki": 0.0}, r"controllers.pid: .*missing 1 required positional argument: 'kd'"),
], ids=["negative", "string", "nan", "missing"])
def test_bad_gains_are_one_line_errors(params, message):
    with pytest.raises(ConfigError, match=message):
        controllers.make("pid", 0.001, params)


def test_anti_windup_holds_the_integral_while_saturated():
    pid = controllers.make("pid", 0.001, {"kp": 0.0, "ki": 1e6, "kd": 0.0}, force_limit_n=100.0)
    for _ in range(1000):
        force = pid(observation(0.5))
    assert force == -100.0
    assert abs(pid.components[1]) <= 100.0
    # Once the error reverses, the output leaves saturation at once instead of unwinding.
    force = pid(observation(-0.5))
    assert force > -100.0


def test_pid_is_vectorised_over_a_batch():
    deflections, velocities = np.array([0.01, -0.02, 0.0]), np.array([0.1, 0.0, -0.3])
    batch = controllers.make("pid", 0.001, PAPER_GAINS, force_limit_n=20000.0)
    singles = [controllers.make("pid", 0.001, PAPER_GAINS, force_limit_n=20000.0) for _ in deflections]
    for step in range(20):
        scale = np.cos(step / 3)
        forces = batch(observation(deflections * scale, velocities * scale))
        expected = [c(observation(d * scale, v * scale)) for c, d, v in zip(singles, deflections, velocities)]
        np.testing.assert_array_equal(forces, expected)


def test_reset_forgets_the_integral():
    pid = controllers.make("pi", 0.001, {"kp": 1.0, "ki": 1000.0})
    first = [pid(observation(0.1)) for _ in range(5)]
    pid.reset()
    assert [pid(observation(0.1)) for _ in range(5)] == first


def test_passive_is_zero_and_vectorised():
    passive = controllers.make("passive", 0.001)
    assert passive(observation(0.3, 1.0)) == 0.0
    np.testing.assert_array_equal(passive(observation([0.1, 0.2], [0.0, 1.0])), [0.0, 0.0])


def test_unknown_controller_lists_the_choices():
    with pytest.raises(UserError, match=r"unknown controller 'lqg'; choose one of: passive, pid, p, pi, pd"):
        controllers.controller_class("lqg")


def test_a_users_controller_plugs_in_by_registering_one_class():
    @controllers.register("test_skyhook")
    class Skyhook(Controller):
        def __call__(self, observation):
            return -2000.0 * observation["body_velocity"]

    result = run_episode(load_config(overrides=["simulation.duration_s=1.0"]), "test_skyhook", "bump")
    assert result.ok and result.metrics["peak_force_n"] > 0
    assert np.all(np.isfinite(result.trace.F))


def test_registering_another_class_under_a_taken_name_fails():
    with pytest.raises(ValueError, match=r"controller name 'pid' is taken by the built-in controllers\.pid\.PID"):
        controllers.register("pid")(type("Other", (Controller,), {"__call__": lambda self, o: 0.0}))


def test_bad_control_period_is_rejected():
    with pytest.raises(ValueError, match=r"control_period_s must be a finite number > 0, got 0"):
        controllers.make("pid", 0, PAPER_GAINS)


def test_observation_may_be_an_ordered_dict_of_zero_d_arrays():
    obs = collections.OrderedDict(suspension_deflection=np.array(0.01), suspension_velocity=np.array(0.0))
    assert isinstance(controllers.make("p", 0.001, {"kp": 100.0})(obs), float)


# Anti-windup with kp > 0, worked by hand (limit L = 1000 N, kp = 1e5 N/m, ki = 1e5 N/(m s),
# kd = 1e3 N s/m, dt = 0.01 s, e = -(Y1 - Y2)):
#   phase A, 50 steps at e = 0.002 m: P = 200 N, I grows by ki e dt = 2 N a step to 100 N, F = 300 N;
#   phase B, 200 steps at e = 0.02 m: P = 2000 N alone saturates; I + 20 N would push further the
#     way the error pushes, so I is held at 100 N and F = L = 1000 N (without anti-windup I would
#     reach the clamp L = 1000 N after 45 steps);
#   phase C, e = -0.005 m at rate Y1' - Y2' = 0.1 m/s: P = -500 N, D = kd (-0.1) = -100 N,
#     I = 100 - 5 = 95 N, so the first step's F = -505 N: out of saturation and of the error's sign
#     at once (a wound-up I of 1000 N would give F = +395 N, and 80 steps more to change sign).
_WINDUP_GAINS = {"kp": 1e5, "ki": 1e5, "kd": 1e3}
_WINDUP_LIMIT_N, _WINDUP_PERIOD_S = 1000.0, 0.01
_WINDUP_PHASES = [(-0.002, 0.0, 50), (-0.02, 0.0, 200), (0.005, 0.1, 3)]  # (Y1 - Y2, its rate, steps)


def _pid_steps(copies):
    """(forces, integrals) of ``copies`` buses run through the phases by the controller's __call__."""
    pid = controllers.make("pid", _WINDUP_PERIOD_S, _WINDUP_GAINS, force_limit_n=_WINDUP_LIMIT_N)
    forces, integrals = [], []
    for deflection, rate, steps in _WINDUP_PHASES:
        for _ in range(steps):
            shape = () if copies is None else (copies,)
            forces.append(np.asarray(pid(observation(np.full(shape, deflection), np.full(shape, rate)))))
            integrals.append(np.asarray(pid.components[1]))
    return np.array(forces).reshape(len(forces), -1), np.array(integrals).reshape(len(forces), -1)


def _compiled_law_steps(copies):
    from sim.batch import compiled_loop

    gains = np.array([_WINDUP_GAINS["kp"], _WINDUP_GAINS["ki"], _WINDUP_GAINS["kd"], _WINDUP_PERIOD_S, 0.0])
    memory, force = compiled_loop.memory_for((compiled_loop.PID, gains), copies), np.zeros(copies)
    forces, integrals = [], []
    for deflection, rate, steps in _WINDUP_PHASES:
        observed = np.zeros((6, copies))  # rows: sim.suite.layout.OBSERVATIONS
        observed[0], observed[1] = deflection, rate
        for _ in range(steps):
            compiled_loop.law_for(compiled_loop.PID)(compiled_loop.PID, gains, memory, _WINDUP_LIMIT_N, observed, force)
            forces.append(force.copy())
            integrals.append(memory[0].copy())
    return np.array(forces), np.array(integrals)


@pytest.mark.parametrize("run", [lambda: _pid_steps(None), lambda: _pid_steps(16),
                                 lambda: _compiled_law_steps(4)],
                         ids=["one-bus-float-path", "array-path", "compiled-law"])
def test_anti_windup_with_kp_holds_the_integral_and_leaves_saturation_at_once(run):
    forces, integrals = run()
    a, b = 50, 250  # the ends of phases A and B
    np.testing.assert_allclose(integrals[a - 1], 100.0, rtol=1e-9)
    np.testing.assert_allclose(forces[a - 1], 300.0, rtol=1e-9)
    np.testing.assert_allclose(forces[a:b], _WINDUP_LIMIT_N)  # saturated all through phase B ...
    np.testing.assert_allclose(integrals[a:b], 100.0, rtol=1e-9)  # ... with the integral held
    np.testing.assert_allclose(forces[b], -505.0, rtol=1e-9)  # the first step after the reversal
    np.testing.assert_allclose(integrals[b], 95.0, rtol=1e-9)


def _numpy_pid_steps(deflections, rates, limit):
    """The PID of Eq. (1) in numpy, by its own expressions (the controller's array path before the law
    was written once): the reference the one law is held to, bit for bit."""
    kp, ki, kd, period, setpoint = _SHARED_GAINS
    integral, forces, integrals = np.zeros(deflections.shape[1]), [], []
    for deflection, rate in zip(deflections, rates):
        error = setpoint - deflection
        proportional, derivative = kp * error, kd * -rate
        new = integral + ki * error * period
        if limit is not None:
            new = np.minimum(np.maximum(new, -limit), limit)
            unclamped = proportional + new + derivative
            new = np.where((np.abs(unclamped) > limit) & (np.sign(error) == np.sign(unclamped)), integral, new)
        integral = new
        force = proportional + integral + derivative
        forces.append(force if limit is None else np.minimum(np.maximum(force, -limit), limit))
        integrals.append(integral)
    return np.array(forces), np.array(integrals)


_SHARED_GAINS = (1.2e5, 4e6, 3e3, 0.001, 0.001)  # kp, ki, kd, period, setpoint: saturates and winds up


@pytest.mark.parametrize("limit", [2000.0, None], ids=["limited", "unlimited"])
@pytest.mark.parametrize("path", ["float-path", "array-path", "compiled-law"])
def test_the_one_pid_law_is_the_numpy_law_bit_for_bit(path, limit):
    """Every path that runs the PID (floats for a few buses, the numba array path, sim.batch's compiled law)
    against the numpy expressions, on deflections that saturate, exact zeros of e (the sign test) and a NaN."""
    from sim.batch import compiled_loop

    n = 4 if path == "float-path" else 16
    rng = np.random.default_rng(11)
    deflections, rates = rng.normal(0.0, 0.02, (300, n)), rng.normal(0.0, 0.5, (300, n))
    deflections[::7, ::2] = _SHARED_GAINS[4]  # e = 0
    deflections[150, 1] = np.nan
    expected_forces, expected_integrals = _numpy_pid_steps(deflections, rates, limit)
    kp, ki, kd, period, setpoint = _SHARED_GAINS
    if path == "compiled-law":
        gains = np.array(_SHARED_GAINS)
        memory, force, forces, integrals = compiled_loop.memory_for((compiled_loop.PID, gains), n), np.zeros(n), [], []
        for deflection, rate in zip(deflections, rates):
            observed = np.zeros((6, n))  # rows: sim.suite.layout.OBSERVATIONS
            observed[0], observed[1] = deflection, rate
            compiled_loop.law_for(compiled_loop.PID)(compiled_loop.PID, gains, memory, np.nan if limit is None else limit, observed, force)
            forces.append(force.copy())
            integrals.append(memory[0].copy())
    else:
        pid = controllers.make("pid", period, {"kp": kp, "ki": ki, "kd": kd, "setpoint_m": setpoint},
                               force_limit_n=limit)
        forces, integrals = [], []
        for deflection, rate in zip(deflections, rates):
            forces.append(np.asarray(pid(observation(deflection, rate))))
            integrals.append(np.asarray(pid.components[1]))
            p, _, d = pid.components
            np.testing.assert_array_equal(p, kp * (setpoint - deflection))
            np.testing.assert_array_equal(d, kd * -rate)
    np.testing.assert_array_equal(np.array(forces), expected_forces)
    np.testing.assert_array_equal(np.array(integrals), expected_integrals)
    assert np.isnan(expected_forces[150:, 1]).all()  # the NaN stays in its bus's integral ...
    assert np.isfinite(np.delete(expected_forces, 1, axis=1)).all()  # ... and nowhere else
