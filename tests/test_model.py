"""The MJCF model: names, Table 1 values, rest state, no MuJoCo warnings."""

import mujoco
import numpy as np
import pytest

from models import builder
from models import quarter_bus as qb
from sim.config import load_config
from sim.suite.physics import Physics
from sim.roads.base import StepRoad
from sim.suite.tasks import VehicleTask

TABLE_1 = qb.PlantParameters(m1=2500.0, m2=320.0, k1=80000.0, k2=500000.0, c1=350.0, c2=15020.0)


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_path(str(builder.ONE_STATION_SCENE_PATH))


@pytest.mark.parametrize("kind, count", [
    (mujoco.mjtObj.mjOBJ_BODY, "nbody"), (mujoco.mjtObj.mjOBJ_JOINT, "njnt"),
    (mujoco.mjtObj.mjOBJ_GEOM, "ngeom"), (mujoco.mjtObj.mjOBJ_SITE, "nsite"),
    (mujoco.mjtObj.mjOBJ_TENDON, "ntendon"), (mujoco.mjtObj.mjOBJ_ACTUATOR, "nu"),
    (mujoco.mjtObj.mjOBJ_SENSOR, "nsensor"), (mujoco.mjtObj.mjOBJ_CAMERA, "ncam"),
    (mujoco.mjtObj.mjOBJ_LIGHT, "nlight"),
], ids=lambda v: str(v).split(".")[-1])
def test_every_element_is_named(model, kind, count):
    first = 1 if kind == mujoco.mjtObj.mjOBJ_BODY else 0  # body 0 is the world
    for index in range(first, getattr(model, count)):
        assert mujoco.mj_id2name(model, kind, index), f"{kind} {index} has no name"


def test_scene_has_two_named_cameras_and_a_light(model):
    assert model.ncam >= 2 and model.nlight >= 1


def test_xml_holds_table_1(model):
    assert model.body("bus_body").mass[0] == TABLE_1.m1
    assert model.body("wheel").mass[0] == TABLE_1.m2
    assert model.tendon_stiffness[model.tendon("suspension").id] == TABLE_1.k1
    assert model.tendon_damping[model.tendon("suspension").id] == TABLE_1.c1
    assert model.tendon_stiffness[model.tendon("tyre").id] == TABLE_1.k2
    assert model.tendon_damping[model.tendon("tyre").id] == TABLE_1.c2


def test_config_parameters_reach_the_compiled_model():
    plant = qb.PlantParameters(m1=3000.0, m2=300.0, k1=90000.0, k2=400000.0, c1=500.0, c2=10000.0)
    model = qb.compile_model(plant, 0.0005, "RK4")
    assert model.body("bus_body").mass[0] == 3000.0 and model.body("wheel").mass[0] == 300.0
    assert model.tendon_stiffness[0] == 90000.0 and model.tendon_damping[0] == 500.0
    assert model.tendon_stiffness[1] == 400000.0 and model.tendon_damping[1] == 10000.0
    assert model.opt.timestep == 0.0005 and model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4


def test_active_force_pushes_body_up_and_wheel_down():
    model = qb.compile_model(load_config().plant, 0.001)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("rest").id)
    data.ctrl[model.actuator(qb.ACTIVE_FORCE).id] = 1000.0
    mujoco.mj_forward(model, data)
    body = model.jnt_dofadr[model.joint(qb.BODY_JOINT).id]
    wheel = model.jnt_dofadr[model.joint(qb.WHEEL_JOINT).id]
    assert data.qacc[body] == pytest.approx(1000.0 / 2500.0, rel=1e-12)
    assert data.qacc[wheel] == pytest.approx(-1000.0 / 320.0, rel=1e-12)


@pytest.mark.parametrize("gravity", [9.81, 0.0, 1.62])
def test_rest_state_does_not_move(gravity):
    """Gravity acts, but the preloaded springs hold it: on a flat road nothing moves without input."""
    model = qb.compile_model(load_config().plant, 0.001, gravity_m_s2=gravity)
    physics = Physics.from_mujoco_model(model)
    task = VehicleTask(StepRoad(step_height_m=0.0, rise_time_s=0.02))
    with physics.reset_context():
        task.initialize_episode(physics)
    for _ in range(5000):
        task.before_step(np.zeros(1), physics)
        physics.step()
    assert np.all(physics.data.warning.number == 0), physics.data.warning.number
    state = [physics.body_displacement(), physics.wheel_displacement(), physics.road_height(),
             physics.body_velocity(), physics.wheel_velocity(), physics.body_acceleration()]
    assert np.max(np.abs(state)) < 1e-12, state


def test_stepping_raises_no_mujoco_warning():
    model = qb.compile_model(load_config().plant, 0.001)
    data = mujoco.MjData(model)
    data.qvel[model.jnt_dofadr[model.joint(qb.BODY_JOINT).id]] = 1.0
    for _ in range(2000):
        mujoco.mj_step(model, data)
    assert np.all(data.warning.number == 0), data.warning.number
