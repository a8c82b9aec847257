"""The batched episode's one door (sim.batch.batched) on every vehicle: a copy the batch cannot give is
run again alone, that copy only, and its result is the run alone's; the others keep the batch's."""

import dataclasses

import numpy as np
import pytest

import sim.suite.fast_episode
from sim.batch import body_copies
from sim.batch.batched import BatchedEpisodes
from sim.batch.eligibility import ALONE, BATCHED, COMPILED, TAKEN, Fallback
from sim.config import load_config


def _copies(vehicle):
    """(design, three copies' configs, roads, seeds): on the quarter bus the paper's unlimited PD with
    m1 = 80 kg in copy 1, which diverges under RK4 at 1 ms; on the bus three perturbed buses."""
    if vehicle == "quarter_bus":
        design = load_config("configs/paper.yaml", ["simulation.duration_s=0.3"])
        configs = [design.replace(plant=dataclasses.replace(design.plant, m1=m1)) for m1 in (design.plant.m1, 80.0,
                                                                                            3000.0)]
        return design, configs, ["step"] * 3, [0] * 3
    design = load_config(None, [f"run.vehicle={vehicle}", "simulation.duration_s=0.3"])
    configs = [design] + [design.replace(bus=dataclasses.replace(design.bus, mass_kg=design.bus.mass_kg * m, cg_x_m=x))
                          for m, x in ((1.2, -0.4), (0.9, 0.3))]
    return design, configs, ["pothole", "step", "pothole"], [0] * 3


def _fail_copy_one_on_the_bus(monkeypatch, configs):
    """The bus's copy 1 fails after the loop (as a non-finite trace would): its figures say failed."""
    real = body_copies.attach_bus_metrics

    def attach(result, config, *args):
        real(result, config, *args)
        if config is configs[1]:
            result.status, result.message = "failed", "failed for the test"

    monkeypatch.setattr(body_copies, "attach_bus_metrics", attach)


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled-loop", "python-loop"])
@pytest.mark.parametrize("vehicle", ["quarter_bus", "half_bus", "full_bus"])
def test_a_copy_the_batch_cannot_give_is_run_alone_and_only_that_copy(vehicle, compiled, monkeypatch):
    design, configs, roads, seeds = _copies(vehicle)
    controller = "pd" if vehicle == "quarter_bus" else "pid"
    clean = None if vehicle == "quarter_bus" else BatchedEpisodes(configs, design, controller, roads, seeds,
                                                                  vehicle).run_batched(compiled)
    if vehicle != "quarter_bus":
        _fail_copy_one_on_the_bus(monkeypatch, configs)
    alone_calls = []
    for name in ("run_fast_episode", "run_fast_bus_episode"):
        real = getattr(sim.suite.fast_episode, name)
        monkeypatch.setattr(sim.suite.fast_episode, name,
                            lambda *args, _real=real, **kwargs: alone_calls.append(args[0]) or _real(*args, **kwargs))
    TAKEN.clear()
    episodes = BatchedEpisodes(configs, design, controller, roads, seeds, vehicle)
    results = episodes.run_batched(compiled)
    assert alone_calls == [configs[1]] and not episodes.fell_back  # copy 1 alone, the batch kept
    loop = COMPILED if compiled else BATCHED
    assert TAKEN == {(controller, loop): 2, (controller, ALONE): 1}
    alone = episodes.run_alone(1)
    assert (results[1].status, results[1].message) == (alone.status, alone.message)
    np.testing.assert_array_equal(results[1].trace.to_array(), alone.trace.to_array())
    if vehicle == "quarter_bus":
        assert not alone.ok and results[0].ok and results[2].ok  # the diverged copy is failed in its own words
    else:  # the bus's other copies are the batch's, unchanged by copy 1's failure
        assert results[1].ok  # the run alone's verdict, not the batch's
        for i in (0, 2):
            np.testing.assert_array_equal(results[i].trace.to_array(), clean[i].trace.to_array())
            assert results[i].metrics.keys() == clean[i].metrics.keys()
            for key, value in clean[i].metrics.items():
                got = results[i].metrics[key]
                assert got == value or (value != value and got != got), key  # NaN = NaN


def test_a_batch_that_cannot_be_one_is_refused_with_its_reason():
    design, configs, _, _ = _copies("quarter_bus")
    with pytest.raises(ValueError, match="share one road and seed"):
        BatchedEpisodes(configs, design, "pd", ["step", "bump", "step"], [0] * 3, "quarter_bus")
    longer = design.replace(simulation=dataclasses.replace(design.simulation, duration_s=0.4))
    with pytest.raises(ValueError, match="must share timestep, control period, duration"):
        BatchedEpisodes([design, longer], design, "pd", ["step"] * 2, [0] * 2, "quarter_bus")
    bus, bus_configs, roads, seeds = _copies("full_bus")
    with pytest.raises(ValueError, match="cannot run batched: full_mpc: a whole-vehicle controller, not linear"):
        BatchedEpisodes(bus_configs, bus, "full_mpc", roads, seeds, "full_bus")


@pytest.mark.parametrize("vehicle", ["quarter_bus", "full_bus"])
def test_a_fallback_of_the_whole_batch_runs_every_copy_alone(vehicle):
    design, configs, roads, seeds = _copies(vehicle)
    controller = "pd" if vehicle == "quarter_bus" else "pid"
    episodes = BatchedEpisodes(configs, design, controller, roads, seeds, vehicle)
    episodes.run_batched = lambda compiled=True: (_ for _ in ()).throw(Fallback())  # as a MuJoCo warning raises it
    results = episodes.run()
    assert episodes.fell_back
    for i, result in enumerate(results):
        alone = episodes.run_alone(i)
        assert (result.status, result.message) == (alone.status, alone.message)
        np.testing.assert_array_equal(result.trace.to_array(), alone.trace.to_array())


def _free_joint_model():
    """A model with nq 7 != nv 6 (a free joint), which no project model has."""
    import mujoco

    return mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body><freejoint/><geom size=".1" mass="1"/></body></worldbody></mujoco>')


def test_the_dofs_reason_names_a_ball_or_free_joint():
    from types import SimpleNamespace

    from sim.batch.eligibility import dofs_reason

    assert dofs_reason(SimpleNamespace(nq=4, nv=4)) is None
    assert dofs_reason(_free_joint_model()) == ("nq 7 != nv 6 (a ball or free joint): the batched loops read qvel "
                                                "at qpos's addresses")


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled-loop", "python-loop"])
@pytest.mark.parametrize("vehicle", ["quarter_bus", "full_bus"])
def test_a_model_with_nq_not_nv_sends_every_copy_alone_with_its_reason(vehicle, compiled, monkeypatch):
    """Both batched loops, compiled and Python, read qvel at qpos's addresses: a Fallback saying so, then
    the runs alone (the episode loop) give every result."""
    from sim.batch import heave_copies

    design, configs, roads, seeds = _copies(vehicle)
    controller = "pd" if vehicle == "quarter_bus" else "pid"
    episodes = BatchedEpisodes(configs[::2], design, controller, roads[::2], seeds[::2], vehicle)
    if vehicle == "quarter_bus":
        monkeypatch.setattr(heave_copies, "batched_model", lambda *args, **kwargs: _free_joint_model())
    else:
        episodes.copies.model = _free_joint_model()
    with pytest.raises(Fallback, match=r"^nq 7 != nv 6 \(a ball or free joint\)"):
        episodes.run_batched(compiled)
    results = episodes.run(compiled)
    assert episodes.fell_back and len(results) == 2
    for i, result in enumerate(results):
        np.testing.assert_array_equal(result.trace.to_array(), episodes.run_alone(i).trace.to_array())


def test_the_learnt_networks_are_this_runs_and_none_for_a_copy_run_alone():
    """nn_coupled's networks after a compiled batched run; None in the place of a copy run alone (the batch's
    frozen network is not its result of record), and None after a Fallback (not the last run's list)."""
    design = load_config(None, ["simulation.duration_s=0.3"])
    configs = [design.replace(plant=dataclasses.replace(design.plant, m1=design.plant.m1 * f)) for f in (0.85, 1.15)]
    episodes = BatchedEpisodes(configs, design, "nn_coupled", ["bump"] * 2, [0] * 2)
    assert all(r.ok for r in episodes.run()) and not episodes.fell_back
    assert len(episodes.learnt_networks) == 2 and all(n is not None for n in episodes.learnt_networks)
    real = episodes._run_copies

    def copy_one_alone(compiled):
        results, loop, wall_each = real(compiled)
        results[1] = None  # as a diverged copy: run again alone
        return results, loop, wall_each

    episodes._run_copies = copy_one_alone
    episodes.run()
    assert episodes.learnt_networks[0] is not None and episodes.learnt_networks[1] is None
    del episodes._run_copies
    results = episodes.run(compiled=False)  # nn_coupled is not the Python batched loop's: a Fallback
    assert episodes.fell_back and all(r.ok for r in results)
    assert episodes.learnt_networks is None
