"""The paper's network (nn) in the compiled batched loop (sim.batch.nn_law, issue 25): every copy's trace,
metrics and learnt networks are the Python batched loop's bit for bit, the quarter bus's and each bus
corner's, and its states and forces are the episode loop's (sim.run's) too."""

import dataclasses

import numpy as np
import pytest

from controllers.nn import NeuralController
from sim.batch import batched, body_copies, compiled_loop, heave_copies
from sim.config import load_config
from sim.suite.episode import build_controller
from sim.suite.fast_episode import run_fast_episode
from sim.suite.layout import OBSERVATIONS
from sim.suite.trace import COLUMNS
from tests.compiled_support import compiled_and_python
from tests.test_batch_physics import _plants
from tests.test_compiled_loop import _same

_STATES = ("theta", "velocity", "h", "S", "q", "y")


def _config(*overrides, duration_s=0.3, vehicle="quarter_bus", nn=None):
    """The config with ``overrides``, and ``nn``'s entries in place of the nn's own."""
    config = load_config(None, [f"run.vehicle={vehicle}", f"simulation.duration_s={duration_s}", *overrides])
    return config.replace(controllers={**config.controllers, "nn": {**config.controllers["nn"], **(nn or {})}})


def _recording(monkeypatch, module) -> list:
    """The nn controllers ``module`` builds, as it builds them."""
    built = []
    real = module.build_controller
    monkeypatch.setattr(module, "build_controller", lambda *args: built.append(real(*args)) or built[-1])
    return built


def _same_networks(compiled, python):
    for name in _STATES:
        np.testing.assert_array_equal(getattr(compiled.batch, name), getattr(python.batch, name), err_msg=name)


_VARIANTS = {  # the paper's network, then its other forms that the compiled law runs
    "default": {},
    "skyhook-teacher-frozen": dict(teacher="skyhook", learn_online=False),
    "plain-unbounded-no-accelerometer": dict(  # no forward pass for the accelerometers then
        update="plain", recurrence_bound=None, weights=None, learning_rate=0.001,
        inputs={"suspension_deflection": 0.01, "wheel_velocity": 0.1, "suspension_velocity": 0.1}),
}


@pytest.mark.parametrize("variant", list(_VARIANTS))
def test_the_quarter_buss_compiled_nn_is_the_python_loops_and_the_episode_loops(variant, monkeypatch):
    config = _config(nn=_VARIANTS[variant])
    assert compiled_loop.needs_accelerations(compiled_loop.law_of(build_controller(config, "nn"))) == (
        variant != "plain-unbounded-no-accelerometer")
    plants = _plants(config.plant, 3)  # each copy its own plant, so its own network
    built = _recording(monkeypatch, heave_copies)
    compiled, python = compiled_and_python(monkeypatch, "quarter_bus", lambda on: batched.run_batched_episodes(
        config, plants, "nn", "bump", 0, compiled=on))
    _same(compiled, python)
    assert [type(c) for c in built] == [NeuralController] * 2
    _same_networks(*built)
    after = [c({name: np.full(3, 0.01) for name in OBSERVATIONS}) for c in built]  # one more step, no reset
    np.testing.assert_array_equal(*after)  # the compiled loop's networks go on as the Python loop's do
    assert not np.array_equal(built[0].batch.theta[0], built[0].batch.theta[1]) or variant != "default"
    assert not np.array_equal(compiled[0].trace.F, compiled[1].trace.F)
    acc = COLUMNS.index("body_acc")  # the batch computes it from the suspension's force, to rounding
    for plant, result in zip(plants, compiled):
        alone = run_fast_episode(config.replace(plant=plant), "nn", "bump", 0, compiled=False).trace.to_array()
        np.testing.assert_array_equal(np.delete(result.trace.to_array(), acc, axis=1), np.delete(alone, acc, axis=1))


@pytest.mark.parametrize("vehicle", ["half_bus", "full_bus"])
def test_each_bus_corners_compiled_nn_is_the_python_loops(vehicle, monkeypatch):
    base = _config(vehicle=vehicle, duration_s=0.35)  # the pothole's kerb at 0.333 s
    rng = np.random.default_rng(3)
    configs = [base.replace(bus=dataclasses.replace(base.bus, mass_kg=base.bus.mass_kg * rng.uniform(0.8, 1.2),
                                                    cg_x_m=rng.uniform(-0.5, 0.5))) for _ in range(2)]
    built = _recording(monkeypatch, body_copies)
    compiled, python = compiled_and_python(monkeypatch, vehicle, lambda on: batched.BatchedEpisodes(
        configs, base, "nn", ["pothole", "step"], [0, 1], vehicle).run_batched(compiled=on))
    _same(compiled, python)
    corners = 2 if vehicle == "half_bus" else 4
    assert built[0].batch.theta.shape[0] == 2 * corners  # a network per corner of every copy
    _same_networks(built[0], built[-1])


def test_the_plan_and_the_reasons_of_the_nns_that_keep_the_python_loop():
    config = _config()
    law, reason = compiled_loop.law_and_reason(build_controller(config, "nn"))
    assert law[0] == compiled_loop.NN and reason == "law nn (4 inputs, 6 + 6 hidden, teacher p, learning on line)"
    assert compiled_loop.needs_accelerations(law)  # body_acceleration is one of its inputs
    law, reason = compiled_loop.law_and_reason(build_controller(_config("controllers.nn.teacher=lqr"), "nn"))
    assert law is None and reason == "nn with teacher lqr: its teacher's tyre estimator is not compiled"
    base = build_controller(config, "nn")
    halved = lambda self, observation: 0.5 * NeuralController.__call__(self, observation)  # noqa: E731
    subclass = type("Halved", (NeuralController,), {"__call__": halved})
    law, reason = compiled_loop.law_and_reason(subclass(base.params, base.control_period_s, base.force_limit_n))
    assert law is None and reason == "Halved: its own __call__, which the compiled loop does not run"
