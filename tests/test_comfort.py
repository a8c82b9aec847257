"""ISO 2631-1 Wk weighting, VDV, road holding, force and power metrics on hand-made signals."""

import numpy as np
import pytest
from scipy import signal

from sim.analysis import comfort
from sim.analysis import metrics
from sim.suite.trace import Trace

# ISO 2631-1:1997 Table 3, Wk (the factor x 1000 / 1000) at one-third-octave frequencies.
TABLE_3_WK = {0.5: 0.418, 1.0: 0.482, 2.0: 0.531, 4.0: 0.967, 8.0: 1.036, 16.0: 0.768, 31.5: 0.405}


@pytest.mark.parametrize("frequency", list(TABLE_3_WK), ids=lambda f: f"{f:g}Hz")
def test_wk_gain_matches_table_3(frequency):
    w, h = signal.sosfreqz(comfort.wk_filter(1000.0), worN=[frequency], fs=1000.0)
    assert abs(h[0]) == pytest.approx(TABLE_3_WK[frequency], rel=0.005)
    assert comfort.wk_analog_gain(frequency) == pytest.approx(TABLE_3_WK[frequency], rel=0.005)


def test_band_limits_roll_off_at_both_ends():
    assert comfort.wk_analog_gain(0.01) / comfort.wk_analog_gain(1.0) < 0.01  # high-pass at 0.4 Hz
    # Table 3: 0.0887 at 100 Hz; the bilinear map of a 1 kHz trace reads it 3.3 % low (the
    # frequency axis is compressed there), which matters nothing for a bus body.
    _, h = signal.sosfreqz(comfort.wk_filter(1000.0), worN=[100.0], fs=1000.0)
    assert abs(h[0]) == pytest.approx(0.0887, rel=0.04)
    assert comfort.wk_analog_gain(100.0) == pytest.approx(0.0887, rel=0.005)


def test_low_pass_is_left_out_below_220_hz_sampling():
    assert comfort.wk_filter(1000.0).shape == (4, 6)
    assert comfort.wk_filter(100.0).shape == (3, 6)
    with pytest.raises(ValueError, match="sample_rate_hz must be > 0"):
        comfort.wk_filter(0.0)


def test_weighted_rms_and_vdv_of_a_4_hz_sine():
    fs, seconds = 1000.0, 20.0
    t = np.arange(int(fs * seconds)) / fs
    a_w = comfort.weighted_acceleration(np.sin(2 * np.pi * 4.0 * t), fs)
    steady = a_w[int(5 * fs):]  # after the filter's start-up
    gain = comfort.wk_analog_gain(4.0)
    assert np.sqrt(np.mean(steady**2)) == pytest.approx(gain / np.sqrt(2), rel=2e-3)
    vdv = (np.sum(steady**4) / fs) ** 0.25
    assert vdv == pytest.approx((3 / 8 * gain**4 * 15.0) ** 0.25, rel=2e-3)  # mean of sin^4 is 3/8


def _trace(n=1000, dt=0.001, **columns):
    zeros = np.zeros(n)
    data = {name: np.asarray(columns.get(name, zeros), float) for name in
            ("W", "W_dot", "Y1", "Y1_dot", "Y2", "Y2_dot", "F", "body_acc")}
    return Trace(t=np.arange(n) * dt, **data)


def test_road_holding_force_and_power_by_hand():
    n = 1000
    static = 1000.0
    # Dynamic tyre force k2 (W - Y2): +-2000 N alternating, so beyond -static half the time.
    W = np.where(np.arange(n) % 2 == 0, 0.004, -0.004)
    force = np.full(n, 300.0)
    trace = _trace(W=W, F=force, Y1_dot=np.full(n, 0.2), Y2_dot=np.full(n, -0.1))
    values = metrics.compute(trace, 0.01, k2=500000.0, c2=0.0, static_tyre_load_n=static)
    assert values["rms_tyre_load_ratio"] == pytest.approx(2.0)
    assert values["tyre_lift_off_fraction"] == pytest.approx(0.5)
    assert values["rms_force_n"] == pytest.approx(300.0)
    assert values["mean_actuator_power_w"] == pytest.approx(300.0 * 0.3)
    assert values["rms_tyre_deflection_m"] == pytest.approx(0.004)


def test_without_the_static_load_the_road_holding_ratios_are_none():
    values = metrics.compute(_trace(), 0.01, 1.0, 1.0)
    assert values["rms_tyre_load_ratio"] is None and values["tyre_lift_off_fraction"] is None
    assert metrics.all_finite(values)


def test_static_tyre_load_is_the_weight_of_the_quarter_bus():
    from sim.config import load_config

    assert metrics.static_tyre_load_n(load_config().plant) == pytest.approx(2820 * 9.81)


def test_every_new_metric_has_a_unit_and_a_definition():
    for name in ("wk_rms_body_acc_m_s2", "vdv_m_s1_75", "rms_tyre_deflection_m", "rms_tyre_load_ratio",
                 "tyre_lift_off_fraction", "rms_force_n", "mean_actuator_power_w"):
        unit, definition = metrics.METRICS[name]
        assert unit and definition


def test_episode_vdv_and_weighted_rms_of_a_4_hz_sine_by_hand():
    # Through the episode metrics (sim.analysis.metrics.compute, as sim.run reports them): 20 s of
    # Y1'' = sin(2 pi 4 t) weighted by Wk (gain G at 4 Hz) give a_w ~ G sin, so
    # VDV = (sum a_w^4 dt)^(1/4) ~ (3/8 G^4 T)^(1/4) and the weighted RMS ~ G / sqrt(2); the filter's
    # start-up (a 0.4 Hz high-pass, some 2 s) moves each by under 2 %.
    from sim.analysis import metrics

    n, dt = 20000, 0.001
    t = np.arange(n) * dt
    values = metrics.compute(_trace(n, dt, body_acc=np.sin(2 * np.pi * 4.0 * t)), 0.1, 1.0, 1.0)
    gain = comfort.wk_analog_gain(4.0)
    assert values["vdv_m_s1_75"] == pytest.approx((3 / 8 * gain**4 * 20.0) ** 0.25, rel=0.02)
    assert values["wk_rms_body_acc_m_s2"] == pytest.approx(gain / np.sqrt(2), rel=0.02)
    assert values["rms_body_acc_m_s2"] == pytest.approx(1 / np.sqrt(2), rel=1e-6)
