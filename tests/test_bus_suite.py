"""The bus suite: tasks and specs for every vehicle task, accessors, decoupled control, the lean loop,
the trace and the metrics."""

import collections

import numpy as np
import pytest

import controllers
from controllers.base import Controller
from controllers.decoupled import CORNER_SENSORS, Decoupled
from models import bus as mb
from models.vehicle import from_bus
from sim.analysis import metrics as quarter_metrics
from sim.config import load_config
from sim.errors import ConfigError, UserError
from sim.roads.tracks import LevelRoad, VehicleRoad
from sim.suite.fast_episode import run_fast_bus_episode
from sim.suite.episode import build_bus_controller
from sim.suite.episode import run_episode as run_bus_episode
from sim.suite.layout import BODY_OBSERVATIONS
from sim.suite.tasks import BUS_TASKS, DOMAINS, load, observation_names
from sim.suite.vehicles import bus_parameters
from sim.suite.trace import Trace, bus_columns
from sim.suite.fast_episode import run_fast_episode
from sim.suite.tasks import OBSERVATIONS

SHORT = ["simulation.duration_s=0.5"]
CASES = [(v, t) for v in mb.CORNERS for t in BUS_TASKS]
IDS = [f"{v}-{t}" for v, t in CASES]


@pytest.fixture(scope="module")
def config():
    return load_config(None, SHORT)


@pytest.mark.parametrize("vehicle, task", CASES, ids=IDS)
def test_observations_match_their_spec_and_stay_finite_reward_in_range(config, vehicle, task):
    env = load(vehicle, task, {"config": config, "random": 0})
    n = len(mb.CORNERS[vehicle])
    spec = env.observation_spec()
    timestep = env.reset()
    assert list(spec) == list(timestep.observation) == list(observation_names(vehicle))
    assert env.action_spec().shape == (n,) and env.action_spec().name == "active_force"
    for _ in range(50):
        for name, array in spec.items():
            value = timestep.observation[name]
            assert value.shape == array.shape and value.dtype == array.dtype
            assert np.all(np.isfinite(value))
        assert all(timestep.observation[k].shape == (n,) for k in OBSERVATIONS)
        timestep = env.step(np.full(n, 100.0))
        assert 0.0 <= timestep.reward <= 1.0


def test_every_vehicle_is_a_domain_and_the_quarter_bus_keeps_its_tasks(config):
    assert tuple(DOMAINS) == mb.VEHICLES
    assert list(DOMAINS["quarter_bus"]) == ["step", "bump", "iso", "sine", "chirp", "bumps", "csv", "pothole", "kerb"]
    env = load("quarter_bus", "step", {"config": config})
    assert env.action_spec().shape == (1,)
    with pytest.raises(UserError, match=r"unknown vehicle 'truck'; choose one of: quarter_bus, half_bus, full_bus"):
        load("truck", "step")
    with pytest.raises(UserError, match=r"unknown task 'gravel' of the full_bus; choose one of: step, bump, bumps, pothole"):
        load("full_bus", "gravel")


def test_sim_suite_load_is_the_one_door_with_dm_control_s_signature(config):
    import sim
    import sim.suite

    env = sim.suite.load("full_bus", "pothole", task_kwargs={"config": config, "random": 0},
                         environment_kwargs={"time_limit": 0.01})
    assert env.action_spec().shape == (4,) and env.physics.vehicle == "full_bus"
    steps = 0
    timestep = env.reset()
    while not timestep.last():
        timestep = env.step(np.zeros(4))
        steps += 1
    assert steps == 10  # the environment_kwargs reached control.Environment
    assert sim.load("step", {"config": config}).action_spec().shape == (1,)  # the quarter bus's door stays


def test_sim_load_takes_dm_control_s_form_for_every_vehicle_and_the_quarter_bus_as_its_default(config):
    import sim

    kwargs = {"config": config, "random": 3}
    for vehicle, forces in (("quarter_bus", 1), ("half_bus", 2), ("full_bus", 4)):
        env = sim.load(vehicle, "bump", kwargs, {"time_limit": 0.01})
        assert env.action_spec().shape == (forces,) and env.physics.vehicle == vehicle
    assert sim.load("full_bus", "pothole", task_kwargs=kwargs).physics.vehicle == "full_bus"
    # the quarter bus's one-argument form is the same function: the same task, the same road
    for short in (sim.load("iso", kwargs), sim.load("iso", task_kwargs=kwargs)):
        full = sim.load("quarter_bus", "iso", kwargs)
        assert short.physics.vehicle == "quarter_bus"
        np.testing.assert_array_equal([short.task.road.height(t) for t in (0.5, 1.0)],
                                      [full.task.road.height(t) for t in (0.5, 1.0)])
    steps, timestep = 0, None
    env = sim.load("step", kwargs, {"time_limit": 0.005})  # environment_kwargs, shifted by one
    timestep = env.reset()
    while not timestep.last():
        timestep, steps = env.step([0.0]), steps + 1
    assert steps == 5
    with pytest.raises(UserError, match=r"sim\.load\('full_bus', \.\.\.\): name one of the full_bus's tasks second: "
                                        r"step, bump, bumps, pothole"):
        sim.load("full_bus", kwargs)
    with pytest.raises(UserError, match=r"unknown task 'rig'; choose one of: step, bump, iso"):
        sim.load("rig")
    with pytest.raises(TypeError, match="at most three arguments"):
        sim.load("step", kwargs, {}, {})


def test_half_bus_has_no_roll(config):
    env = load("half_bus", "step", {"config": config})
    env.reset()
    assert "roll" not in env.reset().observation and "pitch" in env.reset().observation
    with pytest.raises(ValueError, match="the half bus has no roll"):
        env.physics.roll()


def test_accessors_are_the_named_joint_and_sensor_values(config):
    env = load("full_bus", "pothole", {"config": config, "random": 0})
    env.reset()
    for _ in range(300):  # into the pothole (it starts 0.2 s ahead)
        env.step(np.zeros(4))
    physics, named = env.physics, env.physics.named.data
    assert physics.heave() == named.qpos["body_heave"] and physics.pitch() == named.qpos["body_pitch"]
    assert physics.roll_rate() == named.qvel["body_roll"] and physics.pitch_acceleration() == named.qacc["body_pitch"]
    assert physics.roll() != 0.0 and physics.pitch() != 0.0
    params = bus_parameters(config, "full_bus")
    assert physics.corner_positions_m() == mb.corner_positions_m(params)
    z, theta, phi = (float(named.qpos[j][0]) for j in ("body_heave", "body_pitch", "body_roll"))
    expected = [z - x * theta + y * phi for x, y in mb.corner_positions_m(params).values()]
    np.testing.assert_allclose(physics.body_displacement(), expected, rtol=0, atol=1e-15)
    deflection = physics.body_displacement() - physics.wheel_displacement()
    np.testing.assert_allclose(physics.suspension_deflection(), deflection, rtol=0, atol=1e-14)
    np.testing.assert_allclose(physics.tyre_deflection(), physics.wheel_displacement() - physics.road_height(),
                               rtol=0, atol=1e-14)
    for corner, value in zip(physics.corners, physics.road_height()):
        assert value == named.qpos[f"{corner}_road_heave"]


@pytest.mark.parametrize("vehicle", list(mb.CORNERS))
def test_same_seed_same_trajectory_and_other_seeds_differ(vehicle):
    # The rig on an ISO road draws its phases from the seed; realistic.yaml adds sensor noise.
    config = load_config("configs/realistic.yaml", SHORT + ["roads.rig.road=iso", f"run.vehicle={vehicle}"])
    first, again, other = (run_bus_episode(config, "pid", "rig", seed) for seed in (4, 4, 5))
    assert first.ok and again.ok and other.ok
    np.testing.assert_array_equal(first.trace.to_array(), again.trace.to_array())
    assert not np.array_equal(first.trace.to_array(), other.trace.to_array())


LEAN_CASES = [("full_bus", "pothole", "pid"), ("full_bus", "kerb", "skyhook"), ("full_bus", "bump", "nn"),
              ("full_bus", "step", "lqr"), ("half_bus", "pothole", "pd"), ("half_bus", "csv", "hybrid"),
              ("full_bus", "csv", "passive"), ("half_bus", "rig", "nn")]


@pytest.mark.parametrize("vehicle, road, name", LEAN_CASES, ids=["-".join(c) for c in LEAN_CASES])
def test_lean_loop_is_bit_for_bit_the_environment(config, vehicle, road, name):
    slow = run_bus_episode(config, name, road, 3, vehicle)
    fast = run_fast_bus_episode(config, name, road, 3, vehicle, compiled=False)  # the compiled loop: its own tests
    assert slow.status == fast.status == "ok"
    np.testing.assert_array_equal(fast.trace.to_array(), slow.trace.to_array())
    assert fast.metrics == slow.metrics


@pytest.mark.parametrize("overrides", [["simulation.control_period_s=0.004"], None],
                         ids=["sub-stepped", "realistic"])
def test_lean_loop_equals_the_environment_sub_stepped_and_realistic(overrides):
    path = None if overrides else "configs/realistic.yaml"
    config = load_config(path, SHORT + (overrides or []))
    slow = run_bus_episode(config, "pid", "bump", 1, "full_bus")
    fast = run_fast_bus_episode(config, "pid", "bump", 1, "full_bus")
    assert slow.ok and fast.ok
    np.testing.assert_array_equal(fast.trace.to_array(), slow.trace.to_array())


def test_a_diverging_bus_fails_at_the_same_time_with_the_same_message():
    config = load_config("configs/paper.yaml", SHORT + ["run.vehicle=full_bus"])
    slow, fast = run_bus_episode(config, "nn", "step", 0), run_fast_bus_episode(config, "nn", "step", 0)
    assert slow.status == fast.status == "failed" and fast.message == slow.message
    assert "diverged at t=" in fast.message and not fast.metrics
    np.testing.assert_array_equal(fast.trace.to_array(), slow.trace.to_array())


@pytest.mark.parametrize("vehicle", list(mb.CORNERS))
@pytest.mark.parametrize("name", ["pid", "skyhook", "nn"])
def test_on_the_rig_every_corner_is_the_quarter_bus(vehicle, name):
    """Decoupled control of the symmetric bus on the in-phase rig: each corner is the quarter bus."""
    config = load_config(None, SHORT)
    quarter = run_fast_episode(config, name, "step", 0)
    bus = run_fast_bus_episode(config, name, "rig", 0, vehicle)
    reference = quarter.trace.to_array()
    scale = np.max(np.abs(reference), axis=0)
    for corner in bus.corners:
        error = np.max(np.abs(bus.trace.corner(corner).to_array() - reference), axis=0)
        assert np.all(error <= 1e-9 * scale)
    np.testing.assert_array_equal(bus.trace.pitch, 0.0)


@pytest.mark.parametrize("name", ["pid", "pd", "skyhook", "hybrid", "passive", "nn"])
def test_one_vectorised_controller_gives_the_forces_of_one_per_corner(config, name):
    vectorised = build_bus_controller(config, name, "full_bus")
    instances = build_bus_controller(config, name, "full_bus", vectorise=False)
    assert vectorised.vectorised and len(vectorised.controllers) == 1
    assert not instances.vectorised and len(instances.controllers) == 4
    a = run_fast_bus_episode(config, vectorised, "pothole", 0, "full_bus")
    b = run_fast_bus_episode(config, instances, "pothole", 0, "full_bus")
    np.testing.assert_array_equal(a.trace.to_array(), b.trace.to_array())


def test_each_corner_network_learns_on_its_own(config):
    controller = build_bus_controller(config, "nn", "full_bus", vectorise=False)
    assert not controller.vectorised and len({id(c) for c in controller.controllers}) == 4
    initial = controller.controllers[0].kernel.theta.copy()
    result = run_fast_bus_episode(config, controller, "pothole", 0, "full_bus")
    assert result.ok
    thetas = [c.kernel.theta for c in controller.controllers]
    assert all(not np.array_equal(theta, initial) for theta in thetas)
    assert not np.array_equal(thetas[0], thetas[1])  # fl (in the pothole) and fr learnt differently


class _Whole(Controller):
    per_corner = False

    def __call__(self, observation):
        return 0.0


class _Malformed(Controller):
    def __call__(self, observation):
        return "1.0"


def test_a_controller_that_cannot_run_per_corner_is_refused(config, monkeypatch):
    from controllers.base import NoParams
    from controllers.nn import NeuralController

    monkeypatch.setattr(NeuralController, "vectorised", False)  # every quarter-bus controller is vectorised

    with pytest.raises(UserError, match=r"controller 'whole' cannot run per corner \(_Whole.per_corner is False\)"):
        Decoupled(lambda: _Whole(NoParams(), 0.001), ("fl", "rl"), name="whole")
    with pytest.raises(ValueError, match=r"controller 'nn' is not vectorised"):
        build_bus_controller(config, "nn", "half_bus", vectorise=True)
    malformed = Decoupled(lambda: _Malformed(NoParams(), 0.001), ("fl", "rl"), name="bad")
    result = run_fast_bus_episode(config, malformed, "step", 0, "half_bus")
    assert result.status == "failed" and "corner fl: controller returned '1.0'" in result.message


def test_corner_sensors_are_the_quarter_bus_observations():
    assert CORNER_SENSORS == tuple(OBSERVATIONS)
    assert set(BODY_OBSERVATIONS).isdisjoint(OBSERVATIONS)


def test_nothing_moves_without_input():
    config = load_config(None, ["simulation.duration_s=5.0"])
    for vehicle in mb.CORNERS:
        corners = mb.CORNERS[vehicle]
        level = VehicleRoad(corners, [LevelRoad()] * len(corners), 0.1)
        result = run_fast_bus_episode(config, "passive", "step", 0, vehicle, road_profile=level)
        assert result.ok and len(result.trace) == 5000
        moved = {c: float(np.abs(result.trace[c]).max()) for c in result.trace.columns if c != "t"}
        assert max(moved.values()) < 1e-12, moved


def test_trace_columns_are_the_contracts_and_round_trip_through_csv(tmp_path, config):
    result = run_fast_bus_episode(config, "pid", "pothole", 0, "full_bus")
    expected = ["t"] + [f"{n}_{c}" for c in ("fl", "fr", "rl", "rr") for n in
                        ("W", "W_dot", "Y1", "Y1_dot", "Y2", "Y2_dot", "F", "body_acc")] + \
               ["Z", "Z_dot", "Z_acc", "pitch", "pitch_dot", "pitch_acc", "roll", "roll_dot", "roll_acc"]
    assert list(result.trace.columns) == expected and len(result.trace) == 500
    half = run_fast_bus_episode(config, "pid", "pothole", 0, "half_bus")
    assert list(half.trace.columns) == list(bus_columns(("fl", "rl"))) and "roll" not in half.trace.columns
    path = tmp_path / "trace.csv"
    path.write_text(result.trace.to_csv())
    np.testing.assert_array_equal(Trace.from_csv(path).to_array(), result.trace.to_array())
    assert Trace.from_csv(path).corners == ("fl", "fr", "rl", "rr")
    # Y1_c is the body point above the corner: Z - x_c theta + y_c phi.
    positions = mb.corner_positions_m(bus_parameters(config, "full_bus"))
    trace = result.trace
    for corner, (x, y) in positions.items():
        np.testing.assert_allclose(trace[f"Y1_{corner}"], trace.Z - x * trace.pitch + y * trace.roll, atol=1e-15)
        np.testing.assert_allclose(trace[f"body_acc_{corner}"], trace.Z_acc - x * trace.pitch_acc
                                   + y * trace.roll_acc, atol=1e-12)


def test_metrics_are_the_quarter_bus_metrics_per_corner_plus_the_body(config):
    result = run_fast_bus_episode(config, "pid", "pothole", 0, "full_bus")
    params = bus_parameters(config, "full_bus")
    static = mb.static_spring_forces_n(params)
    for corner in result.corners:
        expected = quarter_metrics.compute(result.trace.corner(corner), config.roads.pothole.depth_m,
                                           params.corners[corner].k2, params.corners[corner].c2, static[corner][1])
        assert {k: result.metrics[f"{corner}_{k}"] for k in expected} == expected
    trace = result.trace
    assert result.metrics["peak_roll_rad"] == np.max(np.abs(trace.roll)) > 0
    assert result.metrics["rms_pitch_acc_rad_s2"] == pytest.approx(np.sqrt(np.mean(trace.pitch_acc**2)))
    assert result.metrics["peak_heave_acc_m_s2"] == np.max(np.abs(trace.Z_acc))
    from sim.analysis import seats  # and the seats' ISO 2631-1 figures (issue 12, docs/ride.md)

    assert set(quarter_metrics.metric_units(from_bus(params))) | set(seats.metric_units(config)) == set(result.metrics)
    half = run_fast_bus_episode(config, "pid", "pothole", 0, "half_bus")
    assert "peak_roll_rad" not in half.metrics and "peak_pitch_rad" in half.metrics


def test_one_sided_pothole_rolls_the_bus_and_a_symmetric_bump_does_not(config):
    pothole = run_fast_bus_episode(config, "passive", "pothole", 0, "full_bus")
    bump = run_fast_bus_episode(config, "passive", "bump", 0, "full_bus")
    assert pothole.metrics["peak_roll_rad"] > 1e-3
    assert bump.metrics["peak_roll_rad"] == 0.0 and bump.metrics["peak_pitch_rad"] > 1e-3


def test_bus_parameters_come_from_the_config(config):
    full = bus_parameters(config, "full_bus")
    assert full == mb.default_parameters("full_bus", config.plant)
    half = bus_parameters(config, "half_bus")
    assert half == mb.default_parameters("half_bus", config.plant)
    moved = load_config(None, ["run.vehicle=full_bus", "bus.cg_x_m=-0.5", "bus.corners.rl.k1=90000.0"])
    params = bus_parameters(moved, "full_bus")
    assert params.cg_x_m == -0.5 and params.corners["rl"].k1 == 90000.0 and params.corners["fl"].k1 == 80000.0
    with pytest.raises(ConfigError, match=r"bus: cg_y_m = 0.3: the half bus has no roll"):
        bus_parameters(load_config(None, ["run.vehicle=full_bus", "bus.cg_y_m=0.3"]), "half_bus")
    with pytest.raises(ConfigError, match=r"run.vehicle: 'quarter_bus' is not a bus"):
        bus_parameters(config, "quarter_bus")


def test_observation_dict_is_ordered_per_corner_then_body(config):
    env = load("full_bus", "step", {"config": config})
    observation = env.reset().observation
    assert isinstance(observation, collections.OrderedDict)
    assert list(observation)[:6] == list(OBSERVATIONS) and list(observation)[6:] == list(BODY_OBSERVATIONS)
    assert controllers.names()  # the registry is loaded
