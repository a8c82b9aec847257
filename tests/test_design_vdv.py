"""VDV on a stationary ISO road (docs/design.md): for a Gaussian stationary response E[integral of a_w^4 dt]
= 3 sigma^4 T, so a T-second run's VDV is about (3 T)^(1/4) times the exact Wk RMS: a monotone function of
the Wk RMS, hence not a separate design objective there (transient VDV, bump and pothole: simulation only)."""

import math

import pytest

from sim.config import load_config
from sim.design import exact as ex
from sim.design.families import FAMILIES, Context
from sim.suite.fast_episode import run_fast_episode

SECONDS = 120.0


@pytest.mark.parametrize("controller", ["skyhook", "pid"])
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_a_runs_vdv_is_the_gaussian_value_of_the_exact_wk_rms(controller):
    """Measured (one 120-s run each, seed 0): skyhook +0.32 %, PID -0.48 % from (3 T)^(1/4) x the exact Wk RMS (the
    lightly damped passive bus, not tested here: -4.4 % and +2.0 % on seeds 0 and 1, its narrow band's fourth
    moment converging slowly, and its start-up transient)."""
    config = load_config(None, ["run.road=iso", f"simulation.duration_s={SECONDS}"])
    spec = FAMILIES[controller]
    exact = Context.of(config).evaluate(spec, spec.defaults(config), [ex.Road("C", 20.0)])[0]["wk_rms_body_acc_m_s2"]
    vdv = run_fast_episode(config, controller, "iso", 0).metrics["vdv_m_s1_75"]
    gaussian = (3.0 * SECONDS) ** 0.25 * exact
    print(f"{controller}: VDV {vdv:.4f} m/s^1.75, (3 T)^(1/4) x exact Wk RMS {gaussian:.4f} ({vdv / gaussian - 1:+.2%})")
    assert vdv == pytest.approx(gaussian, rel=0.02)
    assert not math.isclose(vdv, (2.0 * SECONDS) ** 0.25 * exact, rel_tol=0.05)  # the factor 3 is what holds
