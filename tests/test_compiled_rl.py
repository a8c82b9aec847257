"""The PPO policies' compiled law (sim.batch.rl_law): rl and rl_coupled on every vehicle, against the controllers
themselves, the episode loop (sim.run's lean loop in Python) and the Python batched loops.

Not bit for bit: the law sums each neuron's products in index order, torch's BLAS in its own, and the forces
(outside the clip's saturation) differ in the last bits; measured within 4e-15 of the force's peak and 1e-14
of every trace column's (docs/batch.md). Held here to 1e-12 of each column's peak and 1e-12 relative in every
metric; a law with a bias dropped or the frames in another order is off by far more (test_a_broken_law_fails)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from controllers.rl import RLController
from sim.batch import batched, compiled_loop, rl_law
from sim.config import load_config
from sim.suite.episode import build_bus_controller, build_controller
from sim.suite.fast_episode import LOOP_COMPILED, run_fast_episode
from sim.suite.layout import OBSERVATIONS
from tests.compiled_support import assert_close, column_error
from tests.test_batch_physics import _plants

pytest.importorskip("torch", reason="the rl policies are torch networks")

_TOLERANCE = 1e-12
_VEHICLES = ["quarter_bus", "half_bus", "full_bus"]
_SCALES = np.array([0.02, 0.3, 3.0, 0.3, 30.0, 0.5])[:, None]  # m, m/s, m/s^2 of OBSERVATIONS' rows


def _config(vehicle="quarter_bus", duration_s=0.5, *overrides):
    return load_config(None, [f"run.vehicle={vehicle}", f"simulation.duration_s={duration_s}", *overrides])


@pytest.fixture(scope="module")
def stacked(tmp_path_factory):
    """A policy of 3 frames (the shipped ones see 1): rl_default's first layer spread over the frames, each
    frame's columns perturbed, the frames' scales unequal, so that every frame's place counts."""
    import torch

    data = torch.load("controllers/weights/rl_default.pt", weights_only=True)
    state = dict(data["state_dict"])
    generator = torch.Generator().manual_seed(11)
    first = state["0.weight"].double()
    state["0.weight"] = torch.cat([first * (0.5 + 0.3 * k) + 0.05 * torch.randn(first.shape, generator=generator,
                                                                                 dtype=torch.float64)
                                   for k in range(3)], dim=1)
    scales = torch.as_tensor(data["observation_scales"], dtype=torch.float64)
    path = tmp_path_factory.mktemp("rl_stacked") / "stacked.pt"
    torch.save(dict(data, history=3, state_dict=state,
                    observation_scales=torch.cat([scales * (1.0 + 0.5 * k) for k in range(3)]).tolist()), path)
    return f"controllers.rl.weights={path}"


def _forces(python, law, limit, steps=300, copies=5, seed=3):
    """(the controller's forces, the law's) on one sequence of random observations of ``copies`` stations."""
    code, gains = law
    memory = compiled_loop.memory_for(law, copies)
    rng = np.random.default_rng(seed)
    python.reset()
    expected, got, force = [], [], np.empty(copies)
    for _ in range(steps):
        observed = rng.normal(size=(6, copies)) * _SCALES
        expected.append(np.asarray(python(dict(zip(OBSERVATIONS, observed))), dtype=float))
        compiled_loop.law_for(code)(code, gains, memory, np.nan if limit is None else limit, observed, force)
        got.append(force.copy())
    return np.array(expected), np.array(got)


@pytest.mark.parametrize("limit", [1500.0, None], ids=["clipped", "unlimited"])
@pytest.mark.parametrize("policy", ["default", "stacked"])
def test_the_law_gives_the_controllers_own_forces(limit, policy, stacked):
    """Five stations through rl's vectorised call and through the law: the held force, the history (its first
    frame repeated), the scales, the network and both clips."""
    overrides = [f"actuator.force_limit_n={'null' if limit is None else limit}"] + [stacked] * (policy == "stacked")
    python = build_controller(_config("quarter_bus", 0.5, *overrides), "rl")
    assert python.policy.history == (3 if policy == "stacked" else 1)
    if limit is None:  # the default policy never reaches its own clip: its output layer made 20 times larger
        import torch

        with torch.no_grad():
            python.policy.network[-1].weight *= 20.0
    law = compiled_loop.law_of(python)
    assert law[0] == compiled_loop.RL and python.hold > 1
    expected, got = _forces(python, law, limit)
    assert np.all(expected[1:python.hold] == expected[0])  # held over the policy period
    if limit is not None:
        assert (np.abs(expected) == limit).mean() > 0.02  # the controller's clip was reached
    else:  # the policy's own clip to [-1, 1], and forces inside it
        assert 0.02 < (np.abs(expected) == python.policy.force_scale_n).mean() < 0.9
    assert np.abs(got - expected).max() <= _TOLERANCE * np.abs(expected).max()


@pytest.mark.parametrize("broken", ["bias", "history", "entries", "scales"])
def test_a_broken_law_fails(broken, stacked):
    """What the tests rely on to catch a wrong law: a bias dropped, the frames of the history in reverse order
    (the first layer's columns reversed frame by frame: the same products), two observations swapped, a
    scale 1 % off."""
    python = build_controller(_config("quarter_bus", 0.5, stacked), "rl")
    code, gains = compiled_loop.law_of(python)
    gains = gains.copy()
    names, history, layers = (int(gains[k]) for k in (1, 2, 5))
    widths = gains[6:7 + layers].astype(int)
    entries = 6 + layers + 1
    scales = entries + names
    weights = scales + names * history
    if broken == "bias":  # the first layer's bias
        start = weights + widths[0] * widths[1]
        gains[start:start + widths[1]] = 0.0
    elif broken == "history":
        first = gains[weights:weights + widths[0] * widths[1]].reshape(widths[1], history, names)
        gains[weights:weights + widths[0] * widths[1]] = first[:, ::-1].ravel()
    elif broken == "entries":
        gains[entries:entries + 2] = gains[entries:entries + 2][::-1].copy()
    else:
        gains[scales + names] *= 1.01  # the second frame's
    expected, got = _forces(python, (code, gains), None)
    assert np.abs(got - expected).max() > 1e3 * _TOLERANCE * np.abs(expected).max()


@pytest.mark.parametrize("road", ["step", "bump", "iso"])
@pytest.mark.parametrize("controller", ["rl", "rl_coupled"])
@pytest.mark.parametrize("vehicle", _VEHICLES)
def test_the_compiled_episode_gives_the_episode_loops(vehicle, controller, road):
    config = _config(vehicle)
    compiled = run_fast_episode(config, controller, road=road, vehicle=vehicle)
    assert compiled.loop.startswith(LOOP_COMPILED), compiled.loop
    python = run_fast_episode(config, controller, road=road, vehicle=vehicle, compiled=False)
    assert not python.loop.startswith(LOOP_COMPILED)
    assert_close([compiled], [python])


@pytest.mark.parametrize("controller", ["rl", "rl_coupled"])
def test_the_compiled_quarter_bus_loop_gives_the_python_loops(controller, monkeypatch, stacked):
    config = _config("quarter_bus", 0.5, stacked)  # rl_coupled's weights are rl_default's still
    plants = _plants(config.plant, 4)
    ran = []
    real = compiled_loop.run_heave
    monkeypatch.setattr(compiled_loop, "run_heave", lambda *args: ran.append(1) or real(*args))
    compiled = batched.run_batched_episodes(config, plants, controller, "iso", 0, compiled=True)
    assert ran == [1]
    if controller == "rl":  # the Python batched loop runs the vectorised controller; rl_coupled has none
        assert_close(compiled, batched.run_batched_episodes(config, plants, controller, "iso", 0, compiled=False))
    alone = [run_fast_episode(config.replace(plant=plant), controller, road="iso", compiled=False) for plant in plants]
    for a, b in zip(compiled, alone, strict=True):  # other models than the single bus's: 1e-9 (test_batch_physics)
        assert column_error(a.trace, b.trace) <= 1e-9


@pytest.mark.parametrize("controller", ["rl", "rl_coupled"])
@pytest.mark.parametrize("vehicle", ["half_bus", "full_bus"])
def test_the_compiled_bus_loop_gives_the_episode_loops(vehicle, controller, monkeypatch):
    base = _config(vehicle, 0.35)
    configs = [base.replace(bus=dataclasses.replace(base.bus, mass_kg=base.bus.mass_kg * f)) for f in (0.9, 1.1)]
    ran = []
    real = compiled_loop.run_body
    monkeypatch.setattr(compiled_loop, "run_body", lambda *args: ran.append(1) or real(*args))
    compiled = batched.BatchedEpisodes(configs, base, controller, ["iso"] * 2, [0] * 2, vehicle).run_batched(
        compiled=True)
    assert ran == [1]
    alone = [run_fast_episode(config, build_bus_controller(base, controller, vehicle), road="iso", seed=0,
                              vehicle=vehicle, compiled=False) for config in configs]
    assert_close(compiled, alone)


def test_a_changed_controller_keeps_the_python_loop():
    class Scaled(RLController):
        def __call__(self, observation):
            return 0.5 * super().__call__(observation)

    base = build_controller(_config(), "rl")
    law, reason = compiled_loop.law_and_reason(Scaled(base.params, base.control_period_s, base.force_limit_n))
    assert law is None and "its own __call__" in reason
    law, reason = compiled_loop.law_and_reason(base)
    assert law[0] == compiled_loop.RL and reason.startswith("law rl policy")
    coupled = compiled_loop.law_of(build_bus_controller(_config("full_bus"), "rl_coupled", "full_bus"))
    assert coupled[0] == compiled_loop.RL_COUPLED and rl_law.needs_accelerations(coupled[1])


@pytest.mark.parametrize("vehicle", ["quarter_bus", "full_bus"])
def test_a_sweep_prints_the_law_and_takes_the_compiled_loop(vehicle, tmp_path, capsys):
    from sim.batch import __main__ as batch_main
    from sim.batch.eligibility import COMPILED, TAKEN
    from tests.test_batch_plan import BUS_PLANTS, _sweep

    plants = {"plants": BUS_PLANTS} if vehicle != "quarter_bus" else {}
    path = _sweep(tmp_path, ["rl", "rl_coupled"], vehicle=vehicle, road="bump", **plants)
    TAKEN.clear()
    assert batch_main.main([str(path), "--out", str(tmp_path / "out"), "--workers", "1", "--no-plots", "--quiet"]) == 0
    printed = capsys.readouterr().err.splitlines()[1:3]
    shape = "33 x 64 x 64 x 4" if vehicle == "full_bus" else "6 x 64 x 64 x 1"
    assert printed[0].endswith(f": {COMPILED}: law rl policy (rl: 6 x 64 x 64 x 1 tanh MLP, 1 frame, held 10 "
                               "control periods; a network per station)"), printed
    assert printed[1].endswith(f": {COMPILED}: law rl policy (rl_coupled: {shape} tanh MLP, 1 frame, held 10 "
                               f"control periods; a network per {'copy' if vehicle == 'full_bus' else 'station'})"), \
        printed
    assert dict(TAKEN) == {("rl", COMPILED): 3, ("rl_coupled", COMPILED): 3}
