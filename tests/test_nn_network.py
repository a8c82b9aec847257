"""The recurrent hybrid network (Eqs. 3-5) and its RTRL kernel against hand computation and autograd."""

import math

import numpy as np
import pytest
import torch

from controllers import recurrent_hybrid as rh
from controllers.rtrl import RTRLKernel
from controllers.rtrl_compiled import CompiledRTRLKernel

ALPHA, BETA = 0.5, 0.25


@pytest.fixture(params=[RTRLKernel, CompiledRTRLKernel], ids=["numpy", "compiled"])
def kernel_class(request):
    """Both kernels: the numpy reference and the compiled one the controller runs."""
    return request.param


def _two_step_network():
    """nI = 1, nH1 = 2 linear, nH2 = 1 tanh, one output; the weights of the hand example."""
    network = rh.RecurrentHybrid(rh.Sizes(1, 2, 1), ALPHA, BETA)
    with torch.no_grad():
        network.WI1.copy_(torch.tensor([[2.0], [-1.0]]))
        network.WI2.copy_(torch.tensor([[1.0]]))
        network.WH1.copy_(torch.tensor([[1.0, 0.5]]))
        network.WH2.copy_(torch.tensor([[2.0]]))
    return network


def _hand_two_steps():
    """Eqs. (3)-(5) by hand for u(1) = 1, u(2) = 0.5 from the rest state."""
    # t = 1: x(0) = 0, y(0) = 0.
    x1 = [2.0 * 1.0, -1.0 * 1.0]
    x2 = math.tanh(1.0 * 1.0)
    y1 = 1.0 * x1[0] + 0.5 * x1[1] + 2.0 * x2  # 1.5 + 2 tanh(1)
    # t = 2: every hidden neuron receives alpha * J y(1) = 0.5 * y1.
    feedback = ALPHA * y1
    x1 = [2.0 * 0.5 + BETA * x1[0] + feedback, -1.0 * 0.5 + BETA * x1[1] + feedback]
    x2 = math.tanh(1.0 * 0.5 + BETA * x2 + feedback)
    y2 = 1.0 * x1[0] + 0.5 * x1[1] + 2.0 * x2
    return y1, y2, x1, x2


def test_torch_network_matches_the_hand_computed_two_steps():
    y1, y2, x1, x2 = _hand_two_steps()
    assert y1 == pytest.approx(1.5 + 2 * math.tanh(1.0), abs=1e-15)
    outputs, (last_x1, last_x2, last_y) = _two_step_network()(torch.tensor([[1.0], [0.5]], dtype=torch.float64))
    np.testing.assert_allclose(outputs[:, 0].detach().numpy(), [y1, y2], rtol=0, atol=1e-14)
    np.testing.assert_allclose(last_x1.detach().numpy(), x1, rtol=0, atol=1e-14)
    np.testing.assert_allclose(last_x2.detach().numpy(), [x2], rtol=0, atol=1e-14)


def test_kernel_matches_the_hand_computed_two_steps(kernel_class):
    y1, y2, x1, x2 = _hand_two_steps()
    kernel = kernel_class(1, 2, 1, ALPHA, BETA, rh.flat_weights(_two_step_network()))
    assert kernel.forward(np.array([1.0])) == pytest.approx(y1, abs=1e-14)
    assert kernel.forward(np.array([0.5])) == pytest.approx(y2, abs=1e-14)
    np.testing.assert_allclose(kernel.h, [*x1, x2], rtol=0, atol=1e-14)


def _random_network(seed, sizes=rh.Sizes(4, 6, 6), alpha=0.8, beta=0.8, scale=0.3, gain=0.95):
    """Random weights; WH scaled so that beta + alpha ||WH||_1 = gain (None: as drawn)."""
    network = rh.RecurrentHybrid(sizes, alpha, beta)
    rh.initialise(network, seed, scale)
    if gain is not None:
        norm = float(network.WH1.detach().abs().sum() + network.WH2.detach().abs().sum())
        with torch.no_grad():
            for name in ("WH1", "WH2"):
                getattr(network, name).mul_((gain - beta) / alpha / norm)
    return network


def _autograd(network):
    return torch.cat([getattr(network, name).grad.reshape(-1) for name in rh.WEIGHT_NAMES]).numpy()


@pytest.mark.parametrize("seed", [0, 1, 2], ids=lambda s: f"seed{s}")
def test_rtrl_gradient_equals_torch_autograd_through_the_whole_history(seed, kernel_class):
    network = _random_network(seed)
    inputs = np.random.default_rng(seed).normal(size=(300, 4))
    kernel = kernel_class(4, 6, 6, 0.8, 0.8, rh.flat_weights(network))
    outputs, _ = network(torch.tensor(inputs))
    for t, u in enumerate(inputs):
        y = kernel.forward(u)
        assert y == pytest.approx(float(outputs[t, 0].detach()), abs=1e-12)
    # The loss of feedback-error learning at the last step, L = -e y with e held fixed.
    error = 0.37
    (-error * outputs[-1, 0]).backward()
    reference = _autograd(network)
    assert np.max(np.abs(reference)) > 1e-3  # a gradient worth comparing
    np.testing.assert_allclose(kernel.gradient(error), reference, rtol=0, atol=1e-12)


@pytest.mark.parametrize("normalised", [False, True], ids=["plain", "normalised"])
def test_one_online_update_is_the_autograd_step(normalised, kernel_class):
    network = _random_network(5)
    inputs = np.random.default_rng(5).normal(size=(50, 4))
    kernel = kernel_class(4, 6, 6, 0.8, 0.8, rh.flat_weights(network))
    for u in inputs:
        kernel.forward(u)
    outputs, _ = network(torch.tensor(inputs))
    error, learning_rate = -0.8, 0.01
    (-error * outputs[-1, 0]).backward()
    gradient = _autograd(network)
    expected_step = -learning_rate * gradient
    if normalised:
        expected_step = expected_step / (1e-8 + gradient @ gradient / error**2)
    before = kernel.theta.copy()
    kernel.learn(error, learning_rate, momentum=0.0, normalised=normalised)
    np.testing.assert_allclose(kernel.theta - before, expected_step, rtol=0, atol=1e-12)


def test_momentum_adds_mu_times_the_last_step(kernel_class):
    kernel = kernel_class(4, 6, 6, 0.8, 0.8, rh.flat_weights(_random_network(3)))
    kernel.forward(np.ones(4))
    first = kernel.theta.copy()
    kernel.learn(0.5, 0.01, momentum=0.0, normalised=False)
    step_one = kernel.theta - first
    kernel.forward(np.ones(4))
    second = kernel.theta.copy()
    kernel.learn(0.5, 0.01, momentum=0.3, normalised=False)
    np.testing.assert_allclose(kernel.theta - second, 0.01 * 0.5 * kernel.q + 0.3 * step_one, rtol=0, atol=1e-15)


def test_recurrence_bound_keeps_the_recurrence_contracting(kernel_class):
    network = _random_network(4, scale=1.0, gain=None)
    kernel = kernel_class(4, 6, 6, 0.8, 0.8, rh.flat_weights(network))
    assert network.recurrence_gain() > 0.95
    kernel.forward(np.ones(4))
    kernel.learn(0.0, 0.0, momentum=0.0, normalised=False, recurrence_bound=0.95)
    rh.set_flat_weights(network, kernel.theta)
    assert network.recurrence_gain() == pytest.approx(0.95, abs=1e-12)


def test_flat_weights_round_trip():
    network = _random_network(7)
    other = rh.RecurrentHybrid(network.sizes, 0.8, 0.8)
    rh.set_flat_weights(other, rh.flat_weights(network))
    for name in rh.WEIGHT_NAMES:
        assert torch.equal(getattr(network, name), getattr(other, name))


@pytest.mark.parametrize("normalised, bound", [(True, 0.95), (False, None)], ids=["normalised", "plain"])
def test_compiled_kernel_follows_the_numpy_kernel_while_learning(normalised, bound):
    rng = np.random.default_rng(11)
    theta = rng.uniform(-0.3, 0.3, 60)
    reference, compiled = RTRLKernel(4, 6, 6, 0.8, 0.8, theta), CompiledRTRLKernel(4, 6, 6, 0.8, 0.8, theta)
    for _ in range(2000):
        u, error = rng.normal(size=4), rng.normal()
        assert compiled.forward(u) == pytest.approx(reference.forward(u), abs=1e-12)
        for kernel in (reference, compiled):
            kernel.learn(error, 1e-3, 0.01, normalised, 1e-6, bound)
    np.testing.assert_allclose(compiled.theta, reference.theta, rtol=0, atol=1e-12)
    np.testing.assert_allclose(compiled.q, reference.q, rtol=0, atol=1e-12)
