"""The batched model: each copy gives the single-bus episode, and one copy cannot poison the others."""

import dataclasses

import mujoco
import numpy as np
import pytest

import sim.suite.fast_episode
from sim.batch import batched
from sim.batch.copies import batched_model, build_batched_spec
from sim.config import load_config
from sim.suite.episode import run_episode
from sim.suite.fast_episode import run_fast_episode
from sim.suite.trace import COLUMNS
from tests.compiled_support import column_error

_DURATION_S = 0.6


def _config(path=None, duration_s=_DURATION_S):
    config = load_config(path)
    return config.replace(simulation=dataclasses.replace(config.simulation, duration_s=duration_s))


def _plants(base, count, seed=0):
    rng = np.random.default_rng(seed)
    return [dataclasses.replace(base, **{name: getattr(base, name) * rng.uniform(0.8, 1.4)
                                         for name in ("m1", "m2", "k1", "k2", "c1", "c2")})
            for _ in range(count)]


def _count_runs_alone(monkeypatch) -> list:
    """The m1 of every episode the batch runs again alone (``run_fast_episode``), as they happen."""
    calls = []
    real = sim.suite.fast_episode.run_fast_episode

    def counted(*args, **kwargs):
        calls.append(args[0].plant.m1)
        return real(*args, **kwargs)

    monkeypatch.setattr(sim.suite.fast_episode, "run_fast_episode", counted)
    return calls


def _assert_same_trace(batched, alone):
    """States and forces bit for bit; body_acc, which the batch computes from the suspension's
    force rather than reading the accelerometer, to rounding."""
    a, b = batched.to_array(), alone.to_array()
    acc = COLUMNS.index("body_acc")
    np.testing.assert_array_equal(np.delete(a, acc, axis=1), np.delete(b, acc, axis=1))
    assert np.max(np.abs(a[:, acc] - b[:, acc])) <= 1e-12 * np.max(np.abs(b[:, acc]))


@pytest.mark.parametrize("road", ["step", "bump", "iso"])
@pytest.mark.parametrize("controller", ["passive", "p", "pi", "pd", "pid", "skyhook", "groundhook", "hybrid", "lqr"])
def test_each_copy_gives_the_single_bus_episode(controller, road):
    config = _config()
    plants = _plants(config.plant, 5)
    results = batched.run_batched_episodes(config, plants, controller, road, seed=0)
    for plant, result in zip(plants, results):
        # sim.run's lean loop: run_episode bit for bit (tests/test_fast_episode.py), at a fraction of its cost
        alone = run_fast_episode(config.replace(plant=plant), controller, road, 0, compiled=False)
        assert result.ok and alone.ok
        assert column_error(result.trace, alone.trace) <= 1e-9
        for name, value in alone.metrics.items():
            if value is None:
                assert result.metrics[name] is None
            else:
                assert result.metrics[name] == pytest.approx(value, rel=1e-9, abs=1e-300)


def test_a_large_sparse_batch_matches_too():
    # 80 copies: past MuJoCo's switch to sparse matrices (nv >= 60), unlike the 3-dof single bus.
    config = _config("configs/paper.yaml", duration_s=0.3)
    plants = _plants(config.plant, 80, seed=3)
    results = batched.run_batched_episodes(config, plants, "pid", "step", seed=0)
    for i in (0, 41, 79):
        alone = run_fast_episode(config.replace(plant=plants[i]), "pid", "step", 0, compiled=False)  # run_episode's
        assert column_error(results[i].trace, alone.trace) <= 1e-9


def test_plants_written_into_a_compiled_model_step_as_a_model_compiled_with_them():
    config = _config()
    nominal = [config.plant] * 4
    plants = _plants(config.plant, 4, seed=1)
    batched_model(nominal, 0.001)  # compiled once with other plants
    patched = batched_model(plants, 0.001)
    compiled = build_batched_spec(plants, 0.001).compile()
    for field in ("body_mass", "body_subtreemass", "tendon_stiffness", "tendon_damping", "tendon_lengthspring"):
        np.testing.assert_array_equal(getattr(patched, field), getattr(compiled, field), err_msg=field)
    states = []
    for model in (patched, compiled):
        data = mujoco.MjData(model)
        data.qvel[:] = np.linspace(-0.3, 0.3, model.nv)
        data.ctrl[:] = np.linspace(-500.0, 500.0, model.nu) * 0
        for _ in range(200):
            mujoco.mj_step(model, data)
        states.append(np.concatenate([data.qpos, data.qvel, data.sensordata]))
    np.testing.assert_array_equal(states[0], states[1])


def test_a_model_handed_to_a_worker_is_the_one_it_steps_and_two_sizes_are_kept(monkeypatch):
    import pickle
    import signal

    from sim.batch import copies, execute
    from sim.batch.sweep import expand

    config = _config()
    plants = _plants(config.plant, 4, seed=2)
    mine = copies.batched_model(plants, 0.001)
    handed = pickle.loads(pickle.dumps(mine))  # as a local worker gets it (execute._start_worker's initargs)
    execute._start_worker((handed, 4, 0.001, "RK4"))  # noqa: SLF001 - the pool's initializer
    compiled = []
    real = copies.build_batched_spec
    monkeypatch.setattr(copies, "build_batched_spec", lambda *a, **k: compiled.append(len(a[0])) or real(*a, **k))
    assert copies.batched_model(plants, 0.001) is handed and compiled == []
    three = copies.batched_model(plants[:3], 0.001)  # a chunk one shorter: compiled once, kept beside the other
    assert copies.batched_model(plants, 0.001) is handed and copies.batched_model(plants[:3], 0.001) is three
    assert compiled == [3]
    copies.batched_model(plants[:2], 0.001)  # a third size: the oldest of the two goes
    assert copies.batched_model(plants[:3], 0.001) is three and compiled == [3, 2]
    assert copies.batched_model(plants, 0.001) is not handed and compiled == [3, 2, 4]
    assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN  # the worker leaves Ctrl-C to the main process
    signal.signal(signal.SIGINT, signal.default_int_handler)
    sweep = expand({"duration_s": 0.1, "controllers": ["passive", "pid"], "roads": {"step": {}},
                    "plants": [{"name": "m1", "m1": {"values": [-0.1, 0.0, 0.1]}}]})
    model, size, timestep_s, integrator = execute._shared_model([sweep.runs[:1], sweep.runs[3:]])  # noqa: SLF001
    assert (size, timestep_s, integrator) == (3, 0.001, "RK4") and model.nbody == 1 + 3 * 3
    assert execute._shared_model([sweep.runs[:1]]) is None  # noqa: SLF001 - a run alone needs none


def test_the_copies_share_one_read_only_copy_of_the_time_and_road_columns():
    config = _config(duration_s=0.2)
    results = batched.run_batched_episodes(config, _plants(config.plant, 3), "pid", "step", seed=0)
    alone = run_fast_episode(config, "pid", "step", 0)
    for name in ("t", "W", "W_dot"):
        first = results[0].trace[name]
        assert all(result.trace[name] is first for result in results) and not first.flags.writeable
        np.testing.assert_array_equal(first, alone.trace[name])
    assert results[0].trace.Y1.flags.writeable and not np.shares_memory(results[0].trace.Y1, results[1].trace.Y1)


def test_the_batched_model_has_one_named_copy_per_plant_and_no_drawing_elements():
    config = _config()
    model = build_batched_spec(_plants(config.plant, 3), 0.001).compile()
    assert model.nq == model.nv == 9 and model.nu == 6 and model.ngeom == 0
    assert {model.body(i).name for i in range(1, model.nbody)} == {
        f"bus{i}/{name}" for i in range(3) for name in ("road_plate", "wheel", "bus_body")}
    with pytest.raises(ValueError, match="plants is empty"):
        build_batched_spec([], 0.001)


@pytest.mark.parametrize("m1", [80.0, 1.0], ids=["slow-divergence", "fast-divergence"])
def test_a_diverging_copy_is_failed_alone_and_the_others_are_untouched(m1, monkeypatch):
    # PD with the paper's unlimited force: Kd / m1 far beyond what RK4 at 1 ms can hold.
    config = _config("configs/paper.yaml")
    plants = [config.plant, dataclasses.replace(config.plant, m1=m1), dataclasses.replace(config.plant, m1=3000.0)]
    alone_calls = _count_runs_alone(monkeypatch)
    results = batched.run_batched_episodes(config, plants, "pd", "step", seed=0)
    assert alone_calls == [m1]  # only the diverging copy was run again alone
    diverged = run_episode(config.replace(plant=plants[1]), "pd", "step", 0)
    assert not diverged.ok
    assert (results[1].status, results[1].message) == (diverged.status, diverged.message)
    for i in (0, 2):
        alone = run_episode(config.replace(plant=plants[i]), "pd", "step", 0)
        assert results[i].ok
        _assert_same_trace(results[i].trace, alone.trace)


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled-loop", "python-loop"])
def test_a_model_wide_mujoco_warning_runs_every_live_copy_alone(compiled, monkeypatch):
    # m1 = 1e-4 kg under the paper's unlimited PD: qacc passes 1e10 in the first step, before any
    # state leaves DIVERGED_LIMIT, and MuJoCo warns (and resets the whole model).
    config = _config("configs/paper.yaml", duration_s=0.05)
    plants = [config.plant, dataclasses.replace(config.plant, m1=1e-4), dataclasses.replace(config.plant, m1=3000.0)]
    alone_calls = _count_runs_alone(monkeypatch)
    results = batched.run_batched_episodes(config, plants, "pd", "step", seed=0, compiled=compiled)
    assert alone_calls == [plant.m1 for plant in plants]  # every copy, not only the one that warned
    for plant, result in zip(plants, results):
        alone = run_episode(config.replace(plant=plant), "pd", "step", 0)
        assert (result.status, result.message) == (alone.status, alone.message)
        np.testing.assert_array_equal(result.trace.to_array(), alone.trace.to_array())


def test_a_controller_that_is_not_vectorised_is_refused(monkeypatch):
    from controllers.nn import NeuralController

    monkeypatch.setattr(NeuralController, "vectorised", False)  # every quarter-bus controller is vectorised
    config = _config()
    with pytest.raises(ValueError, match="not vectorised"):
        batched.run_batched_episodes(config, [config.plant], "nn", "step", seed=0)
