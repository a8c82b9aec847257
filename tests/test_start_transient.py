"""bench/start_transient.py (issue 22): a bus run against the 1 kHz loop's steady state on the same road and window."""

import pathlib
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

import start_transient  # noqa: E402


def test_the_steady_state_is_the_lines_at_the_samples():
    k, period = np.array([3, 7]), 50
    lines = np.array([0.5 * np.exp(0.3j), 2.0 * np.exp(-1.1j)])
    n = np.arange(-60, 60)
    expected = sum(abs(c) * np.cos(2 * np.pi * kk * n / period + np.angle(c)) for c, kk in zip(lines, k))
    assert np.allclose(start_transient.steady_state(lines, k, period, n), expected, rtol=0, atol=1e-12)


def test_a_stiff_skyhooks_run_is_the_steady_state_once_its_start_has_died_out():
    """Half bus, skyhook at c_sky = 1e6 N s/m, a 20-s run: the whole run's worst seat falls short (the start), from
    2 s on it is the loop's steady state on that window to 0.01 %; the road is its lines to the spline's accuracy."""
    from sim.config import load_config

    common = ["run.vehicle=half_bus", "simulation.duration_s=20", "controllers.skyhook.c_sky=1000000"]
    gaps, road = start_transient.seed_gaps(load_config(None, common),
                                           load_config(None, [*common, "actuator.force_limit_n=null"]), "skyhook", 0)
    assert road < 1e-8
    assert gaps[0.0][0] < -0.5 and abs(gaps[2.0][0]) < 0.01 and abs(gaps[10.0][0]) < 0.01


def test_a_preview_lqrs_steady_state_has_its_feed_forward():
    """preview_lqr with a 2-m scan on the half bus (10 s): from 5 s on the run is the steady state of the loop
    with the scan's feed-forward (without it the bench read a 23 % 'start transient' that was the preview's)."""
    from sim.config import load_config

    common = ["run.vehicle=half_bus", "simulation.duration_s=10", "preview.range_m=2.0"]
    gaps, _ = start_transient.seed_gaps(load_config(None, common),
                                        load_config(None, [*common, "actuator.force_limit_n=null"]), "preview_lqr", 0)
    assert abs(gaps[5.0][0]) < 0.01 and abs(gaps[5.0][1]) < 0.01, gaps[5.0]


@pytest.mark.parametrize("argv, named", [(["--ctrl", "sa_skyhook"], "--ctrl 'sa_skyhook'"), (["--seeds", "0"], "--seeds 0"),
                                         (["--set", "roads.iso.speed_m_s=7.3"], "whole number")])
def test_bad_input_is_one_line_and_exit_2(argv, named, capsys):
    assert start_transient.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and named in err and "Traceback" not in err
