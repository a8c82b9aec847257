"""The bus loop's float and memoryview shortcuts give the numbers of the numpy code they replace, bit for bit.

The lean loop (sim.suite.fast_episode) and the Environment both use them, so the lean-loop tests of
tests/test_bus_suite.py cannot see a shortcut that is wrong in both; these compare each one with the
numpy operations it stands for, on random states, to the last bit (``tobytes``: -0.0 is not 0.0).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from controllers import pid as pid_module
from controllers.pid import PID, PIDParams
from models import bus as mb
from sim.config import load_config
from sim.errors import DivergenceError
from sim.suite.episode import build_bus_controller
from sim.suite.layout import ObservationSource, StationLayout
from sim.suite.roads import vehicle_road
from sim.suite.tasks import actuate
from sim.suite.vehicles import compile_bus
from sim.suite.physics import drive_road_plates


def _same_bits(a, b) -> bool:
    return np.asarray(a, dtype=float).tobytes() == np.asarray(b, dtype=float).tobytes()


@pytest.fixture(scope="module", params=list(mb.CORNERS))
def bus(request):
    """(config, model, data, layout) of a bus in a random, non-rest state with MuJoCo's derived quantities."""
    config = load_config(None, [f"run.vehicle={request.param}"])
    model = compile_bus(config)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(7)
    data.qpos[:] = rng.normal(0.0, 0.02, model.nq)
    data.qvel[:] = rng.normal(0.0, 0.3, model.nv)
    data.ctrl[:] = rng.normal(0.0, 5e3, model.nu)
    mujoco.mj_forward(model, data)
    return config, model, data, StationLayout(model)


# -- the PID on floats -------------------------------------------------------------------
@pytest.mark.parametrize("limit", [2000.0, None], ids=["limited", "unlimited"])
@pytest.mark.parametrize("n", [0, 1, 4, 8])
def test_the_float_path_of_the_pid_is_its_array_path_bit_for_bit(monkeypatch, n, limit):
    """Random deflections large enough to saturate and wind up, and exact zeros (the sign test)."""
    params = dict(kp=1.2e5, ki=4e6, kd=3e3, setpoint_m=0.001)
    floats, arrays = PID(PIDParams(**params), 0.001, limit), PID(PIDParams(**params), 0.001, limit)
    rng = np.random.default_rng(n)
    shape = () if n == 0 else (n,)
    for step in range(400):
        deflection = rng.normal(0.0, 0.02, shape)
        if step % 7 == 0:
            deflection = np.where(rng.random(shape) < 0.5, params["setpoint_m"], deflection)  # e = 0
        observation = {"suspension_deflection": deflection, "suspension_velocity": rng.normal(0.0, 0.5, shape)}
        fast = floats(observation)
        monkeypatch.setattr(pid_module, "_FLOAT_PATH_MAX", -1)  # every size through numpy
        slow = arrays(observation)
        monkeypatch.undo()
        assert _same_bits(fast, slow), step
        assert all(_same_bits(a, b) for a, b in zip(floats.components, arrays.components)), step
        assert _same_bits(floats._integral, np.broadcast_to(arrays._integral, np.shape(fast)))
    assert type(fast) is (float if n == 0 else np.ndarray)


def test_the_pid_float_path_is_taken_for_a_bus_and_not_for_a_batch():
    pid = PID(PIDParams(kp=1.0, ki=1.0, kd=1.0), 0.001, 100.0)
    few = {"suspension_deflection": np.zeros(4), "suspension_velocity": np.zeros(4)}
    many = {"suspension_deflection": np.zeros(100), "suspension_velocity": np.zeros(100)}
    pid(few)
    assert type(pid._integral) is list
    pid.reset()
    pid(many)
    assert isinstance(pid._integral, np.ndarray) and pid._integral.shape == (100,)


# -- the road plates ---------------------------------------------------------------------
@pytest.mark.parametrize("road_name", ["pothole", "kerb", "step", "rig"])
def test_the_bus_road_drive_is_drive_road_plates_bit_for_bit(bus, road_name):
    config, model, data, layout = bus
    road = vehicle_road(config, road_name, layout.vehicle, 0)
    for t in np.linspace(0.0, 2.0, 97):
        fast, slow = mujoco.MjData(model), mujoco.MjData(model)
        for copy in (fast, slow):
            copy.qpos[:], copy.qvel[:], copy.ctrl[:] = data.qpos, data.qvel, data.ctrl
        layout.drive_road(road, t, model.opt.timestep, *StationLayout.memoryviews(fast))
        drive_road_plates(road, t, model.opt.timestep, slow.qpos, slow.qvel, slow.ctrl, layout.road_dof,
                          layout.wheel_dof, layout.road_actuator, layout.tyre_spring_length, layout.tyre_stiffness,
                          layout.tyre_damping, layout.road_mass)
        for name in ("qpos", "qvel", "ctrl"):
            assert _same_bits(getattr(fast, name), getattr(slow, name)), (t, name)


def test_the_road_values_are_its_arrays(bus):
    config, _, _, layout = bus
    road = vehicle_road(config, "pothole", layout.vehicle, 0)
    for t in (0.0, 0.731, 0.731, 1.5):
        heights, rates = road.values(t)
        assert _same_bits(heights, road.at(t)[0]) and _same_bits(rates, road.at(t)[1])


# -- observations and trace rows ---------------------------------------------------------
def test_observations_from_the_memoryview_source_are_those_of_the_arrays(bus):
    _, _, data, layout = bus
    whole = layout.observations(data.qpos, data.qvel, data.qacc, data.sensordata)
    source = ObservationSource(data)
    again = layout.observations_of(source.refresh())
    corners = layout.corner_observations_of(source.refresh())
    assert list(again) == list(whole) and list(corners) == list(whole)[:6]
    for name, value in whole.items():
        assert _same_bits(again[name], value) and again[name].shape == value.shape
        if name in corners:
            assert _same_bits(corners[name], value)
    assert all(_same_bits(corners[k], v) for k, v in layout.corner_observations(
        data.qpos, data.qvel, data.qacc, data.sensordata).items())


def test_trace_rows_of_a_table_are_its_trace_rows(bus):
    _, _, data, layout = bus
    rng = np.random.default_rng(3)
    rows = []
    sources = np.empty((5, layout.trace_source_width))
    for i in range(5):
        forces = rng.normal(0.0, 1e4, layout.n).tolist()
        state = [rng.normal(0.0, 0.1, len(data.qpos)) for _ in range(3)]
        rows.append(layout.trace_row(0.001 * i, *state, forces))
        sources[i] = np.concatenate((*state, forces, (0.001 * i, 0.0, 1.0)))
    assert _same_bits(layout.trace_rows(sources), np.array(rows))


# -- the force checks --------------------------------------------------------------------
def test_actuate_bounds_and_checks_the_forces_as_floats():
    corners = mb.CORNERS["full_bus"]
    assert actuate(np.array([1e5, -1e5, 3.0, -0.0]), corners, 2e4, None, 0.0) == [2e4, -2e4, 3.0, -0.0]
    assert actuate([1e308, 1e308, 0.0, 0.0], corners, None, None, 0.0) == [1e308, 1e308, 0.0, 0.0]  # sum is inf
    with pytest.raises(DivergenceError, match=r"non-finite force fr=nan at t=0.5000 s"):
        actuate([0.0, np.nan, 0.0, 0.0], corners, 2e4, None, 0.5)
    with pytest.raises(DivergenceError, match=r"returned 3 forces"):
        actuate([0.0, 0.0, 0.0], corners, 2e4, None, 0.5)


@pytest.mark.parametrize("name", ["pid", "skyhook", "nn"])
def test_corner_forces_are_the_decoupled_call(bus, name):
    config, _, data, layout = bus
    observation = layout.observations(data.qpos, data.qvel, data.qacc, data.sensordata)
    whole, corners = (build_bus_controller(config, name, layout.vehicle) for _ in range(2))
    sensors = layout.corner_observations(data.qpos, data.qvel, data.qacc, data.sensordata)
    for _ in range(3):
        assert _same_bits(whole(observation), corners.corner_forces(sensors))


def test_a_decoupled_subclass_with_its_own_call_gets_the_whole_observation():
    """The lean loop gives a Decoupled the corner sensors alone only when its __call__ is Decoupled's."""
    from controllers.decoupled import Decoupled
    from sim.suite.fast_episode import run_fast_bus_episode
    from sim.suite.episode import run_episode as run_bus_episode

    class Seeing(Decoupled):
        def __call__(self, observation):
            self.seen = list(observation)
            return super().__call__(observation)

    from sim.suite.episode import build_controller

    config = load_config(None, ["run.vehicle=full_bus", "simulation.duration_s=0.25"])
    seeing = Seeing(lambda: build_controller(config, "pid"), mb.CORNERS["full_bus"], name="pid")
    fast = run_fast_bus_episode(config, seeing, "pothole", 0)
    assert fast.ok and "roll" in seeing.seen and len(seeing.seen) == 15
    slow = run_bus_episode(config, seeing, "pothole", 0)
    np.testing.assert_array_equal(fast.trace.to_array(), slow.trace.to_array())
