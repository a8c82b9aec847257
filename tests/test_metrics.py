"""Metrics on hand-made traces whose values are known."""

import numpy as np
import pytest

from sim.analysis import metrics
from sim.suite.trace import COLUMNS, Trace


def make_trace(deflection, force=None, W=None, W_dot=None, Y2=None, Y2_dot=None, body_acc=None, dt=0.01):
    n = len(deflection)
    zeros = np.zeros(n)
    Y2 = zeros if Y2 is None else np.asarray(Y2, float)
    return Trace(t=np.arange(n) * dt, W=zeros if W is None else np.asarray(W, float),
                 W_dot=zeros if W_dot is None else np.asarray(W_dot, float),
                 Y1=np.asarray(deflection, float) + Y2, Y1_dot=zeros, Y2=Y2,
                 Y2_dot=zeros if Y2_dot is None else np.asarray(Y2_dot, float),
                 F=zeros if force is None else np.asarray(force, float),
                 body_acc=zeros if body_acc is None else np.asarray(body_acc, float))


def test_overshoot_and_peak():
    values = metrics.compute(make_trace([0.0, -0.003, 0.005, 0.001]), 0.1, 1.0, 1.0)
    assert values["peak_deflection_m"] == 0.005
    assert values["overshoot_pct"] == pytest.approx(5.0)


def test_settling_time_is_the_last_time_outside_the_band():
    trace = make_trace([0.0, 0.01, 0.003, -0.0025, 0.0019, 0.001])  # band 0.002 for a 0.1 m road
    assert metrics.settling_time_s(trace, 0.1) == pytest.approx(0.03)


def test_settling_time_zero_when_never_outside_and_none_when_outside_at_the_end():
    assert metrics.settling_time_s(make_trace([0.0, 0.001, -0.001]), 0.1) == 0.0
    assert metrics.settling_time_s(make_trace([0.0, 0.001, 0.01]), 0.1) is None


def test_rms_values():
    values = metrics.compute(make_trace([3.0, -4.0], body_acc=[1.0, -7.0]), 1.0, 1.0, 1.0)
    assert values["rms_suspension_travel_m"] == pytest.approx(np.sqrt(12.5))
    assert values["rms_body_acc_m_s2"] == pytest.approx(5.0)
    assert values["peak_body_acc_m_s2"] == 7.0


def test_dynamic_tyre_force_includes_the_damper():
    trace = make_trace([0.0, 0.0], W=[0.01, 0.0], W_dot=[0.0, 0.2], Y2=[0.0, 0.0], Y2_dot=[0.0, -0.1])
    values = metrics.compute(trace, 0.1, k2=500000.0, c2=15020.0)
    assert values["peak_dynamic_tyre_force_n"] == pytest.approx(max(5000.0, 15020.0 * 0.3))


def test_actuator_energy_is_the_work_of_each_held_force():
    trace = make_trace([0.0, 0.01, 0.0, 0.02], force=[100.0, 200.0, -50.0, 999.0])
    values = metrics.compute(trace, 0.1, 1.0, 1.0)
    assert values["actuator_energy_j"] == pytest.approx(100 * 0.01 + 200 * 0.01 + 50 * 0.02)
    assert values["peak_force_n"] == 999.0


def test_every_metric_is_documented():
    values = metrics.compute(make_trace([0.0, 0.01]), 0.1, 1.0, 1.0)
    assert list(values) == list(metrics.METRICS)


def test_bad_inputs():
    with pytest.raises(ValueError, match="trace has no rows"):
        metrics.compute(make_trace([]), 0.1, 1.0, 1.0)
    with pytest.raises(ValueError, match="road_height_m must be > 0, got 0"):
        metrics.compute(make_trace([0.0]), 0, 1.0, 1.0)


def test_trace_csv_round_trip(tmp_path):
    trace = make_trace([0.1, 1 / 3, -2e-17], force=[1.0, 2.0, np.pi])
    path = tmp_path / "trace.csv"
    path.write_text(trace.to_csv())
    assert path.read_text().splitlines()[0] == ",".join(COLUMNS)
    assert Trace.from_csv(path).to_array().tobytes() == trace.to_array().tobytes()


def test_dynamic_tyre_force_adds_spring_and_damper_in_the_same_row():
    # Ft = k2 (W - Y2) + c2 (W' - Y2'): row 1 compresses the tyre (W above Y2) while closing it
    # (W' > Y2'), so both terms push: 5000 + 15020 x 0.3 = 9506 N; row 0 opens it: -4506 N.
    trace = make_trace([0.0, 0.0], W=[0.0, 0.01], W_dot=[-0.2, 0.2], Y2_dot=[0.1, -0.1])
    values = metrics.compute(trace, 0.1, k2=500000.0, c2=15020.0, static_tyre_load_n=30000.0)
    assert values["peak_dynamic_tyre_force_n"] == pytest.approx(9506.0)
    assert values["rms_tyre_load_ratio"] == pytest.approx(np.sqrt((9506.0**2 + 4506.0**2) / 2) / 30000.0)


# -- a vehicle's metrics: its stations', then its body's ---------------------------------------
def _vehicle(name):
    from models import bus as mb
    from models import quarter_bus as qb
    from models.vehicle import from_bus, from_plant

    plant = qb.PlantParameters(m1=2500.0, m2=320.0, k1=80000.0, k2=500000.0, c1=350.0, c2=15020.0)
    return from_plant(plant) if name == "quarter_bus" else from_bus(mb.default_parameters(name, plant))


def test_one_station_vehicle_metrics_are_the_station_metrics_unsuffixed():
    vehicle = _vehicle("quarter_bus")
    trace = make_trace([0.0, 0.02, -0.01], force=[10.0, -5.0, 2.0], W=[0.0, 0.01, 0.02], body_acc=[0.0, 3.0, -1.0])
    station = vehicle.stations[0]
    expected = metrics.compute(trace, 0.1, station.k2, station.c2, 30000.0, True)
    values = metrics.vehicle_metrics(trace, 0.1, vehicle, {"": 30000.0}, True)
    assert list(values.items()) == list(expected.items())  # the same names in the same order, the same numbers
    assert metrics.metric_units(vehicle) == {name: unit for name, (unit, _) in metrics.METRICS.items()}
    assert metrics.body_metric_names(vehicle) == ()


@pytest.mark.parametrize("name, dofs", [("half_bus", ("heave", "pitch")), ("full_bus", ("heave", "pitch", "roll"))])
def test_several_stations_prefix_theirs_and_add_the_body_dofs(name, dofs):
    vehicle = _vehicle(name)
    units = metrics.metric_units(vehicle)
    for station in vehicle.station_names:
        assert all(units[f"{station}_{m}"] == unit for m, (unit, _) in metrics.METRICS.items())
    body = metrics.body_metric_names(vehicle)
    assert {metrics.BODY_METRICS[b][0].split("_")[0] for b in body} == {"Z", *dofs[1:]}
    assert len(units) == len(vehicle.stations) * len(metrics.METRICS) + 4 * len(dofs) - 2  # heave: its acceleration only


def test_several_stations_compute_each_station_on_its_columns():
    from sim.suite.trace import BusTrace, bus_columns as columns

    vehicle = _vehicle("half_bus")
    rng = np.random.default_rng(1)
    table = rng.normal(size=(50, len(columns(vehicle.station_names))))
    table[:, 0] = np.arange(50) * 0.01
    trace = BusTrace(vehicle.station_names, table)
    static = {"fl": 20000.0, "rl": 25000.0}
    values = metrics.vehicle_metrics(trace, 0.1, vehicle, static)
    for s in vehicle.stations:
        expected = metrics.compute(trace.corner(s.name), 0.1, s.k2, s.c2, static[s.name])
        assert {m: values[f"{s.name}_{m}"] for m in expected} == expected
    assert values["peak_pitch_rad"] == np.max(np.abs(trace.pitch))
    assert values["rms_heave_acc_m_s2"] == np.sqrt(np.mean(trace.Z_acc**2))
    with pytest.raises(ValueError, match="trace of stations"):
        metrics.vehicle_metrics(trace, 0.1, _vehicle("full_bus"), None)
