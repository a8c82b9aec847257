"""The MuJoCo bus on an ISO road matches the linear model's exact stationary RMS (Lyapunov) within 2 %."""

import numpy as np
import pytest
from scipy import integrate

from sim import lyapunov
from sim.config import load_config
from sim.roads.iso8608 import class_gd_m3

CONFIG = load_config(None, ["actuator.force_limit_n=null"])
ROAD = lyapunov.ShapingFilter(class_gd_m3("C"), 20.0)
LENGTH_M = 1000.0  # one 50 s road period: the mean square over it has no sampling noise


def test_the_filtered_noise_has_the_iso_psd_inside_its_band():
    n = np.array([0.1, 0.3, 1.0])
    assert ROAD.spatial_psd_m3(0.1) == pytest.approx(256e-6, rel=0.02)  # class C at n0
    np.testing.assert_allclose(ROAD.spatial_psd_m3(n) * n**2, 256e-6 * 0.01, rtol=0.15)


def test_lyapunov_variance_of_the_road_is_the_integral_of_its_psd():
    gain = np.zeros(4)
    m, g, _ = lyapunov._augmented(CONFIG.plant, gain, ROAD)  # noqa: SLF001
    from scipy import linalg

    covariance = linalg.solve_continuous_lyapunov(m, -np.outer(g, g))
    integral = sum(integrate.quad(ROAD.spatial_psd_m3, lo, hi, limit=200)[0]
                   for lo, hi in [(0, 0.011), (0.011, 0.1), (0.1, 2.83), (2.83, 100), (100, np.inf)])
    assert covariance[5, 5] == pytest.approx(integral, rel=1e-6)


@pytest.mark.parametrize("name", ["passive", "skyhook", "lqr"])
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_simulated_rms_matches_the_stationary_values_within_2_percent(name):
    gain = lyapunov.feedback_gain(name, dict(CONFIG.controllers.get(name) or {}))
    exact = lyapunov.stationary_rms(CONFIG.plant, gain, ROAD)
    simulated = lyapunov.simulate_rms(CONFIG, name, ROAD, LENGTH_M, settle_s=40.0 if name == "passive" else 10.0)
    for output in lyapunov.OUTPUTS:
        assert simulated[output] == pytest.approx(exact[output], rel=0.02), output
    # What the finite sum of sinusoids gives exactly, against the Lyapunov integral:
    finite = lyapunov.sum_rms(CONFIG.plant, gain, ROAD, LENGTH_M)
    for output in lyapunov.OUTPUTS:
        assert finite[output] == pytest.approx(exact[output], rel=0.002), output


def test_a_saturating_or_nonlinear_controller_is_refused():
    with pytest.raises(ValueError, match="'nn' is not a linear state feedback"):
        lyapunov.feedback_gain("nn", {})


def test_the_generated_roads_table_says_when_a_1_khz_loop_is_unstable(capsys):
    """PD with kd = 1e6 N s/m is stable in continuous time but not at 1 kHz (spectral radius 2.49): its row says
    so instead of a finite 'exact' RMS that no run reaches (the runs diverge)."""
    import argparse

    from sim.config import load_config

    config = load_config(None, ["actuator.force_limit_n=null", "controllers.pd.kd=1000000"])
    lyapunov._print_generated_road(argparse.Namespace(road_class="C", speed=20.0, ctrl=["pd", "passive"]), config)  # noqa: SLF001
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| pd") or line.startswith("| passive")]
    assert rows[0] == "| pd | - | 1 kHz unstable | - | - | - |" and len(rows) == 1 + 4
