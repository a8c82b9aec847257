"""The two-track ISO 8608 road of the half and full bus (sim.roads.two_track, task ``iso``).

The statistical checks estimate from generated tracks, as a measurement would: Welch's
method (Hann, 204.8-m segments, half overlap) on 1000-m tracks sampled every 5 cm, the
spectra averaged over 32 seeds, then summed over octave bands (centres 1/16 to 2 cycles/m).

Tolerances, from the spread of the estimate itself (measured: the standard deviation of an
8-seed average over 8 disjoint groups of seeds, /tmp/re12/explore2.py in the engineer's notes,
is at most 0.022 for a band's PSD ratio, 0.013 for rho and 0.016 for the coherence; a 32-seed
average has half that): each band's PSD within 5 % of the standard's (over 4 standard
deviations), the real coherence function rho within 0.03 and the magnitude-squared coherence
within 0.03 of the model's (over 4 standard deviations; the latter's positive bias, about
(1 - rho^2)^2 / (number of averages), is under 0.005 here).
"""

import re

import numpy as np
import pytest
from scipy import signal

from sim import run
from sim.config import load_config
from sim.roads.iso8608 import iso_psd_m3, iso_road
from sim.roads.two_track import coherence, two_track_profiles
from sim.suite.roads import vehicle_road

LENGTH_M, DX_M, SEEDS, SEGMENT = 1000.0, 0.05, 32, 4096
BANDS = 2.0 ** np.arange(-4, 2)


@pytest.fixture(scope="module")
def spectra():
    x = np.arange(int(LENGTH_M / DX_M)) * DX_M
    total = 0.0
    for seed in range(SEEDS):
        left, right = two_track_profiles("C", np.random.RandomState(seed), LENGTH_M, fade_in_m=0.0)
        zl, zr = left.values_slopes(x)[0], right.values_slopes(x)[0]
        f, pll = signal.welch(zl, fs=1 / DX_M, nperseg=SEGMENT)
        _, prr = signal.welch(zr, fs=1 / DX_M, nperseg=SEGMENT)
        _, plr = signal.csd(zl, zr, fs=1 / DX_M, nperseg=SEGMENT)
        total = total + np.array([pll, prr, plr]) / SEEDS
    return f, total


def _band(f, centre):
    return (f >= centre / np.sqrt(2)) & (f < centre * np.sqrt(2))


@pytest.mark.parametrize("centre", BANDS)
def test_each_track_has_the_class_spectrum_per_octave_band(spectra, centre):
    f, (pll, prr, _) = spectra
    band, df = _band(f, centre), f[1] - f[0]
    grid = np.linspace(f[band][0] - df / 2, f[band][-1] + df / 2, 4001)  # the span the band's bins cover
    model = np.trapezoid(iso_psd_m3(grid, "C"), grid)
    for psd in (pll, prr):
        assert psd[band].sum() * df / model == pytest.approx(1.0, abs=0.05)


@pytest.mark.parametrize("centre", BANDS)
def test_the_tracks_coherence_is_the_isotropic_models(spectra, centre):
    f, (pll, prr, plr) = spectra
    band = _band(f, centre)
    rho_model = coherence(f[band], "isotropic", 2.1)
    weights = iso_psd_m3(f[band], "C")
    rho = plr[band].real.sum() / np.sqrt(pll[band].sum() * prr[band].sum())
    assert rho == pytest.approx(np.sum(rho_model * weights) / np.sum(weights), abs=0.03)
    msc = np.abs(plr[band]) ** 2 / (pll[band] * prr[band])
    assert np.mean(msc) == pytest.approx(np.mean(rho_model**2), abs=0.03)


def test_isotropic_coherence_values():
    # w = 2: rho = x K1(x), x = 2 pi n B (Kamash & Robson 1978); 1 at n = 0, falling with n B.
    from scipy.special import kv
    n = np.array([0.0, 0.01, 0.1, 0.5])
    x = 2 * np.pi * n[1:] * 2.1
    assert coherence(n, "isotropic", 2.1) == pytest.approx(np.r_[1.0, x * kv(1, x)], rel=1e-12)
    assert coherence(0.1, "isotropic", 2.1) == pytest.approx(0.47731, abs=1e-5)
    # w = 3 (nu = 3/2): K_3/2 closed form gives rho = (1 + x) exp(-x).
    x = 2 * np.pi * 0.1 * 1.5
    assert coherence(0.1, "isotropic", 1.5, waviness=3.0) == pytest.approx((1 + x) * np.exp(-x), rel=1e-12)
    assert np.all(coherence([0.2, 0.3], "independent", 2.1) == 0) and np.all(coherence(0.2, "identical", 2.1) == 1)
    with pytest.raises(ValueError, match="coherence model 'ammon' must be one of isotropic"):
        coherence(0.1, "ammon", 2.1)


def test_each_track_holds_the_class_amplitudes_exactly_and_the_left_is_the_quarter_bus_road():
    left, right = two_track_profiles("D", np.random.RandomState(7), 500.0, fade_in_m=0.0)
    quarter = iso_road("D", 20.0, np.random.RandomState(7), 500.0, fade_in_m=0.0)
    assert all(np.array_equal(getattr(left, c), getattr(quarter.profile, c)) for c in ("c0", "c1", "c2", "c3"))
    k = np.arange(1, 1416)
    lines = k[(k / 500.0 >= 0.011) & (k / 500.0 <= 2.83)]
    expected = np.sqrt(2 * iso_psd_m3(lines / 500.0, "D") / 500.0)
    for track in (left, right):
        spectrum = np.fft.fft(track.c0) / len(track.c0)
        assert 2 * np.abs(spectrum[lines]) == pytest.approx(expected, rel=1e-9)
        assert np.abs(np.delete(spectrum[: len(track.c0) // 2], lines)).max() < 1e-12 * expected.max()


def test_identical_gives_the_same_track_and_seeds_reproduce_bit_for_bit():
    left, right = two_track_profiles("C", np.random.RandomState(1), 200.0, model="identical")
    assert np.allclose(left.c0, right.c0, rtol=0, atol=1e-15)
    a = two_track_profiles("C", np.random.RandomState(2), 200.0)
    b = two_track_profiles("C", np.random.RandomState(2), 200.0)
    c = two_track_profiles("C", np.random.RandomState(3), 200.0)
    assert np.array_equal(a[1].c0, b[1].c0) and not np.array_equal(a[1].c0, c[1].c0)


def test_bus_road_delays_the_rear_wheels_and_keeps_the_fade_in():
    config = load_config(None, ["run.vehicle=full_bus", "simulation.duration_s=10"])
    road = vehicle_road(config, "iso", "full_bus", 5)
    delay = 6.0 / 20.0  # wheelbase / speed
    t = np.linspace(0.0, 9.0, 901)
    heights = road.height(t)
    late = road.height(t + delay)
    # (t + d) - d differs from t by rounding only
    assert np.allclose(late[:, 2:], heights[:, :2], rtol=0, atol=1e-12)
    assert np.all(road.height(np.array([0.0, delay]))[:, 2:] == 0.0)  # rear wheels start on level road
    assert np.all(np.abs(heights[t * 20.0 < 0.2, :2]) < 1e-4)  # inside the 5-m fade-in
    half = vehicle_road(load_config(None, ["run.vehicle=half_bus", "simulation.duration_s=10"]), "iso", "half_bus", 5)
    assert np.array_equal(half.height(t)[:, 0], heights[:, 0])  # the half bus: the same left track


@pytest.mark.parametrize("argv, message", [
    (["--set", "roads.iso.coherence_model=ammon"], r"roads.iso.coherence_model: 'ammon' must be one of isotropic, "
                                                   r"independent, identical"),
    (["--set", "roads.iso.coherence_separation_m=0"], r"roads.iso.coherence_separation_m: 0.0 must be > 0"),
    (["--set", "roads.iso.length_m=100", "--set", "bus.wheelbase_m=120", "--duration", "1"],
     r"bus.wheelbase_m: 120.0 m makes the rear wheels' delay \(6 s\) longer than the generated profile \(100 m"),
    (["--set", "roads.iso.length_m=100", "--duration", "6"], r"roads.iso.length_m: 100.0 m is shorter than the "
                                                             r"distance driven"),
], ids=["model", "separation", "delay", "length"])
def test_bad_input_is_one_line_and_exit_code_2_before_any_work(tmp_path, capsys, argv, message):
    out = tmp_path / "o"
    assert run.main(["--vehicle", "full_bus", "--road", "iso", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert re.search(message, err) and err.count("\n") == 1, err
    assert not out.exists()
