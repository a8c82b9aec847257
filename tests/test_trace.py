"""sim.suite.trace: one trace for every vehicle, its columns named by models.vehicle.Vehicle.column."""

import numpy as np
import pytest

from models import bus as mb
from models import quarter_bus as qb
from models import vehicle as mv
from sim.suite import trace as st

PLANT = qb.PlantParameters(m1=2500.0, m2=320.0, k1=80000.0, k2=500000.0, c1=350.0, c2=15020.0)
STATION = ["W", "W_dot", "Y1", "Y1_dot", "Y2", "Y2_dot", "F", "body_acc"]
VEHICLES = {"quarter_bus": mv.from_plant(PLANT),
            **{name: mv.from_bus(mb.default_parameters(name, PLANT)) for name in ("half_bus", "full_bus")}}
# The contract of trace.csv, written out by hand (docs/bus.md): the quarter bus's nine columns unsuffixed.
EXPECTED = {
    "quarter_bus": ["t", *STATION],
    "half_bus": ["t", *(f"{n}_{c}" for c in ("fl", "rl") for n in STATION),
                 "Z", "Z_dot", "Z_acc", "pitch", "pitch_dot", "pitch_acc"],
    "full_bus": ["t", *(f"{n}_{c}" for c in ("fl", "fr", "rl", "rr") for n in STATION),
                 "Z", "Z_dot", "Z_acc", "pitch", "pitch_dot", "pitch_acc", "roll", "roll_dot", "roll_acc"],
}


@pytest.mark.parametrize("name", VEHICLES)
def test_columns_are_the_contract_of_every_vehicle(name):
    vehicle = VEHICLES[name]
    assert list(st.columns(vehicle)) == EXPECTED[name]
    assert len(st.units(vehicle)) == len(EXPECTED[name])
    assert st.stations_of(st.columns(vehicle)) == vehicle.station_names
    if name != "quarter_bus":  # the callers that know the corners alone get the same names
        assert st.bus_columns(vehicle.station_names) == st.columns(vehicle)
    assert st.COLUMNS == st.columns(VEHICLES["quarter_bus"])


@pytest.mark.parametrize("name", VEHICLES)
def test_a_trace_round_trips_through_csv_and_splits_into_stations(name, tmp_path):
    vehicle = VEHICLES[name]
    names = st.columns(vehicle)
    table = np.random.default_rng(0).standard_normal((7, len(names)))
    table[0, 1] = -0.0  # the sign of a zero is kept too
    trace = st.Trace.from_table(names, table)
    assert len(trace) == 7 and trace.stations == vehicle.station_names
    path = tmp_path / "trace.csv"
    path.write_text(trace.to_csv())
    back = st.Trace.from_csv(path)
    assert back.columns == names and back.to_array().tobytes() == table.tobytes()
    for station in vehicle.station_names:
        one = trace.station(station)
        assert one.columns == st.COLUMNS and one.stations == ("",)
        for base in STATION:
            np.testing.assert_array_equal(one[base], trace[vehicle.column(base, station)])
        np.testing.assert_array_equal(one.deflection, one.Y1 - one.Y2)
    if name == "quarter_bus":
        np.testing.assert_array_equal(trace.deflection, table[:, 3] - table[:, 5])
    else:
        with pytest.raises(ValueError, match="a deflection per station"):
            trace.deflection  # noqa: B018


def test_the_quarter_bus_form_and_refusals():
    arrays = [np.arange(3.0) + i for i in range(9)]
    trace = st.Trace(*arrays)
    assert trace.to_array().tolist() == st.Trace(**dict(zip(st.COLUMNS, arrays))).to_array().tolist()
    assert trace.W is arrays[1]  # the arrays given are the columns, not copies
    with pytest.raises(TypeError, match="9 columns"):
        st.Trace(*arrays[:8])
    with pytest.raises(KeyError, match="'Z' is not a column"):
        trace["Z"]  # noqa: B018
    with pytest.raises(AttributeError, match="no column 'Z'"):
        trace.Z  # noqa: B018
    with pytest.raises(KeyError, match="station 'fl'"):
        trace.station("fl")


def test_a_file_that_is_not_a_trace_is_refused(tmp_path):
    path = tmp_path / "other.csv"
    path.write_text("t,a,b\n0,1,2\n")
    with pytest.raises(ValueError, match="is not a trace's"):
        st.Trace.from_csv(path)


def test_the_recorder_grows_and_keeps_its_rows():
    recorder = st.TraceRecorder(1, st.bus_columns(("fl", "rl")))
    rows = np.arange(3 * len(recorder.columns), dtype=float).reshape(3, -1)
    for row in rows:
        recorder.record_row(row)
    assert recorder.trace().to_array().tolist() == rows.tolist()
    recorder.clear()
    assert len(recorder.trace()) == 0


def test_a_trace_of_columns_holds_them_and_says_whether_all_are_finite():
    names = st.columns(VEHICLES["half_bus"])
    rows = np.random.default_rng(1).standard_normal((len(names), 6))  # one row per column, as sim.batch's table
    trace = st.Trace.from_columns(names, rows)
    assert trace.columns == names and np.shares_memory(trace["Z"], rows)
    assert trace.to_array().tobytes() == rows.T.copy().tobytes()
    assert trace.all_finite()
    for bad in (np.nan, np.inf, -np.inf):  # any one value anywhere fails, as np.isfinite(to_array()).all()
        rows[names.index("pitch_acc"), 4] = bad
        assert not trace.all_finite() and not np.isfinite(trace.to_array()).all()
    with pytest.raises(ValueError, match="columns need as many arrays of one length"):
        st.Trace.from_columns(names, rows[:-1])
