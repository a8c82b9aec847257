"""Roads beyond the paper: ISO 8608 spectra and seeds, sine, chirp, bump sequence, CSV profiles."""

import numpy as np
import pytest
from scipy import signal

import sim
from sim.config import load_config
from sim.errors import ConfigError, UserError
from sim.roads.iso8608 import class_gd_m3, iso_psd_m3, iso_road, sinusoid_profile
from sim.roads.profiles import BumpsRoad, ChirpRoad, SineRoad, csv_road, read_profile_csv

SHORT = load_config(overrides=["simulation.duration_s=0.5"])


def test_class_values_are_the_geometric_means_four_times_apart():
    assert class_gd_m3("A") == 16e-6 and class_gd_m3("C") == pytest.approx(256e-6)
    assert class_gd_m3("H") == pytest.approx(16e-6 * 4**7)
    assert iso_psd_m3(0.2, "A") == pytest.approx(16e-6 / 4)  # w = 2: a quarter at twice n0
    with pytest.raises(ValueError, match=r"road class 'I' must be one of A, B"):
        class_gd_m3("I")


@pytest.mark.parametrize("road_class", ["A", "C", "E"])
def test_welch_psd_is_within_10_percent_of_the_standard_in_every_octave_of_the_band(road_class):
    length, grid = 2000.0, 0.01
    profile = sinusoid_profile(lambda n: iso_psd_m3(n, road_class), (0.011, 2.83), length,
                               np.random.RandomState(3), grid)
    n, psd = signal.welch(profile.c0, fs=1.0 / grid, nperseg=2**15)  # 327.68 m segments, Hann
    for low in 0.02 * 2.0 ** np.arange(7):  # octaves 0.02-0.04 ... 1.28-2.56 cycles/m
        band = (n >= low) & (n < 2 * low)
        ratio = np.mean(psd[band]) / np.mean(iso_psd_m3(n[band], road_class))
        assert abs(ratio - 1) < 0.10, (low, ratio)


def test_mean_square_over_a_period_is_the_standard_integral_over_the_band():
    length = 500.0
    profile = sinusoid_profile(lambda n: iso_psd_m3(n, "D"), (0.011, 2.83), length, np.random.RandomState(0))
    k = np.arange(6, 1415 + 1)  # n_k = k / L inside [0.011, 2.83]
    assert np.mean(profile.c0 ** 2) == pytest.approx(np.sum(iso_psd_m3(k / length, "D")) / length, rel=1e-9)


def test_same_seed_same_road_and_another_seed_another():
    a, b, c = (iso_road("C", 20.0, np.random.RandomState(s)) for s in (5, 5, 6))
    t = np.linspace(0, 5, 1001)
    np.testing.assert_array_equal(a.height(t), b.height(t))
    assert not np.allclose(a.height(t), c.height(t))
    first = sim.load("iso", {"config": SHORT, "random": 7, "record": True})
    second = sim.load("iso", {"config": SHORT, "random": 7, "record": True})
    np.testing.assert_array_equal(first.task.road.height(t), second.task.road.height(t))


def test_fade_in_starts_the_road_level_and_at_rest():
    road = iso_road("D", 10.0, np.random.RandomState(1), fade_in_m=5.0)
    assert road.at(0.0) == (0.0, 0.0)


def _roads():
    return {
        "iso": iso_road("C", 20.0, np.random.RandomState(2)),
        "sine": SineRoad(0.01, 1.5),
        "chirp": ChirpRoad(0.005, 0.5, 20.0, 3.0),
        "bumps": BumpsRoad((1.0, 5.0), (0.05, -0.03), (1.0, 0.5), 10.0),
        "csv": csv_road("configs/roads/example_profile.csv", 10.0, 0.0),
    }


@pytest.mark.parametrize("name", ["iso", "sine", "chirp", "bumps", "csv"])
def test_scalar_path_agrees_with_the_arrays_and_rate_is_the_derivative(name):
    road = _roads()[name]
    t = np.random.RandomState(0).uniform(0.0, 6.0, 400)
    scalar = np.array([road.at(float(x)) for x in t])
    np.testing.assert_allclose(scalar[:, 0], road.height(t), rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose(scalar[:, 1], road.rate(t), rtol=1e-13, atol=1e-15)
    h = 1e-6
    numeric = (road.height(t + h) - road.height(t - h)) / (2 * h)
    scale = np.max(np.abs(road.rate(t)))
    np.testing.assert_allclose(road.rate(t), numeric, atol=1e-5 * scale)


def test_chirp_sweeps_from_start_to_end_frequency():
    road = ChirpRoad(1.0, 1.0, 9.0, 2.0)
    assert road.rate(0.0) == pytest.approx(2 * np.pi * 1.0)
    t = 3.0 + np.arange(200) * 1e-3  # after the sweep: 9 Hz
    np.testing.assert_allclose(road.rate(t), 2 * np.pi * 9.0 * np.cos(2 * np.pi * (1.0 * 2 + 8.0 * 1.0 + 9.0 * (t - 2))))


def test_bumps_are_the_sum_of_their_bumps():
    road = BumpsRoad((1.0, 5.0), (0.05, -0.03), (1.0, 0.5), 10.0)
    assert road.height(0.15) == pytest.approx(0.05) and road.height(0.525) == pytest.approx(-0.03)
    assert road.height_m == 0.05
    with pytest.raises(ValueError, match="bumps overlap"):
        BumpsRoad((1.0, 1.5), (0.05, 0.05), (1.0, 1.0), 10.0)


def test_csv_profile_passes_through_its_rows_relative_to_the_start(tmp_path):
    path = tmp_path / "road.csv"
    path.write_text("# a comment\ndistance_m,height_m\n0,0.01\n1,0.02\n2,0.05\n3,0.01\n4,0.01\n")
    road = csv_road(path, speed_m_s=2.0, start_m=0.0)
    np.testing.assert_allclose(road.height(np.array([0.5, 1.0, 1.5])), [0.01, 0.04, 0.0], atol=1e-15)
    assert road.at(10.0) == (pytest.approx(0.0), 0.0)  # held flat past the end


@pytest.mark.parametrize("text, message", [
    ("0,0\n1,0\n2\n3,0\n", r"line 3: 1 columns \['2'\]; allowed: rows of two finite numbers"),
    ("0,0\n1,0\n2,x\n3,0\n", r"line 3: '2,x' is not two numbers; allowed"),
    ("0,0\n1,nan\n2,0\n3,0\n", r"line 2: '1,nan' is not finite"),
    ("0,0\n2,0\n1,0\n3,0\n", r"line 3: distance 1.0 does not increase \(previous 2.0\)"),
    ("0,0\n1,0\n2,0\n", r"3 data rows; allowed: at least 4"),
    ("0,0\n1,0\n2,0\n3,0\n", r"every height is the same"),
    ("distance_m,height_m\nfoo,bar\n0,0\n1,1\n2,0\n3,0\n", r"line 2: 'foo,bar' is not two numbers"),
    ("0,0x\n1,0.01\n2,0\n3,0\n4,0\n", r"line 1: '0,0x' is not two numbers"),
], ids=["columns", "not-a-number", "nan", "not-increasing", "too-few", "flat", "two-headers",
        "mistyped-first-row"])
def test_malformed_csv_is_one_line_naming_file_line_and_what_is_allowed(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(UserError, match=message) as caught:
        csv_road(path, 10.0)
    assert str(caught.value).startswith(str(path)) and "\n" not in str(caught.value)


def test_csv_that_is_not_text(tmp_path):
    path = tmp_path / "binary.csv"
    path.write_bytes(b"\xff\xfe0,0\n")
    with pytest.raises(UserError, match=r"binary.csv: not UTF-8 text \(byte 0\)"):
        read_profile_csv(path)


def test_iso_road_shorter_than_the_drive_is_refused(tmp_path, capsys):
    from sim import run

    code = run.main(["--road", "iso", "--duration", "60", "--set", "roads.iso.speed_m_s=20.0",
                     "--set", "roads.iso.length_m=1000", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and "roads.iso.length_m: 1000.0 m is shorter than the distance driven" in err
    assert not (tmp_path / "o").exists()


def test_iso_road_length_follows_the_run_unless_given():
    from sim.config import load_config
    from sim.suite.roads import iso_road

    config = load_config(None, ["simulation.duration_s=600", "roads.iso.speed_m_s=20.0"])
    road = iso_road(config, np.random.RandomState(0))
    assert road.profile.end == pytest.approx(20.0 * 600 + 5.0)  # the drive plus the 5 m fade-in
    short = load_config(None, ["simulation.duration_s=1", "roads.iso.speed_m_s=20.0"])
    assert iso_road(short, np.random.RandomState(0)).profile.end == pytest.approx(1 / 0.011)  # the band's lowest line
    given = load_config(None, ["simulation.duration_s=1", "roads.iso.length_m=400"])
    assert iso_road(given, np.random.RandomState(0)).profile.end == pytest.approx(400.0)


def test_missing_csv_and_start_outside_the_profile(tmp_path):
    with pytest.raises(UserError, match=r"nope.csv: cannot read road profile"):
        read_profile_csv(tmp_path / "nope.csv")
    with pytest.raises(UserError, match=r"start_m 500.0 is outside the profile"):
        csv_road("configs/roads/example_profile.csv", 10.0, 500.0)


def test_csv_task_error_reaches_the_cli_as_one_line(tmp_path, capsys):
    from sim import run

    bad = tmp_path / "bad.csv"
    bad.write_text("0,0\n1\n")
    code = run.main(["--ctrl", "passive", "--road", "csv", "--set", f"roads.csv.path={bad}",
                     "--duration", "0.1", "--out", str(tmp_path / "out")])
    assert code == 2 and "line 2: 1 columns" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("text, message", [
    ("roads: {iso: {road_class: Z}}", r"roads.iso.road_class: 'Z' must be one of A, B, C"),
    ("roads: {iso: {n_min_cycles_m: 3.0}}", r"roads.iso.n_min_cycles_m: 3.0 must be < roads.iso.n_max_cycles_m"),
    ("roads: {iso: {n_max_cycles_m: 30}}", r"roads.iso.n_max_cycles_m: 30.0 must be > 0 and < 25"),
    ("roads: {iso: {length_m: 50}}", r"roads.iso.length_m: 50.0 must be at least 1 / roads.iso.n_min_cycles_m"),
    ("roads: {iso: {speed_m_s: 0}}", r"roads.iso.speed_m_s: 0.0 must be > 0"),
    ("roads: {bumps: {spacing_m: 0.5}}", r"roads.bumps.spacing_m: 0.5 must be at least roads.bumps.length_m"),
    ("roads: {bumps: {count: 0}}", r"roads.bumps.count: 0 must be >= 1"),
    ("roads: {chirp: {end_hz: -1}}", r"roads.chirp.end_hz: -1.0 must be > 0"),
    ("roads: {sine: {colour: red}}", r"roads.sine.colour: unknown key; allowed: amplitude_m, frequency_hz"),
    ("actuator: {bandwidth_hz: 0}", r"actuator.bandwidth_hz: 0.0 must be > 0"),
    ("actuator: {rate_limit_n_s: -1}", r"actuator.rate_limit_n_s: -1.0 must be > 0"),
    ("sensors: {body_acceleration_std_m_s2: -0.1}", r"sensors.body_acceleration_std_m_s2: -0.1 must be >= 0"),
    ("run: {road: gravel}", r"run.road: 'gravel' must be one of step, bump, iso, sine, chirp, bumps, csv"),
], ids=lambda v: v[:36])
def test_bad_road_and_realism_values_are_one_line_errors(tmp_path, text, message):
    path = tmp_path / "config.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message) as caught:
        load_config(path)
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize("waviness", [1.5, 2.0, 3.0], ids=["w1.5", "w2", "w3"])
def test_iso_task_road_psd_slope_follows_the_configured_waviness(waviness):
    # Through the task a user loads (sim.load("iso")): the road the physics drives, sampled every
    # 1 cm of distance, has a Welch PSD whose log-log slope over the band is -w (Gd ~ n^-w, ISO 8608).
    config = load_config(overrides=["simulation.duration_s=100", "roads.iso.speed_m_s=20.0",
                                    f"roads.iso.waviness={waviness}"])
    env = sim.load("iso", {"config": config, "random": 4})
    env.reset()
    road = env.physics.road
    x = np.arange(10.0, 2000.0, 0.01)  # past the 5 m fade-in
    heights = road.height(x / 20.0)
    n, psd = signal.welch(heights, fs=100.0, nperseg=2**14)  # 164 m segments
    band = (n >= 0.05) & (n <= 2.0)
    slope = np.polyfit(np.log(n[band]), np.log(psd[band]), 1)[0]
    assert slope == pytest.approx(-waviness, abs=0.15), slope
    # and the level at n0 = 0.1 cycles/m is class C's Gd(n0) = 256e-6 m^3, whatever w
    near = (n > 0.08) & (n < 0.125)
    assert np.mean(psd[near] * (n[near] / 0.1) ** waviness) == pytest.approx(256e-6, rel=0.25)


def _scipy_profile(road_class, length, random, fade_in):
    """sinusoid_profile as it was written before its lean path: scipy's CubicHermiteSpline, the ramp over
    every node (the reference of the test below)."""
    import math

    from scipy.interpolate import CubicHermiteSpline

    from sim.roads.iso8608 import _slope_spectrum

    nodes = int(round(length / 0.01))
    k = np.arange(int(math.ceil(0.011 * length - 1e-9)), int(math.floor(2.83 * length + 1e-9)) + 1)
    k = k[k > 0]
    spectrum = np.zeros(nodes, dtype=complex)
    spectrum[k] = np.sqrt(2.0 * iso_psd_m3(k / length, road_class) / length) * np.exp(
        1j * random.uniform(0.0, 2.0 * math.pi, size=len(k)))
    values = np.fft.ifft(spectrum).real * nodes
    slopes = np.fft.ifft(_slope_spectrum(spectrum, k, length)).real * nodes
    x = np.arange(nodes + 1) * (length / nodes)
    values, slopes = np.append(values, values[0]), np.append(slopes, slopes[0])
    if fade_in > 0:
        s = np.clip(x / fade_in, 0.0, 1.0)
        ramp = 0.5 * (1.0 - np.cos(math.pi * s))
        ramp_slope = np.where(s < 1.0, 0.5 * math.pi * np.sin(math.pi * s) / fade_in, 0.0)
        values, slopes = ramp * values, ramp * slopes + ramp_slope * values
        values[-1], slopes[-1] = values[0], slopes[0]
    return x, CubicHermiteSpline(x, values, slopes).c


@pytest.mark.parametrize("seed, length, fade_in", [(0, 100.0, 5.0), (1, 135.0, 5.0), (2, 91.0, 0.0),
                                                   (3, 117.0, 2.5), (4, 100.0, 150.0), (5, 3.0, 5.0)])
def test_profile_is_the_scipy_hermite_bit_for_bit(seed, length, fade_in):
    """The lean profile (the Hermite's coefficients computed here, the fade-in's ramp over its own nodes
    alone) gives scipy's CubicHermiteSpline of the ramp over every node bit for bit: the same roads."""
    x, reference = _scipy_profile("C", length, np.random.RandomState(seed), fade_in)
    profile = sinusoid_profile(lambda n: iso_psd_m3(n, "C"), (0.011, 2.83), length, np.random.RandomState(seed),
                               0.01, fade_in)
    assert np.array_equal(profile.breaks, x)
    for row, name in zip(reference, ("c3", "c2", "c1", "c0")):
        assert getattr(profile, name).tobytes() == row.tobytes(), name
