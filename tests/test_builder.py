"""models.builder: one builder for every vehicle, a station of Table 1 per wheel under a body with its dofs."""

import dataclasses

import mujoco
import numpy as np
import pytest

from models import builder
from models import bus
from models import quarter_bus as qb
from models.vehicle import Station, Vehicle, from_bus, from_plant
from sim.suite.layout import drive_road_plates

TABLE_1 = qb.PlantParameters(m1=2500.0, m2=320.0, k1=80000.0, k2=500000.0, c1=350.0, c2=15020.0)


class _Flat:
    def at(self, t):
        return 0.0, 0.0


_FLAT = _Flat()


def coach() -> Vehicle:
    """A user's three-axle coach: six stations, none of them the bus's, heave, pitch and roll."""
    axles = {"f": 4.0, "m": -1.5, "r": -2.9}
    stations = tuple(Station(name=f"{a}{side}", x_m=x, y_m=y, m2=300.0 + 10 * i, k1=90000.0, c1=400.0,
                             k2=520000.0, c2=15000.0)
                     for i, (a, x) in enumerate(axles.items()) for side, y in (("l", 1.05), ("r", -1.05)))
    return Vehicle(name="coach", stations=stations, body_dofs=("heave", "pitch", "roll"), mass_kg=16000.0,
                   pitch_inertia_kg_m2=2.0e5, roll_inertia_kg_m2=2.0e4, body_inertia_kg_m2=(2.0e4, 2.0e5, 2.1e5))


VEHICLES = {
    "quarter_bus": from_plant(TABLE_1),
    "half_bus": from_bus(bus.default_parameters("half_bus", TABLE_1)),
    "full_bus": from_bus(dataclasses.replace(bus.default_parameters("full_bus", TABLE_1), cg_x_m=-0.6, cg_y_m=0.2)),
    "coach": coach(),
}


@pytest.mark.parametrize("name", VEHICLES)
def test_every_vehicle_rests_at_q_zero_without_a_warning(name):
    """The preloads make q = 0 the static equilibrium under gravity, for any set of stations."""
    vehicle = VEHICLES[name]
    model = builder.compile_model(vehicle, 0.001)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("rest").id)
    plates = [(model.jnt_dofadr[model.joint(builder.element_name(s, qb.ROAD_JOINT)).id],
               model.jnt_dofadr[model.joint(builder.element_name(s, qb.WHEEL_JOINT)).id],
               model.actuator(builder.element_name(s, qb.ROAD_DRIVE)).id,
               model.tendon(builder.element_name(s, qb.TYRE_TENDON)).id) for s in vehicle.station_names]
    for _ in range(200):  # the road plates held on a flat road (the Physics's drive)
        for road, wheel, drive, tyre in plates:
            drive_road_plates(_FLAT, data.time, model.opt.timestep, data.qpos, data.qvel, data.ctrl, road, wheel,
                              drive, model.tendon_lengthspring[tyre, 0], model.tendon_stiffness[tyre],
                              model.tendon_damping[tyre], model.actuator_gear[drive, 0])
        mujoco.mj_step(model, data)
    wheels = [model.jnt_qposadr[model.joint(builder.element_name(s, qb.WHEEL_JOINT)).id]
              for s in vehicle.station_names]
    body = [model.jnt_qposadr[model.joint(builder.BODY_JOINTS[d]).id] for d in vehicle.body_dofs]
    assert np.max(np.abs(data.qpos[wheels + body])) < 1e-12
    assert not any(w.number for w in data.warning)


@pytest.mark.parametrize("name", VEHICLES)
def test_each_station_carries_its_share_and_the_body_is_balanced(name):
    """An independent check of the preloads: the springs' forces balance the weights (heave, and the
    moments about the centre of mass), and each wheel's tyre carries its suspension's load and its weight."""
    vehicle, g = VEHICLES[name], qb.STANDARD_GRAVITY_M_S2
    preloads = builder.static_preloads_m(vehicle, g)
    suspension = {s.name: s.k1 * preloads[s.name][0] for s in vehicle.stations}
    assert sum(suspension.values()) == pytest.approx(vehicle.mass_kg * g, rel=1e-12)
    assert sum(s.x_m * suspension[s.name] for s in vehicle.stations) == pytest.approx(0.0, abs=1e-6)
    assert sum(s.y_m * suspension[s.name] for s in vehicle.stations) == pytest.approx(0.0, abs=1e-6)
    for s in vehicle.stations:
        assert s.k2 * preloads[s.name][1] == pytest.approx(suspension[s.name] + s.m2 * g, rel=1e-12)


def test_one_station_preloads_are_appendix_a_closed_form_and_the_general_solve_agrees():
    vehicle = VEHICLES["quarter_bus"]
    g = qb.STANDARD_GRAVITY_M_S2
    closed = builder.static_preloads_m(vehicle, g)[""]
    assert closed == qb.static_deflections_m(TABLE_1, g)  # the exact floats of Appendix A's rest state
    suspension, tyre = builder.static_spring_forces_n(vehicle, g)[""]  # the indeterminate case's solve
    assert suspension / TABLE_1.k1 == pytest.approx(closed[0], rel=1e-12)
    assert tyre / TABLE_1.k2 == pytest.approx(closed[1], rel=1e-12)


def test_the_quarter_bus_is_the_mechanism_itself_and_a_bus_its_body_then_its_stations():
    """DOF order: the quarter bus's (road, wheel, body) is quarter_bus.xml's; a body of its own comes first."""
    quarter = builder.compile_model(VEHICLES["quarter_bus"], 0.001)
    assert [quarter.joint(i).name for i in range(quarter.njnt)] == ["road_heave", "wheel_heave", "body_heave"]
    assert [quarter.actuator(i).name for i in range(quarter.nu)] == ["active_force", "road_drive"]
    assert quarter.body("bus_body").mass[0] == TABLE_1.m1 and quarter.body("wheel").mass[0] == TABLE_1.m2
    full = builder.compile_model(VEHICLES["coach"], 0.001)
    names = [full.joint(i).name for i in range(full.njnt)]
    assert names[:3] == ["body_heave", "body_pitch", "body_roll"] and names[3:5] == ["fl_road_heave", "fl_wheel_heave"]
    assert full.nq == 3 + 2 * 6 and full.nu == 2 * 6


@pytest.mark.parametrize("add_on, element", [
    (dict(tyre_liftoff=True), qb.TYRE_FORCE),
    (dict(bump_stops=qb.BumpStops(0.08, 0.08, (8e5,), 0.01)), qb.STOP_TENDON + "_0"),
    (dict(semi_active=qb.SemiActiveDamper(1000.0, 25000.0, 0.01)), qb.ACTIVE_FORCE),
], ids=["tyre_liftoff", "bump_stops", "semi_active"])
@pytest.mark.parametrize("name", VEHICLES)
def test_add_ons_reach_every_station(name, add_on, element):
    vehicle = VEHICLES[name]
    model = builder.compile_model(vehicle, 0.001, **add_on)
    for s in vehicle.station_names:
        full = builder.element_name(s, element)
        found = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, full) >= 0 or \
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, full) >= 0
        assert found, full
    if "semi_active" in add_on:
        assert list(model.key("rest").act) == [1000.0] * len(vehicle.stations)


def test_a_body_in_heave_alone_on_a_named_or_second_station_is_refused_in_one_line():
    station = VEHICLES["quarter_bus"].stations[0]
    named = Vehicle(name="odd", stations=(dataclasses.replace(station, name="fl"),), body_dofs=("heave",),
                    mass_kg=2500.0)
    with pytest.raises(ValueError, match=r"vehicle 'odd': a body in heave alone carries one unnamed station"):
        builder.build_spec(named, 0.001)
    with pytest.raises(ValueError, match=r"integrator 'RK5': expected one of"):
        builder.build_spec(VEHICLES["quarter_bus"], 0.001, "RK5")
