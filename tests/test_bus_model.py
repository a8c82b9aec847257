"""The half- and full-bus MJCF: names, parameters, the suspension tendons, rest state, no warnings."""

from dataclasses import replace

import mujoco
import numpy as np
import pytest

from models import bus
from models import quarter_bus as qb
from sim.suite.physics import drive_road_plates

TABLE_1 = qb.PlantParameters(m1=2500.0, m2=320.0, k1=80000.0, k2=500000.0, c1=350.0, c2=15020.0)
BUSES = ("half_bus", "full_bus")


def moved(vehicle: str) -> bus.BusParameters:
    """A loaded rear (and, for the full bus, a one-sided load) with a different station per corner."""
    params = bus.default_parameters(vehicle, TABLE_1)
    corners = {}
    for i, c in enumerate(bus.CORNERS[vehicle]):
        corners[c] = bus.CornerParameters(m2=300.0 + 20 * i, k1=70000.0 + 9000 * i, c1=300.0 + 40 * i,
                                          k2=450000.0 + 30000 * i, c2=14000.0 + 500 * i)
    return replace(params, mass_kg=params.mass_kg * 1.3, cg_x_m=-0.8,
                   cg_y_m=0.25 if vehicle == "full_bus" else 0.0, corners=corners)


class _FlatRoad:
    """Every corner's road at zero height."""

    height_m = 0.0

    def __init__(self, corners: int):
        self._zeros = np.zeros(corners)

    def at(self, t):
        return self._zeros, self._zeros


def addresses(model, vehicle):
    """Index arrays of the road plates' dofs, the wheels' dofs, the road drives and the tyre tendons."""
    corners = bus.CORNERS[vehicle]
    dof = lambda name: model.jnt_dofadr[model.joint(name).id]
    road = np.array([dof(f"{c}_road_heave") for c in corners])
    wheel = np.array([dof(f"{c}_wheel_heave") for c in corners])
    drive = np.array([model.actuator(f"{c}_road_drive").id for c in corners])
    tyre = np.array([model.tendon(f"{c}_tyre").id for c in corners])
    return road, wheel, drive, tyre


def step_on_road(model, data, vehicle, road, steps):
    """mj_step with every road plate on its profile (sim.suite.physics.drive_road_plates)."""
    road_dof, wheel_dof, drive, tyre = addresses(model, vehicle)
    mass = model.actuator_gear[drive, 0]
    for _ in range(steps):
        drive_road_plates(road, data.time, model.opt.timestep, data.qpos, data.qvel, data.ctrl, road_dof,
                          wheel_dof, drive, model.tendon_lengthspring[tyre, 0], model.tendon_stiffness[tyre],
                          model.tendon_damping[tyre], mass)
        mujoco.mj_step(model, data)


@pytest.fixture(scope="module", params=BUSES)
def vehicle_model(request):
    params = bus.default_parameters(request.param, TABLE_1)
    return request.param, params, bus.compile_model(params, 0.001)


@pytest.mark.parametrize("kind, count", [
    (mujoco.mjtObj.mjOBJ_BODY, "nbody"), (mujoco.mjtObj.mjOBJ_JOINT, "njnt"),
    (mujoco.mjtObj.mjOBJ_GEOM, "ngeom"), (mujoco.mjtObj.mjOBJ_SITE, "nsite"),
    (mujoco.mjtObj.mjOBJ_TENDON, "ntendon"), (mujoco.mjtObj.mjOBJ_ACTUATOR, "nu"),
    (mujoco.mjtObj.mjOBJ_SENSOR, "nsensor"), (mujoco.mjtObj.mjOBJ_CAMERA, "ncam"),
    (mujoco.mjtObj.mjOBJ_LIGHT, "nlight"), (mujoco.mjtObj.mjOBJ_MATERIAL, "nmat"),
], ids=lambda v: str(v).split(".")[-1])
def test_every_element_is_named(vehicle_model, kind, count):
    _, _, model = vehicle_model
    first = 1 if kind == mujoco.mjtObj.mjOBJ_BODY else 0  # body 0 is the world
    for index in range(first, getattr(model, count)):
        assert mujoco.mj_id2name(model, kind, index), f"{kind} {index} has no name"


def test_contract_names_exist(vehicle_model):
    vehicle, _, model = vehicle_model
    model.body("bus_body")
    for joint in bus.body_dofs(vehicle):
        model.joint(joint)
    for c in bus.CORNERS[vehicle]:
        model.body(f"{c}_road_plate"), model.body(f"{c}_wheel")
        model.joint(f"{c}_road_heave"), model.joint(f"{c}_wheel_heave")
        model.tendon(f"{c}_suspension"), model.tendon(f"{c}_tyre")
        model.actuator(f"{c}_active_force"), model.actuator(f"{c}_road_drive")
        for sensor in ("suspension_deflection", "suspension_velocity", "tyre_deflection",
                       "wheel_accelerometer", "wheel_velocimeter"):
            model.sensor(f"{c}_{sensor}")
    assert (vehicle == "full_bus") == (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "body_roll") >= 0)
    assert model.nkey == 1 and model.key("rest").id == 0
    assert not np.any(model.key_qpos) and not np.any(model.key_qvel) and not np.any(model.key_ctrl)


def test_no_quarter_bus_body_is_left(vehicle_model):
    vehicle, _, model = vehicle_model
    names = [model.body(i).name for i in range(model.nbody)]
    assert names.count("bus_body") == 1 and not any(n.endswith("_bus_body") for n in names)


@pytest.mark.parametrize("vehicle", BUSES)
@pytest.mark.parametrize("make", [bus.default_parameters, lambda v, _: moved(v)], ids=["default", "moved"])
def test_parameters_reach_the_compiled_model(vehicle, make):
    params = make(vehicle, TABLE_1)
    model = bus.compile_model(params, 0.0005)
    assert model.opt.timestep == 0.0005 and model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert model.body("bus_body").mass[0] == params.mass_kg
    np.testing.assert_array_equal(model.body("bus_body").inertia, [
        params.roll_inertia_kg_m2, params.pitch_inertia_kg_m2, params.yaw_inertia_kg_m2])
    for c, station in params.corners.items():
        assert model.body(f"{c}_wheel").mass[0] == station.m2
        suspension, tyre = model.tendon(f"{c}_suspension").id, model.tendon(f"{c}_tyre").id
        assert model.tendon_stiffness[suspension] == station.k1 and model.tendon_damping[suspension] == station.c1
        assert model.tendon_stiffness[tyre] == station.k2 and model.tendon_damping[tyre] == station.c2


@pytest.mark.parametrize("vehicle", BUSES)
@pytest.mark.parametrize("make", [bus.default_parameters, lambda v, _: moved(v)], ids=["default", "moved"])
def test_suspension_tendon_is_body_point_minus_wheel(vehicle, make):
    """The tendon Jacobian is (1, -x_c, +y_c, -1) on heave, pitch, roll and the corner's wheel."""
    params = make(vehicle, TABLE_1)
    model = bus.compile_model(params, 0.001)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    positions = bus.corner_positions_m(params)
    for c in bus.CORNERS[vehicle]:
        expected = np.zeros(model.nv)
        x, y = positions[c]
        expected[model.jnt_dofadr[model.joint("body_heave").id]] = 1.0
        expected[model.jnt_dofadr[model.joint("body_pitch").id]] = -x
        if vehicle == "full_bus":
            expected[model.jnt_dofadr[model.joint("body_roll").id]] = y
        expected[model.jnt_dofadr[model.joint(f"{c}_wheel_heave").id]] = -1.0
        tendon = model.tendon(f"{c}_suspension").id
        jacobian = np.zeros(model.nv)
        for w in range(model.tendon_adr[tendon], model.tendon_adr[tendon] + model.tendon_num[tendon]):
            assert model.wrap_type[w] == mujoco.mjtWrap.mjWRAP_JOINT
            jacobian[model.jnt_dofadr[model.wrap_objid[w]]] += model.wrap_prm[w]
        np.testing.assert_array_equal(jacobian, expected)


@pytest.mark.parametrize("vehicle", BUSES)
def test_tendon_coefficients_match_the_body_point_it_is_under(vehicle):
    """-x_c theta + y_c phi is, to first order, the height change of the site above corner c."""
    params = moved(vehicle)
    model = bus.compile_model(params, 0.001)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    before = {c: data.site_xpos[model.site(f"{c}_body_imu").id, 2] for c in params.corners}
    angle = 1e-7
    data.qpos[model.jnt_qposadr[model.joint("body_pitch").id]] = angle
    if vehicle == "full_bus":
        data.qpos[model.jnt_qposadr[model.joint("body_roll").id]] = -angle
    mujoco.mj_forward(model, data)
    for c, (x, y) in bus.corner_positions_m(params).items():
        change = data.site_xpos[model.site(f"{c}_body_imu").id, 2] - before[c]
        expected = -x * angle - (y * angle if vehicle == "full_bus" else 0.0)
        assert change == pytest.approx(expected, rel=1e-6, abs=1e-15)


@pytest.mark.parametrize("vehicle", BUSES)
def test_active_force_pushes_the_body_up_and_the_wheel_down(vehicle):
    params = bus.default_parameters(vehicle, TABLE_1)
    model = bus.compile_model(params, 0.001, gravity_m_s2=0.0)
    data = mujoco.MjData(model)
    data.ctrl[model.actuator("fl_active_force").id] = 1000.0
    mujoco.mj_forward(model, data)
    x, y = bus.corner_positions_m(params)["fl"]
    dof = lambda name: model.jnt_dofadr[model.joint(name).id]
    assert data.qacc[dof("body_heave")] == pytest.approx(1000.0 / params.mass_kg, rel=1e-12)
    assert data.qacc[dof("body_pitch")] == pytest.approx(-x * 1000.0 / params.pitch_inertia_kg_m2, rel=1e-12)
    if vehicle == "full_bus":
        assert data.qacc[dof("body_roll")] == pytest.approx(y * 1000.0 / params.roll_inertia_kg_m2, rel=1e-12)
    assert data.qacc[dof("fl_wheel_heave")] == pytest.approx(-1000.0 / 320.0, rel=1e-12)


@pytest.mark.parametrize("vehicle", BUSES)
@pytest.mark.parametrize("make", [bus.default_parameters, lambda v, _: moved(v)], ids=["default", "moved"])
@pytest.mark.parametrize("gravity", [9.81, 0.0, 1.62])
def test_rest_state_does_not_move(vehicle, make, gravity):
    """Gravity acts, the preloaded springs hold it: on a flat road nothing moves in 5 s."""
    params = make(vehicle, TABLE_1)
    model = bus.compile_model(params, 0.001, gravity_m_s2=gravity)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("rest").id)
    step_on_road(model, data, vehicle, _FlatRoad(len(params.corners)), 5000)
    assert np.all(data.warning.number == 0), data.warning.number
    assert np.max(np.abs(data.qpos)) < 1e-12, data.qpos
    assert np.max(np.abs(data.qvel)) < 1e-12, data.qvel


@pytest.mark.parametrize("vehicle", BUSES)
def test_static_loads_balance_the_body(vehicle):
    """Sum of the sprung loads = M g and they give no moment about the centre of mass."""
    params = moved(vehicle)
    loads = bus.static_corner_loads_n(params, 9.81)
    positions = bus.corner_positions_m(params)
    assert sum(loads.values()) == pytest.approx(params.mass_kg * 9.81, rel=1e-12)
    assert sum(loads[c] * positions[c][0] for c in loads) == pytest.approx(0.0, abs=1e-9 * params.mass_kg)
    assert sum(loads[c] * positions[c][1] for c in loads) == pytest.approx(0.0, abs=1e-9 * params.mass_kg)
    assert all(load > 0 for load in loads.values())


def test_symmetric_full_bus_carries_m1_on_every_corner():
    loads = bus.static_corner_loads_n(bus.default_parameters("full_bus", TABLE_1), 9.81)
    for load in loads.values():
        assert load == pytest.approx(TABLE_1.m1 * 9.81, rel=1e-12)


def test_roll_coupling_of_the_mass_matrix_is_second_order():
    """Hinges through the centre of mass: pitch inertia Iyy cos^2(phi) + Izz sin^2(phi), no heave coupling."""
    params = bus.default_parameters("full_bus", TABLE_1)
    model = bus.compile_model(params, 0.001)
    data = mujoco.MjData(model)
    pitch = model.jnt_dofadr[model.joint("body_pitch").id]
    roll = model.jnt_dofadr[model.joint("body_roll").id]
    heave = model.jnt_dofadr[model.joint("body_heave").id]
    for phi in (0.0, 0.01, 0.05):
        data.qpos[model.jnt_qposadr[roll]] = phi
        data.qpos[model.jnt_qposadr[pitch]] = 0.03
        mujoco.mj_forward(model, data)
        full = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, full)
        expected = params.pitch_inertia_kg_m2 * np.cos(phi) ** 2 + params.yaw_inertia_kg_m2 * np.sin(phi) ** 2
        assert full[pitch, pitch] == pytest.approx(expected, rel=1e-12)
        assert full[roll, roll] == pytest.approx(params.roll_inertia_kg_m2, rel=1e-12)
        assert full[heave, pitch] == pytest.approx(0.0, abs=1e-9) and full[heave, roll] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("vehicle", BUSES)
def test_stepping_raises_no_mujoco_warning(vehicle):
    model = bus.compile_model(bus.default_parameters(vehicle, TABLE_1), 0.001)
    data = mujoco.MjData(model)
    data.qvel[model.jnt_dofadr[model.joint("body_heave").id]] = 1.0
    data.qvel[model.jnt_dofadr[model.joint("body_pitch").id]] = 0.1
    step_on_road(model, data, vehicle, _FlatRoad(len(bus.CORNERS[vehicle])), 2000)
    assert np.all(data.warning.number == 0), data.warning.number


@pytest.mark.parametrize("field, value, match", [
    ("mass_kg", 0.0, "mass_kg"), ("pitch_inertia_kg_m2", -1.0, "pitch_inertia"),
    ("cg_x_m", 3.0, "within the wheelbase"), ("cg_y_m", -1.05, "within the track"),
    ("vehicle", "quarter_bus", "vehicle"),
])
def test_bad_parameters_raise_with_the_value(field, value, match):
    params = bus.default_parameters("full_bus", TABLE_1)
    with pytest.raises(ValueError, match=match):
        replace(params, **{field: value})


def test_corner_set_must_match_the_vehicle():
    params = bus.default_parameters("half_bus", TABLE_1)
    with pytest.raises(ValueError, match="corners"):
        replace(params, corners={"fl": params.corners["fl"]})
