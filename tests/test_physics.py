"""sim.suite.physics: one Physics for every vehicle, accessors by station and by body dof."""

import numpy as np
import pytest

import sim.suite
from models import vehicle as mv
from sim.config import load_config
from sim.suite.vehicles import bus_parameters
from sim.suite.layout import OBSERVATIONS

VEHICLES = ["quarter_bus", "half_bus", "full_bus"]
DOFS = {"quarter_bus": ("heave",), "half_bus": ("heave", "pitch"), "full_bus": ("heave", "pitch", "roll")}


@pytest.fixture(scope="module")
def config():
    return load_config(None, ["simulation.duration_s=0.5"])


def _vehicle(config, name):
    return mv.from_plant(config.plant) if name == "quarter_bus" else mv.from_bus(bus_parameters(config, name))


@pytest.fixture(scope="module", params=VEHICLES)
def stepped(request, config):
    """(vehicle name, Vehicle, physics) on the bump, 0.3 s in (the bump starts 0.2 s ahead), under a force."""
    name = request.param
    env = sim.suite.load(name, "bump", {"config": config, "random": 0})
    env.reset()
    n = len(_vehicle(config, name).stations)
    for _ in range(300):
        env.step(np.full(n, 50.0))
    return name, _vehicle(config, name), env.physics


def test_stations_and_body_dofs_are_the_vehicle_s(stepped):
    name, vehicle, physics = stepped
    assert physics.stations == vehicle.station_names
    assert physics.vehicle == name
    named = physics.named.data
    for dof in ("heave", "pitch", "roll"):
        if dof in vehicle.body_dofs:
            assert getattr(physics, dof)() == named.qpos[f"body_{dof}"][0]
            assert getattr(physics, f"{dof}_velocity" if dof == "heave" else f"{dof}_rate")() == named.qvel[f"body_{dof}"][0]
        else:
            with pytest.raises(ValueError, match=f"has no {dof}"):
                getattr(physics, dof)()


def test_station_accessors_are_the_named_values_squeezed_for_one_station(stepped):
    name, vehicle, physics = stepped
    named = physics.named.data
    g = -physics.model.opt.gravity[2]
    element = (lambda s, e: f"{s}_{e}" if s else e)
    expected = {
        "road_height": [named.qpos[element(s, "road_heave")][0] for s in vehicle.station_names],
        "wheel_velocity": [named.qvel[element(s, "wheel_heave")][0] for s in vehicle.station_names],
        "suspension_deflection": [named.sensordata[element(s, "suspension_deflection")][0] for s in vehicle.station_names],
        "wheel_acceleration": [named.sensordata[element(s, "wheel_accelerometer")][2] - g for s in vehicle.station_names],
        "active_force": [50.0] * len(vehicle.stations),
    }
    # Y1 above each station: heave - x pitch + y roll (models.vehicle), by hand from the joints.
    coefficients = vehicle.suspension_coefficients()
    expected["body_displacement"] = [sum(c * named.qpos[f"body_{d}"][0] for d, c in coefficients[s].items())
                                     for s in vehicle.station_names]
    for accessor, values in expected.items():
        got = getattr(physics, accessor)()
        if name == "quarter_bus":
            assert isinstance(got, float) and got == pytest.approx(values[0], rel=0, abs=1e-15)
        else:
            assert got.shape == (len(values),)
            np.testing.assert_allclose(got, values, rtol=0, atol=1e-15)
    assert physics.road_height() != 0.0 if name == "quarter_bus" else np.all(physics.road_height()[:1] != 0.0)


def test_observations_and_trace_row_are_the_accessors(stepped):
    name, vehicle, physics = stepped
    observation = physics.observations()
    assert list(observation)[:len(OBSERVATIONS)] == list(OBSERVATIONS)
    for key in OBSERVATIONS:  # bit for bit: the accessors and the observations read the same numbers
        np.testing.assert_array_equal(observation[key], getattr(physics, key)())
    row = np.asarray(physics.trace_row(physics.active_force()), dtype=float)
    from sim.suite.trace import columns

    names = columns(vehicle)
    assert row.shape == (len(names),)
    by_name = dict(zip(names, row))
    for station in vehicle.station_names:
        i = vehicle.station_names.index(station)
        pick = (lambda v: v) if name == "quarter_bus" else (lambda v: v[i])
        assert by_name[vehicle.column("W", station)] == pick(physics.road_height())
        assert by_name[vehicle.column("Y2_dot", station)] == pick(physics.wheel_velocity())
        assert by_name[vehicle.column("body_acc", station)] == pytest.approx(pick(physics.body_acceleration()), abs=1e-12)
