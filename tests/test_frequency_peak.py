"""The body transmissibility peak that README and docs/beyond.md quote: located on the response, not
read off the frequency grid, and equal to the peak of Appendix A's two equations solved by hand."""

import math

import numpy as np
import pytest

from sim import frequency as entry
from sim.analysis import frequency as fr
from sim.config import load_config
from sim.suite.episode import build_controller

CONFIG = load_config(None, [])
PLANT = fr.linearise(CONFIG.plant)


def _appendix_a_peak(plant) -> tuple[float, float]:
    """|Y1/W| of m1 Y1'' = -k1 (Y1 - Y2) - c1 (Y1' - Y2'), m2 Y2'' = k1 (Y1 - Y2) + c1 (Y1' - Y2')
    + k2 (W - Y2) + c2 (W' - Y2'), solved at s = j w on a grid of 1e-7 Hz around the body mode."""
    f = np.arange(0.7, 1.0, 1e-7)
    s = 2j * math.pi * f
    a11 = plant.m1 * s**2 + plant.c1 * s + plant.k1
    a12 = -(plant.c1 * s + plant.k1)
    a22 = plant.m2 * s**2 + (plant.c1 + plant.c2) * s + plant.k1 + plant.k2
    road = plant.c2 * s + plant.k2
    y1 = -a12 * road / (a11 * a22 - a12 * a12)  # Cramer's rule on [[a11, a12], [a12, a22]] (Y1, Y2) = (0, road)
    k = int(np.argmax(np.abs(y1)))
    return float(f[k]), float(np.abs(y1[k]))


def test_the_passive_peak_is_appendix_as_peak_not_the_grids():
    form = fr.linear_form(build_controller(CONFIG, "passive"), sampled=True)
    peak_hz, peak = fr.transmissibility_peak(PLANT, form)
    expected_hz, expected = _appendix_a_peak(CONFIG.plant)
    assert peak == pytest.approx(expected, rel=1e-7) and peak_hz == pytest.approx(expected_hz, abs=1e-6)
    assert f"{peak:.4g}" == "24.34"  # README and docs/beyond.md
    grid = np.logspace(-1, 2, 400)  # sim.frequency's default grid: its largest point is 5 % low
    assert np.max(fr.body_transmissibility(PLANT, form, grid)) < 0.96 * peak


@pytest.mark.slow  # over ~1.5 s of CPU (pyproject.toml markers; measured warm, 2026-12-24)
def test_sim_frequency_prints_each_controllers_peak(tmp_path, capsys):
    assert entry.main(["--ctrl", "passive,skyhook", "--points", "20", "--out", str(tmp_path / "f")]) == 0
    printed = capsys.readouterr().out
    expected_hz, expected = _appendix_a_peak(CONFIG.plant)
    assert f"| passive | {expected:.4g} | {expected_hz:.4f} |" in printed
    skyhook = fr.linear_form(build_controller(CONFIG, "skyhook"), sampled=True)
    at_mode = fr.body_transmissibility(PLANT, skyhook, fr.resonances_hz(PLANT)["body"])[0]
    assert f"| {at_mode:.4g} |" in printed and f"{at_mode:.2f}" == "0.81"  # docs/beyond.md
