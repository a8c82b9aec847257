"""The nn controller over many buses: one compiled call per step, each bus the one-bus run bit for bit."""

import dataclasses

import numpy as np
import pytest

from controllers.rtrl_compiled import CompiledRTRLBatch, CompiledRTRLKernel
from sim.batch import batched
from sim.batch.eligibility import can_batch
from sim.config import load_config
from sim.suite.fast_episode import run_fast_episode
from sim.suite.trace import COLUMNS


def _config(duration_s=0.6):
    config = load_config()
    return config.replace(simulation=dataclasses.replace(config.simulation, duration_s=duration_s))


@pytest.mark.parametrize("learn", [True, False], ids=["learning", "frozen"])
@pytest.mark.parametrize("bound", [0.95, None], ids=["bounded", "unbounded"])
def test_the_batch_kernel_steps_each_copy_as_the_single_kernel(learn, bound):
    rng = np.random.default_rng(7)
    n_inputs, n_linear, n_nonlinear, copies = 4, 3, 5, 6
    theta = rng.uniform(-0.3, 0.3, (n_linear + n_nonlinear) * (n_inputs + 1))
    batch = CompiledRTRLBatch(copies, n_inputs, n_linear, n_nonlinear, 0.8, 0.7, theta)
    singles = [CompiledRTRLKernel(n_inputs, n_linear, n_nonlinear, 0.8, 0.7, theta) for _ in range(copies)]
    for _ in range(200):
        u = rng.normal(size=(copies, n_inputs))  # a different signal for each copy
        errors = rng.normal(size=copies)
        y = batch.step(u, errors, learn, 0.05, 0.3, True, 1e-4, bound).copy()
        for c, single in enumerate(singles):
            assert y[c] == single.forward(u[c])
            if learn:
                single.learn(errors[c], 0.05, 0.3, True, 1e-4, bound)
    for c, single in enumerate(singles):
        for name in ("theta", "velocity", "h", "S", "q"):
            np.testing.assert_array_equal(getattr(batch, name)[c], getattr(single, name), err_msg=name)
    assert not np.array_equal(batch.theta[0], batch.theta[1]) or not learn  # each copy learnt its own


def test_the_batch_kernel_refuses_weights_of_the_wrong_size():
    with pytest.raises(ValueError, match="theta has 3 values"):
        CompiledRTRLBatch(2, 4, 3, 5, 0.8, 0.7, np.zeros(3))


def test_nn_runs_in_a_batched_model():
    assert can_batch(_config(), "nn")


@pytest.mark.parametrize("road", ["step", "bump"])
def test_each_copy_of_a_batched_nn_run_is_the_single_run(road):
    """States and forces bit for bit: every copy's network does the one-bus operations in their
    order, on observations that equal the one-bus model's; body_acc, which the batch computes from
    the suspension's force rather than reading the accelerometer, to rounding."""
    config = _config()
    rng = np.random.default_rng(0)
    plants = [dataclasses.replace(config.plant, **{name: getattr(config.plant, name) * rng.uniform(0.8, 1.4)
                                                   for name in ("m1", "m2", "k1", "k2", "c1", "c2")})
              for _ in range(3)]
    results = batched.run_batched_episodes(config, plants, "nn", road, seed=0)
    acc = COLUMNS.index("body_acc")
    forces = []
    for plant, result in zip(plants, results):
        alone = run_fast_episode(config.replace(plant=plant), "nn", road, 0, compiled=False)  # the Python loop
        assert result.ok and alone.ok
        a, b = result.trace.to_array(), alone.trace.to_array()
        np.testing.assert_array_equal(np.delete(a, acc, axis=1), np.delete(b, acc, axis=1))
        assert np.max(np.abs(a[:, acc] - b[:, acc])) <= 1e-12 * np.max(np.abs(b[:, acc]))
        for name, value in alone.metrics.items():
            assert result.metrics[name] == (None if value is None else pytest.approx(value, rel=1e-9, abs=1e-300))
        forces.append(result.trace.F)
    assert not np.array_equal(forces[0], forces[1])  # the plants differ, so do the networks' forces


def test_a_second_batch_size_in_one_episode_is_refused():
    from sim.suite.episode import build_controller

    controller = build_controller(_config(), "nn")
    observation = {name: np.zeros(3) for name in controller.input_names + ("suspension_deflection",)}
    controller(observation)
    with pytest.raises(ValueError, match="2 buses after 3"):
        controller({name: np.zeros(2) for name in observation})
    controller.reset()
    assert np.shape(controller({name: np.zeros(2) for name in observation})) == (2,)
