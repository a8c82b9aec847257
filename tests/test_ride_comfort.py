"""ISO 2631-1 We and Wf against the standard's tables, the seats' accelerations, comfort and motion sickness."""

import json
import math
import re

import numpy as np
import pytest
from scipy import signal

from sim import run
from sim.analysis import comfort, seats
from sim.config import load_config

# ISO 2631-1:1997 Table 4 (We, rotational) and Table 3 (Wf, motion sickness): the factor x 1000 at the
# nominal one-third-octave frequencies, as the standard prints them (three significant digits).
TABLE_4_WE = {0.1: 62.5, 0.125: 97.5, 0.16: 159, 0.2: 245, 0.25: 368, 0.315: 536, 0.4: 723, 0.5: 862, 0.63: 939,
              0.8: 941, 1.0: 880, 1.25: 772, 1.6: 632, 2.0: 512, 2.5: 409, 3.15: 323, 4.0: 253, 5.0: 202, 6.3: 160,
              8.0: 125, 10.0: 100, 12.5: 80.1, 16.0: 62.5, 20.0: 50.0, 25.0: 39.9, 31.5: 31.6, 40.0: 24.7,
              50.0: 19.4, 63.0: 14.8, 80.0: 10.5}
TABLE_3_WF = {0.02: 24.2, 0.025: 37.7, 0.0315: 59.7, 0.04: 97.1, 0.05: 157, 0.063: 267, 0.08: 461, 0.1: 695,
              0.125: 895, 0.16: 1006, 0.2: 992, 0.25: 854, 0.315: 619, 0.4: 384, 0.5: 224, 0.63: 116, 0.8: 53.0,
              1.0: 23.5, 1.25: 9.98, 1.6: 3.77, 2.0: 1.55, 2.5: 0.64, 3.15: 0.25, 4.0: 0.097}


def _tolerance(printed: float) -> float:
    """0.5 % of the value, or half a unit of its last printed digit when that is more (0.64, 0.25)."""
    text = f"{printed:g}"
    decimals = len(text.split(".")[1]) if "." in text else 0
    return max(0.005 * printed, 0.5 * 10.0**-decimals) / 1000.0


@pytest.mark.parametrize("name, table", [("We", TABLE_4_WE), ("Wf", TABLE_3_WF)])
def test_weighting_matches_the_standards_table(name, table):
    f = np.array(list(table))
    expected = np.array(list(table.values())) / 1000.0
    tolerance = np.array([_tolerance(v) for v in table.values()])
    assert np.all(np.abs(comfort.analog_gain(name, f) - expected) <= tolerance)
    digital = f <= 31.5  # the 1 kHz bilinear filter, as the Wk test holds it (Table 3 up to 31.5 Hz)
    _, h = signal.sosfreqz(comfort.weighting_filter(name, 1000.0), worN=f[digital], fs=1000.0)
    assert np.all(np.abs(np.abs(h) - expected[digital]) <= tolerance[digital])


def test_weightings_share_wk_design_and_refuse_an_unknown_name():
    assert np.array_equal(comfort.weighting_filter("Wk", 1000.0), comfort.wk_filter(1000.0))
    assert comfort.weighting_filter("We", 1000.0).shape == (3, 6)  # no upward step
    assert comfort.weighting_filter("Wf", 1000.0).shape == (4, 6)
    with pytest.raises(ValueError, match="weighting 'Wx' must be one of Wk, We, Wf"):
        comfort.weighting_filter("Wx", 1000.0)


class _Trace:
    def __init__(self, t, **columns):
        self.t, self._columns = t, columns
        self.columns = ("t", *columns)

    def __getitem__(self, name):
        return self._columns[name]


def _config(*seat_places):
    text = ", ".join(f"{{name: s{i}, x_m: {x}, y_m: {y}}}" for i, (x, y) in enumerate(seat_places))
    return load_config(None, ["run.vehicle=full_bus", f"bus.seats=[{text}]"])


def test_seat_figures_by_hand_on_sines():
    fs, seconds = 1000.0, 200.0
    t = np.arange(int(fs * seconds)) / fs
    heave = np.sin(2 * np.pi * 0.2 * t)       # m/s^2: where Wf is near its top
    pitch = 0.5 * np.sin(2 * np.pi * 1.0 * t)  # rad/s^2
    roll = 0.3 * np.sin(2 * np.pi * 1.0 * t)
    config = _config((0.0, 0.0), (2.0, -1.0))
    values = seats.compute(_Trace(t, Z_acc=heave, pitch_acc=pitch, roll_acc=roll), config)
    assert values["we_rms_pitch_acc_rad_s2"] == pytest.approx(0.5 * comfort.analog_gain("We", 1.0) / math.sqrt(2),
                                                              rel=3e-3)
    assert values["we_rms_roll_acc_rad_s2"] == pytest.approx(0.3 * comfort.analog_gain("We", 1.0) / math.sqrt(2),
                                                             rel=3e-3)
    wk = comfort.analog_gain("Wk", 0.2) / math.sqrt(2)
    assert values["seat_s0_wk_rms_m_s2"] == pytest.approx(wk, rel=1e-2)
    assert values["seat_s0_msdv_m_s1_5"] == pytest.approx(comfort.analog_gain("Wf", 0.2) * math.sqrt(seconds / 2),
                                                          rel=1e-2)
    total = math.sqrt(values["seat_s0_wk_rms_m_s2"] ** 2 + (0.63 * values["we_rms_roll_acc_rad_s2"]) ** 2
                      + (0.4 * values["we_rms_pitch_acc_rad_s2"]) ** 2)
    assert values["seat_s0_vibration_total_m_s2"] == pytest.approx(total, rel=1e-12)
    # Seat s1 at x = 2, y = -1: z'' = heave - 2 pitch - roll; its 1-Hz part through Wk.
    moved = seats.seat_acceleration(_Trace(t, Z_acc=heave, pitch_acc=pitch, roll_acc=roll), 2.0, -1.0)
    assert np.allclose(moved, heave - 2 * pitch - roll, rtol=0, atol=1e-15)
    expected = math.sqrt(wk**2 + (1.3 * comfort.analog_gain("Wk", 1.0)) ** 2 / 2)
    assert values["seat_s1_wk_rms_m_s2"] == pytest.approx(expected, rel=1e-2)


def test_a_seat_above_a_corner_feels_that_corners_body_acceleration():
    from sim.suite.fast_episode import run_fast_bus_episode

    # A moved centre of mass: seat places are from the wheelbase and track midpoint, as the corners'.
    config = load_config(None, ["run.vehicle=full_bus", "simulation.duration_s=1.0", "bus.cg_x_m=-0.5",
                                "bus.cg_y_m=0.2", "bus.seats=[{name: over_rr, x_m: -3.0, y_m: -1.05}]"])
    result = run_fast_bus_episode(config, "pid", "pothole", 0)
    (x, y), = seats.seat_positions_m(config).values()
    assert np.allclose(seats.seat_acceleration(result.trace, x, y), result.trace["body_acc_rr"], rtol=0,
                       atol=1e-9 * np.abs(result.trace["body_acc_rr"]).max())
    assert result.metrics["seat_over_rr_wk_rms_m_s2"] > 0


@pytest.mark.parametrize("seat, message", [
    ("{name: a, x_m: 6.5, y_m: 0.0}", r"bus.seats\[0\].x_m: 6.5 puts seat a outside the body: \|x_m\| < 6 m"),
    ("{name: a, x_m: 1.0, y_m: -1.3}", r"bus.seats\[0\].y_m: -1.3 puts seat a outside the body: \|y_m\| < 1.275 m"),
    ("{name: a, x_m: 1.0, y_m: 0}, {name: a, x_m: 2.0, y_m: 0}", r"bus.seats\[1\].name: 'a' is the name of "
                                                                 r"bus.seats\[0\] too"),
    ("{name: 'a b', x_m: 1.0, y_m: 0}", r"bus.seats\[0\].name: 'a b' must be a word"),
    ("{name: a, x_m: 1.0}", r"bus.seats\[0\].y_m: missing"),
], ids=["x", "y", "twice", "name", "missing"])
def test_a_seat_outside_the_body_is_one_line_and_exit_code_2(tmp_path, capsys, seat, message):
    out = tmp_path / "o"
    assert run.main(["--vehicle", "full_bus", "--set", f"bus.seats=[{seat}]", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert re.search(message, err) and err.count("\n") == 1, err
    assert not out.exists()


@pytest.mark.parametrize("vehicle", ["full_bus", "half_bus"])
def test_sim_run_prints_and_writes_every_seat(tmp_path, capsys, vehicle):
    out = tmp_path / "o"
    assert run.main(["--vehicle", vehicle, "--ctrl", "skyhook", "--road", "iso", "--duration", "2",
                     "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert re.search(r"\| seat +\| +x m \| +y m \| Wk RMS m/s2 \| VDV m/s1.75 \| total value m/s2 \| MSDV m/s1.5 \|",
                     printed)
    names = [seat.name for seat in load_config().bus.seats]
    for name in names:
        assert re.search(rf"\| {name} +\|( +-?[0-9.e-]+ \|){{6}}", printed), name
    document = json.loads((out / "metrics.json").read_text())
    for name in names:
        for metric in seats.SEAT_METRICS:
            key = f"seat_{name}_{metric}"
            assert document["metrics"][key] > 0 and document["units"][key] == seats.SEAT_METRICS[metric][0]
    assert ("we_rms_roll_acc_rad_s2" in document["metrics"]) == (vehicle == "full_bus")



# ISO 2631-1:1997 Table A.2, typed from the standard (the same constants as an independent public
# implementation, E. L. Zechmann's whole_body_filter.m for ISO 2631-1, lists for We and Wf).
TABLE_A2 = {"We": dict(f1=0.4, f2=100.0, f3=1.0, f4=1.0, q4=0.63),
            "Wf": dict(f1=0.08, f2=0.63, f3=None, f4=0.25, q4=0.86, f5=0.0625, q5=0.80, f6=0.1, q6=0.80)}


def _table_a2_transfer_function(f1, f2, f3, f4, q4, f5=None, q5=None, f6=None, q6=None):
    """(num, den) in s of Annex A's product H_h H_l H_t H_s, multiplied out here with numpy (not comfort's code)."""
    w1, w2, w4 = (2 * math.pi * f for f in (f1, f2, f4))
    num = np.polymul([1.0, 0.0, 0.0], [w2 * w2])
    den = np.polymul([1.0, math.sqrt(2) * w1, w1 * w1], [1.0, math.sqrt(2) * w2, w2 * w2])
    num = np.polymul(num, [1.0] if f3 is None else [1.0 / (2 * math.pi * f3), 1.0])
    den = np.polymul(den, [1.0 / w4**2, 1.0 / (q4 * w4), 1.0])
    if f5 is not None:
        w5, w6 = 2 * math.pi * f5, 2 * math.pi * f6
        num = np.polymul(num, np.array([1.0 / w5**2, 1.0 / (q5 * w5), 1.0]) * (w5 / w6) ** 2)
        den = np.polymul(den, [1.0 / w6**2, 1.0 / (q6 * w6), 1.0])
    return num, den


@pytest.mark.parametrize("name, table", [("We", TABLE_4_WE), ("Wf", TABLE_3_WF)])
def test_table_a2_transfer_functions_give_the_code_and_the_tables_of_weights(name, table):
    """The weights from the standard's analytic parameters, built independently (scipy.signal.freqs),
    are the code's analogue gain and the tables of weights the tests hold (within the printed digits)."""
    f = np.array(list(table))
    _, h = signal.freqs(*_table_a2_transfer_function(**TABLE_A2[name]), worN=2 * math.pi * f)
    assert np.allclose(np.abs(h), comfort.analog_gain(name, f), rtol=1e-12, atol=0)
    expected = np.array(list(table.values())) / 1000.0
    assert np.all(np.abs(np.abs(h) - expected) <= np.array([_tolerance(v) for v in table.values()]))
