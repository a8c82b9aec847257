"""Skyhook, groundhook, hybrid and LQR: hand examples, the LQR gain against python-control, the estimator."""

import collections

import control
import numpy as np
import pytest
from scipy import linalg

import controllers
from controllers.lqr import LQRParams, cost_matrices, design_model, lqr_gain
from sim.config import load_config
from sim.errors import ConfigError
from sim.suite.fast_episode import run_fast_episode

PERIOD = 0.001


def observation(**values):
    names = ("suspension_deflection", "suspension_velocity", "body_acceleration", "body_velocity",
             "wheel_acceleration", "wheel_velocity")
    return collections.OrderedDict((n, np.asarray(values.get(n, 0.0), dtype=float)) for n in names)


@pytest.mark.parametrize("name, expected", [
    ("skyhook", -18400.0 * 0.2),          # F = -c_sky Y1': pushes the rising body down
    ("groundhook", 4000.0 * 0.5),         # F = +c_ground Y2': its reaction -F pushes the rising wheel down
    ("hybrid", -18400.0 * 0.2 + 4000.0 * 0.5),
])
def test_force_sign_and_magnitude_by_hand(name, expected):
    ctrl = controllers.make(name, PERIOD, load_config().controllers[name])
    assert ctrl(observation(body_velocity=0.2, wheel_velocity=0.5)) == pytest.approx(expected)


def test_skyhook_force_is_clipped_and_vectorised():
    ctrl = controllers.make("skyhook", PERIOD, {"c_sky": 10000.0}, force_limit_n=2000.0)
    assert ctrl(observation(body_velocity=-1.0)) == 2000.0
    np.testing.assert_array_equal(ctrl(observation(body_velocity=np.array([-1.0, 0.1, 0.5]))),
                                  [2000.0, -1000.0, -2000.0])


@pytest.mark.parametrize("name, key", [("skyhook", "c_sky"), ("groundhook", "c_ground"), ("hybrid", "c_ground")])
def test_negative_damping_is_a_one_line_config_error(name, key):
    with pytest.raises(ConfigError, match=rf"controllers.{name}.{key}: -1.0 must be >= 0"):
        controllers.make(name, PERIOD, {key: -1.0})


@pytest.mark.parametrize("refs", [{}, {"tyre_ref_m": 0.002}, {"acc_ref_m_s2": 0.3, "force_ref_n": 2000.0}],
                         ids=["default", "tyre", "comfort"])
def test_lqr_gain_matches_python_control(refs):
    params = LQRParams(**refs)
    a, b, *_ = design_model(params)
    q, r, n = cost_matrices(params)
    reference, _, _ = control.lqr(a, b.reshape(4, 1), q, r, n)
    np.testing.assert_allclose(lqr_gain(params), np.ravel(reference), rtol=1e-8)


def test_lqr_cost_is_the_documented_one():
    p = LQRParams()
    a, b, _, c, d = design_model(p)
    q, r, n = cost_matrices(p)
    x, f = np.array([0.01, 0.2, -0.003, 0.5]), 1234.0
    acc = c @ x + d * f
    direct = acc**2 / p.acc_ref_m_s2**2 + x[0] ** 2 / p.travel_ref_m**2 + x[2] ** 2 / p.tyre_ref_m**2 \
        + f**2 / p.force_ref_n**2
    assert x @ q @ x + 2 * x @ n.ravel() * f + r[0, 0] * f * f == pytest.approx(direct, rel=1e-12)
    assert acc == pytest.approx((-p.k1 * x[0] - p.c1 * (x[1] - x[3]) + f) / p.m1)


def test_sampled_lqr_loop_has_the_continuous_poles_at_1_khz():
    p = LQRParams()
    a, b, *_ = design_model(p)
    gain = lqr_gain(p)
    continuous = np.linalg.eigvals(a - np.outer(b, gain))
    assert np.all(continuous.real < 0)
    block = linalg.expm(np.block([[a, b.reshape(4, 1)], [np.zeros((1, 5))]]) * PERIOD)
    phi, gamma = block[:4, :4], block[:4, 4]
    sampled = np.log(np.linalg.eigvals(phi - np.outer(gamma, gain)).astype(complex)) / PERIOD
    key = lambda z: (round(z.real, 3), z.imag)  # noqa: E731
    np.testing.assert_allclose(sorted(sampled, key=key), sorted(continuous, key=key), rtol=3e-3)


def test_lqr_parameters_are_checked():
    with pytest.raises(ConfigError, match=r"controllers.lqr.tyre_ref_m: 0.0 must be > 0"):
        controllers.make("lqr", PERIOD, {"tyre_ref_m": 0.0})
    with pytest.raises(ConfigError, match=r"controllers.lqr.q: unknown key; allowed: acc_ref_m_s2"):
        controllers.make("lqr", PERIOD, {"q": 1.0})


class _Recording:
    """Wraps the LQR controller and keeps its tyre-deflection estimate of every call."""

    def __init__(self, inner):
        self.inner, self.name, self.estimates = inner, "lqr", []

    def reset(self):
        self.inner.reset()
        self.estimates.clear()

    def __call__(self, obs):
        force = self.inner(obs)
        self.estimates.append(float(self.inner.tyre_deflection_estimate))
        return force


@pytest.mark.parametrize("config_path", [None, "configs/realistic.yaml"], ids=["ideal", "realistic"])
def test_tyre_deflection_estimate_follows_the_true_one_on_an_iso_road(config_path):
    config = load_config(config_path, ["simulation.duration_s=4", "roads.iso.road_class=D"])
    ctrl = _Recording(controllers.make("lqr", config.simulation.control_period_s, config.controllers["lqr"],
                                       config.actuator.force_limit_n))
    result = run_fast_episode(config, ctrl, "iso", 0)
    assert result.ok, result.message
    true = result.trace.Y2 - result.trace.W
    error = np.array(ctrl.estimates) - true
    settled = slice(len(true) // 10, None)
    tolerance = 0.02 if config_path is None else 0.10  # sensor noise in the realistic config
    assert np.sqrt(np.mean(error[settled] ** 2)) < tolerance * np.sqrt(np.mean(true[settled] ** 2))


@pytest.mark.parametrize("name", ["skyhook", "groundhook", "hybrid", "lqr"])
def test_a_batch_of_buses_gives_each_bus_its_own_force(name):
    rng = np.random.RandomState(0)
    batch = {n: rng.normal(size=5) for n in observation()}
    together = controllers.make(name, PERIOD, load_config().controllers[name], 20000.0)
    alone = controllers.make(name, PERIOD, load_config().controllers[name], 20000.0)
    assert type(together).vectorised
    forces = [together(observation(**batch)) for _ in range(3)]
    for i in range(5):
        alone.reset()
        for step in range(3):
            assert alone(observation(**{n: v[i] for n, v in batch.items()})) == pytest.approx(forces[step][i])
