"""models.vehicle: one description of every vehicle (N wheel stations under one body)."""

import dataclasses

import pytest

from models import bus as mb
from models import quarter_bus as qb
from models import vehicle as mv

PLANT = qb.PlantParameters(m1=2500.0, m2=320.0, k1=80000.0, k2=500000.0, c1=350.0, c2=15020.0)


def test_quarter_bus_is_one_unsuffixed_station_in_heave():
    v = mv.from_plant(PLANT)
    assert v.station_names == ("",) and v.body_dofs == ("heave",) and v.mass_kg == PLANT.m1
    (s,) = v.stations
    assert (s.m2, s.k1, s.c1, s.k2, s.c2) == (PLANT.m2, PLANT.k1, PLANT.c1, PLANT.k2, PLANT.c2)
    assert v.columns("Y1") == ("Y1",) and v.suspension_coefficients() == {"": {"heave": 1.0}}


@pytest.mark.parametrize("name", ["half_bus", "full_bus"])
def test_bus_stations_match_the_bus_model(name):
    params = mb.default_parameters(name, PLANT)
    v = mv.from_bus(params)
    assert v.station_names == mb.CORNERS[name]
    assert v.columns("Y1") == tuple(f"Y1_{c}" for c in mb.CORNERS[name])
    joint = {"heave": mb.HEAVE_JOINT, "pitch": mb.PITCH_JOINT, "roll": mb.ROLL_JOINT}
    assert tuple(joint[d] for d in v.body_dofs) == mb.body_dofs(name)
    expected = mb.suspension_coefficients(params)
    for station, coefs in v.suspension_coefficients().items():
        assert {joint[d]: c for d, c in coefs.items()} == {k: c for k, c in expected[station].items()
                                                            if k in joint.values()}


def test_bad_vehicles_are_refused_in_one_line():
    v = mv.from_plant(PLANT)
    with pytest.raises(ValueError, match="at least one wheel station"):
        dataclasses.replace(v, stations=())
    with pytest.raises(ValueError, match="distinct names"):
        dataclasses.replace(v, stations=v.stations * 2)
    with pytest.raises(ValueError, match="prefix of"):
        dataclasses.replace(v, body_dofs=("pitch",))
    with pytest.raises(ValueError, match="mass_kg = -1"):
        dataclasses.replace(v, mass_kg=-1.0)
    with pytest.raises(ValueError, match="pitch_inertia_kg_m2 = 0"):
        dataclasses.replace(v, body_dofs=("heave", "pitch"))
