"""The linear state-space law of the compiled loops (sim.batch.linear_law): lqr, hinf and h2 by their
matrices, against the controllers themselves and against the Python batched loop and the lean loop.

Not bit for bit (the law sums its products in another order than the numpy code): within 1e-12 of
each trace column's peak and 1e-12 relative in every metric, by these tests."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from controllers.lqr import LQR
from sim.batch import batched, compiled_loop, linear_law
from sim.batch.copies import batched_model
from sim.batch.heave_copies import BatchedBuses
from sim.batch.eligibility import Fallback
from sim.config import load_config
from sim.suite.episode import build_bus_controller, build_controller
from sim.suite.fast_episode import run_fast_bus_episode, run_fast_episode
from sim.suite.layout import OBSERVATIONS, body_observation_names
from sim.suite.tasks import load_task
from tests.compiled_support import assert_close, column_error
from tests.test_batch_physics import _plants

_LINEAR = ["lqr", "hinf", "h2"]
_TOLERANCE = 1e-12


def _quarter_config(path=None, duration_s=0.6):
    config = load_config(path)
    return config.replace(simulation=dataclasses.replace(config.simulation, duration_s=duration_s))


@pytest.mark.parametrize("limit", [150.0, None], ids=["clipped", "unlimited"])
@pytest.mark.parametrize("controller", [*_LINEAR, "preview_lqr"])  # preview_lqr: tests/test_compiled_preview_lqr.py
def test_the_law_gives_the_controllers_own_forces(controller, limit):
    """Observation sequences of 5 copies through the controller's __call__ and through the compiled law;
    the clipped case saturates, so the law's last force is the clipped one, as the controllers keep it."""
    config = load_config(None, [f"actuator.force_limit_n={'null' if limit is None else limit}"])
    python = build_controller(config, controller)
    code, gains = compiled_loop.law_of(python)
    assert code == compiled_loop.LINEAR
    memory = compiled_loop.memory_for((code, gains), 5)
    rng = np.random.default_rng(3)
    scales = np.array([0.02, 0.3, 3.0, 0.3, 30.0, 0.5])[:, None]  # m, m/s, m/s^2 of OBSERVATIONS' rows
    python.reset()
    expected, got, force = [], [], np.empty(5)
    for _ in range(300):
        observed = rng.normal(size=(6, 5)) * scales
        expected.append(np.asarray(python(dict(zip(OBSERVATIONS, observed))), dtype=float))
        compiled_loop.law_for(code)(code, gains, memory, np.nan if limit is None else limit, observed, force)
        got.append(force.copy())
    expected, got = np.array(expected), np.array(got)
    if limit is not None:
        assert (np.abs(expected) == limit).mean() > 0.02  # the clip was reached, often
    assert np.abs(got - expected).max() <= _TOLERANCE * np.abs(expected).max()


def test_what_is_not_linear_keeps_its_python_law():
    config = load_config()
    for name in ("sa_skyhook", "sa_hybrid_onoff"):  # compiled as their own laws (tests/test_compiled_semi_active.py)
        assert compiled_loop.law_of(build_controller(config, name))[0] == compiled_loop.SEMI_ACTIVE, name

    class Estimated(LQR):  # a subclass with its own estimator is not lqr's matrices
        def state_estimate(self, observation):
            return super().state_estimate(observation)

    base = build_controller(config, "lqr")
    assert compiled_loop.law_of(Estimated(base.params, base.control_period_s, base.force_limit_n)) is None


def test_the_accelerometer_is_qacc_plus_gravity_bit_for_bit():
    """What the compiled quarter bus relies on to read the accelerometers without the sensor pass."""
    config = _quarter_config(duration_s=0.2)
    env = load_task("iso", {"config": config, "random": 0})
    batch = BatchedBuses(batched_model(_plants(config.plant, 4), 0.001), env.task.road)
    batch.reset()
    rng = np.random.default_rng(0)
    g = batch.gravity
    for _ in range(100):
        batch.ctrl[batch.force_actuator] = rng.normal(0.0, 3000.0, batch.n)
        batch.drive_road()
        mujoco.mj_step(batch.model, batch.data)
        batch._forward_done = False
        for name, dof in (("body_acceleration", batch.body_dof), ("wheel_acceleration", batch.wheel_dof)):
            np.testing.assert_array_equal(batch.observe(name), (batch.data.qacc[dof] + g) - g)


@pytest.mark.parametrize("path", [None, "configs/paper.yaml"], ids=["limited-force", "paper-unlimited"])
@pytest.mark.parametrize("road", ["step", "bump", "iso"])
@pytest.mark.parametrize("controller", _LINEAR)
def test_the_compiled_quarter_bus_loop_gives_the_python_loops_results(controller, road, path, monkeypatch):
    config = _quarter_config(path)
    plants = _plants(config.plant, 5)
    ran = []
    real = compiled_loop.run_heave
    monkeypatch.setattr(compiled_loop, "run_heave", lambda *args: ran.append(1) or real(*args))
    compiled = batched.run_batched_episodes(config, plants, controller, road, 0, compiled=True)
    assert ran == [1]  # the compiled loop ran, not the Python one
    python = batched.run_batched_episodes(config, plants, controller, road, 0, compiled=False)
    assert_close(compiled, python)


@pytest.mark.parametrize("controller", _LINEAR)
def test_each_compiled_quarter_bus_copy_gives_the_episode_loop(controller):
    """Against ``sim.run``'s episode: the batched copies are other models than the single bus's, so to
    1e-9 here as for every batched controller (tests/test_batch_physics.py)."""
    config = _quarter_config(duration_s=0.5)
    plants = _plants(config.plant, 3)
    _each_copy_is_the_episode(config, plants, controller, "bump",
                              batched.run_batched_episodes(config, plants, controller, "bump", 0))


def _bus_configs(vehicle, count=3, duration_s=0.35):
    base = load_config(None, [f"run.vehicle={vehicle}", f"simulation.duration_s={duration_s}"])
    rng = np.random.default_rng(7)
    configs = []
    for _ in range(count):
        fields = dict(mass_kg=base.bus.mass_kg * rng.uniform(0.8, 1.2), cg_x_m=rng.uniform(-0.5, 0.5))
        if vehicle == "full_bus":
            fields["cg_y_m"] = rng.uniform(-0.2, 0.2)
        configs.append(base.replace(bus=dataclasses.replace(base.bus, **fields)))
    return base, configs


@pytest.mark.parametrize("road", ["pothole", "iso"])
@pytest.mark.parametrize("vehicle", ["full_bus", "half_bus"])
@pytest.mark.parametrize("controller", _LINEAR)
def test_the_compiled_bus_loop_gives_the_python_loops_and_the_episode_loops_results(controller, vehicle, road,
                                                                                     monkeypatch):
    """On the bus the Python batched loop is the episode loop bit for bit (tests/test_bus_batched.py);
    the compiled one is held to both."""
    base, configs = _bus_configs(vehicle)
    ran = []
    real = compiled_loop.run_body
    monkeypatch.setattr(compiled_loop, "run_body", lambda *args: ran.append(1) or real(*args))
    episodes = lambda: batched.BatchedEpisodes(configs, base, controller, [road] * 3, [0] * 3, vehicle)  # noqa: E731
    compiled = episodes().run_batched(compiled=True)
    assert ran == [1]
    assert_close(compiled, episodes().run_batched(compiled=False))
    if road == "pothole":
        alone = [run_fast_bus_episode(config, build_bus_controller(base, controller, vehicle), road, 0, vehicle)
                 for config in configs]
        assert_close(compiled, alone)


def test_the_packed_matrices_read_back():
    a, b, c, d, start = (np.arange(4.0).reshape(2, 2), np.ones((2, 7)), np.array([5.0, 6.0]), np.zeros(7),
                         np.zeros((2, 7)))
    packed = linear_law.pack((a, b, c, d, start))
    assert packed[0] == 2 and linear_law.memory_width(packed) == 6 and len(packed) == 2 + 4 + 14 + 2 + 7 + 14
    assert linear_law.needs_accelerations(packed)
    b[:, [2, 4]] = 0.0
    assert not linear_law.needs_accelerations(linear_law.pack((a, b, c, d, start)))


_ONE_STATION = ["modal_skyhook", "roll_skyhook", "full_lqr"]


@pytest.mark.parametrize("limit", [150.0, None], ids=["clipped", "unlimited"])
@pytest.mark.parametrize("controller", _ONE_STATION)
def test_the_law_gives_a_whole_vehicle_controllers_own_forces_on_one_station(controller, limit):
    """The quarter bus's whole-vehicle controllers (``controllers.one_station``), one copy: full_lqr's
    estimator uses its own last force, clipped; the modal skyhooks are bit for bit."""
    config = load_config(None, [f"actuator.force_limit_n={'null' if limit is None else limit}"])
    python = build_controller(config, controller)
    code, gains = compiled_loop.law_of(python)
    memory = compiled_loop.memory_for((code, gains), 1)
    rng = np.random.default_rng(5)
    scales = np.array([0.02, 0.3, 3.0, 0.05, 30.0, 0.5])[:, None]
    python.reset()
    expected, got, force = [], [], np.empty(1)
    for _ in range(300):
        observed = rng.normal(size=(6, 1)) * scales
        expected.append(python(dict(zip(OBSERVATIONS, observed))))
        compiled_loop.law_for(code)(code, gains, memory, np.nan if limit is None else limit, observed, force)
        got.append(force[0])
    expected, got = np.array(expected), np.array(got)
    if limit is not None:
        assert (np.abs(expected) == limit).mean() > 0.02
    if controller == "full_lqr":
        assert np.abs(got - expected).max() <= _TOLERANCE * np.abs(expected).max()
    else:
        np.testing.assert_array_equal(got, expected)


@pytest.mark.parametrize("road", ["bump", "iso"])
@pytest.mark.parametrize("controller", _ONE_STATION)
def test_the_whole_vehicle_controllers_run_compiled_on_the_quarter_bus_as_in_the_episode_loop(controller, road):
    """Batched only in the compiled loop (the Python batched loop does not take them): each copy against
    ``sim.run``'s episode, to 1e-9 as every batched copy (other models than the single bus's)."""
    config = _quarter_config(duration_s=0.5)
    plants = _plants(config.plant, 3)
    _each_copy_is_the_episode(config, plants, controller, road,
                              batched.run_batched_episodes(config, plants, controller, road, 0))
    with pytest.raises(Fallback, match="only in the compiled loop"):  # compiled=False: no law
        batched.run_batched_episodes(config, plants, controller, road, 0, compiled=False)


def test_the_compiled_modal_skyhook_on_one_station_is_the_compiled_skyhook_bit_for_bit():
    config = _quarter_config(duration_s=0.5)
    config = config.replace(controllers={**config.controllers, "skyhook": {"c_sky": 17000.0},
                                         "modal_skyhook": {"c_corner": 17000.0}})
    plants = _plants(config.plant, 4)
    modal = batched.run_batched_episodes(config, plants, "modal_skyhook", "iso", 0)
    skyhook = batched.run_batched_episodes(config, plants, "skyhook", "iso", 0)
    for a, b in zip(modal, skyhook, strict=True):
        np.testing.assert_array_equal(a.trace.to_array(), b.trace.to_array())
        assert a.metrics == b.metrics


def test_copies_with_other_laws_get_a_column_each():
    one = linear_law.pack((np.eye(1), np.ones((1, 7)), np.ones(1), np.zeros(7), np.zeros((1, 7))))
    other = linear_law.pack((2 * np.eye(1), np.ones((1, 7)), np.ones(1), np.zeros(7), np.zeros((1, 7))))
    assert linear_law.per_copy([one, one.copy()]) is not None and linear_law.per_copy([one, one])[1] == 1.0
    both = linear_law.per_copy([one, other, one])
    assert both[:2].tolist() == [1.0, 3.0] and both[2:5].tolist() == [1.0, 2.0, 1.0]  # A's entry, copy by copy
    observed, force = np.ones((6, 3)), np.empty(3)
    memory = np.zeros((linear_law.memory_width(both), 3))
    linear_law.step(both, memory, observed, force)  # z_0 = 0: F = 0; z_1 = A 0 + B y = 7 (six ones, last force 0)
    linear_law.step(both, memory, observed, force)
    np.testing.assert_array_equal(force, [6.0, 6.0, 6.0])
    linear_law.step(both, memory, observed, force)  # z_2 = A z_1 + 6: 12, 18, 12
    np.testing.assert_array_equal(force, [12.0, 18.0, 12.0])


def test_mj_step_split_after_the_observations_forward_pass_is_mj_step_bit_for_bit():
    """What the compiled quarter bus does for a law that reads the accelerometers (RK4): after the
    observation's mj_forward with the old force, the checks, the acceleration stage with the new force
    and mj_RungeKutta give mj_step's state to the last bit."""
    config = _quarter_config(duration_s=0.2)
    env = load_task("iso", {"config": config, "random": 0})
    model = batched_model(_plants(config.plant, 4), 0.001)
    batches = [BatchedBuses(model, env.task.road) for _ in range(2)]
    for batch in batches:
        batch.reset()
    rng = np.random.default_rng(1)
    for _ in range(50):
        force = rng.normal(0.0, 3000.0, 4)
        for batch in batches:
            batch.drive_road()
            mujoco.mj_forward(batch.model, batch.data)  # the observation's pass, the old force
            batch.ctrl[batch.force_actuator] = force
        whole, parts = batches[0].data, batches[1].data
        mujoco.mj_step(model, whole)
        mujoco.mj_checkPos(model, parts)
        mujoco.mj_checkVel(model, parts)
        mujoco.mj_forwardSkip(model, parts, mujoco.mjtStage.mjSTAGE_VEL, 1)
        mujoco.mj_checkAcc(model, parts)
        mujoco.mj_RungeKutta(model, parts, 4)
        for name in ("time", "qpos", "qvel", "qacc"):
            np.testing.assert_array_equal(getattr(parts, name), getattr(whole, name), err_msg=name)


def _each_copy_is_the_episode(config, plants, controller, road, results):
    """Each batched copy against ``sim.run``'s episode on its plant: traces and metrics to 1e-9 (the copies are
    other models than the single bus's, tests/test_batch_physics.py)."""
    for plant, result in zip(plants, results):
        # sim.run's lean loop: run_episode bit for bit (tests/test_fast_episode.py), at a fraction of its cost
        alone = run_fast_episode(config.replace(plant=plant), controller, road, 0)
        assert result.ok and alone.ok
        assert column_error(result.trace, alone.trace) <= 1e-9
        for name, value in alone.metrics.items():
            if value is None:
                assert result.metrics[name] is None, name
            else:
                assert result.metrics[name] == pytest.approx(value, rel=1e-9, abs=1e-300), name


# -- the whole-vehicle controllers on the half and full bus (sim.batch.vehicle_law) ----------------------

_WHOLE_VEHICLE = ["modal_skyhook", "roll_skyhook", "full_lqr"]
_BUS_LIMIT = 500.0  # N: every one of them reaches it on both roads within the 0.35 s (peaks 630-3900 N unlimited)


def _bus_controller_config(vehicle, controller, limit, extra=()):
    sets = [f"run.vehicle={vehicle}", f"actuator.force_limit_n={'null' if limit is None else limit}", *extra]
    return load_config(None, sets)


@pytest.mark.parametrize("limit", [150.0, None], ids=["clipped", "unlimited"])
@pytest.mark.parametrize("vehicle, controller", [(vehicle, name) for vehicle in ("full_bus", "half_bus")
                                                 for name in _WHOLE_VEHICLE] + [("full_bus", "full_lqr-gyro")])
def test_the_vehicle_law_gives_the_whole_vehicle_controllers_own_forces(vehicle, controller, limit):
    """Random observations of 3 copies (every corner and the body) through each copy's own controller's
    ``__call__`` and through the compiled law: to 1e-12 of the largest force (the law's products are
    summed in another order); the clipped case saturates, so the law's last forces are the clipped ones.
    ``full_lqr-gyro``: ``roll_angle: gyro``, the roll read from the ``roll`` observation (full bus only)."""
    name, _, variant = controller.partition("-")
    extra = ["controllers.full_lqr.roll_angle=gyro"] if variant else []
    config = _bus_controller_config(vehicle, name, limit, extra)
    copies = 3
    pythons = [build_bus_controller(config, name, vehicle) for _ in range(copies)]
    code, gains = compiled_loop.law_of(pythons[0])
    assert code == compiled_loop.VEHICLE
    corners, body_names = pythons[0].corners, body_observation_names(vehicle)
    p = len(corners)
    memory = compiled_loop.memory_for((code, gains), copies, p)
    rng = np.random.default_rng(11)
    station_scales = np.array([0.02, 0.3, 3.0, 0.05, 30.0, 0.5])[:, None]
    body_scales = {"heave": 0.02, "heave_velocity": 0.05, "pitch": 0.01, "pitch_rate": 0.05, "roll": 0.01,
                   "roll_rate": 0.05}
    body_scale = np.array([body_scales.get(key, 1.0) for key in body_names])[:, None]
    expected, got, force = [], [], np.empty(copies * p)
    for _ in range(300):
        observed = rng.normal(size=(6, copies * p)) * station_scales
        body = rng.normal(size=(len(body_names), copies)) * body_scale
        forces = []
        for i, python in enumerate(pythons):
            observation = {key: observed[k, i * p:(i + 1) * p] for k, key in enumerate(OBSERVATIONS)}
            observation.update({key: body[r, i] for r, key in enumerate(body_names)})
            forces.append(np.asarray(python(observation), dtype=float))
        expected.append(np.concatenate(forces))
        compiled_loop.law_with_body_for(code)(code, gains, memory, np.nan if limit is None else limit, observed, body, force)
        got.append(force.copy())
    expected, got = np.array(expected), np.array(got)
    if limit is not None:
        assert (np.abs(expected) == limit).mean() > 0.02  # the clip was reached, often
    assert np.abs(got - expected).max() <= _TOLERANCE * np.abs(expected).max()


@pytest.mark.parametrize("limit", [_BUS_LIMIT, None], ids=["limited", "unlimited"])
@pytest.mark.parametrize("road", ["pothole", "iso"])
@pytest.mark.parametrize("controller", _WHOLE_VEHICLE)
@pytest.mark.parametrize("vehicle", ["full_bus", "half_bus"])
def test_the_compiled_bus_loop_gives_the_whole_vehicle_controllers_episode_loop(vehicle, controller, road, limit,
                                                                              monkeypatch):
    """Each copy against ``sim.run``'s episode loop (the controller designed on the design bus, as each run alone):
    every trace column to 1e-12 of its peak, every metric to 1e-12 relative; the wrong body rate (pitch for
    roll, heave for pitch) in the gather fails it (checked by hand)."""
    base, configs = _bus_configs(vehicle)
    limited = lambda config: config.replace(actuator=dataclasses.replace(config.actuator, force_limit_n=limit))  # noqa: E731
    base, configs = limited(base), [limited(config) for config in configs]
    ran = []
    real = compiled_loop.run_body
    monkeypatch.setattr(compiled_loop, "run_body", lambda *args: ran.append(1) or real(*args))
    compiled = batched.BatchedEpisodes(configs, base, controller, [road] * 3, [0] * 3, vehicle).run_batched()
    assert ran == [1]  # the compiled loop ran, no copy alone
    alone = [run_fast_bus_episode(config, build_bus_controller(base, controller, vehicle), road, 0, vehicle)
             for config in configs]
    assert_close(compiled, alone)
    forces = np.abs(np.array([result.trace.to_array()[:, [c.startswith("F_") for c in result.trace.columns]]
                              for result in alone]))
    if limit is not None:
        assert (forces == limit).any()  # the clip was reached
    else:
        assert forces.max() > _BUS_LIMIT  # and where unlimited, passed


def test_the_whole_vehicle_controllers_that_are_not_linear_keep_the_episode_loop():
    config = _bus_controller_config("full_bus", "modal_skyhook", 3000.0,
                                    ["controllers.modal_skyhook.saturation=forces"])
    law, reason = compiled_loop.law_and_reason(build_bus_controller(config, "modal_skyhook"))
    assert law is None and reason == ("modal_skyhook: saturation forces (a box-constrained least squares each "
                                      "step, not a linear law)")
    law, reason = compiled_loop.law_and_reason(build_bus_controller(config, "full_mpc"))  # the episode's law only:
    assert law[0] == compiled_loop.FULL_MPC and reason.startswith("law full_mpc")  # sweeps refuse it by name
    osqp = _bus_controller_config("full_bus", "full_mpc", 3000.0, ["controllers.full_mpc.solver=osqp"])
    law, reason = compiled_loop.law_and_reason(build_bus_controller(osqp, "full_mpc"))
    assert law is None and reason == "full_mpc: solver osqp (the compiled law is the active-set solver's)"
    base, configs = _bus_configs("half_bus")
    with pytest.raises(Fallback, match="only in the compiled loop"):  # compiled=False: no Python batched loop
        batched.BatchedEpisodes(configs, base, "full_lqr", ["pothole"] * 3, [0] * 3, "half_bus").run_batched(False)
