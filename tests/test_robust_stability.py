"""sim.analysis.robust_stability (issue 23): the exact stability of each designed controller on a sweep's plants,
held against MuJoCo: where the sampled loop's spectral radius says a mode grows, the simulation grows at that rate."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest

from sim.analysis import robust_stability as rs
from sim.analysis.frequency import sampled_loop_radius
from sim.analysis.frequency_plant import linearise_config
from sim.batch.sweep import load_sweep
from sim.suite.fast_episode import run_fast_episode


@pytest.fixture(scope="module")
def plants():
    return {(run.plant_group, run.draw): run for run in rs.plants(load_sweep(rs.DEFAULT_SWEEP))}


def _rate(run, controller):
    """The exact growth rate of the slowest mode, 1/s (> 0: it grows)."""
    radius = sampled_loop_radius(linearise_config(run.config, "quarter_bus"), rs._form(run, controller))
    return math.log(radius) / run.config.simulation.control_period_s


# pi's mode grows at ~0.1 /s: 90 s of simulated time, about 2.2 s of CPU (slow); hinf's, ~1 /s, in 12 s.
@pytest.mark.parametrize("controller", ["hinf", pytest.param("pi", marks=pytest.mark.slow)])
def test_a_growing_mode_grows_in_mujoco_at_the_exact_rate(plants, controller):
    """The softer spring (k1 -20 %) under hinf, a Monte Carlo plant under the paper's PI: the sampled loop
    is unstable, and the unlimited-force MuJoCo run after the step grows at that rate (to 2 %)."""
    run = plants[("k1 +/-20 %", 0)] if controller == "hinf" else plants[("monte carlo", 38)]
    rate = _rate(run, controller)
    assert rate > 0.0
    span = 4.0 if controller == "hinf" else 30.0  # a rate of ~1 /s, and of ~0.1 /s
    config = run.config.replace(simulation=dataclasses.replace(run.config.simulation, duration_s=3 * span),
                                actuator=dataclasses.replace(run.config.actuator, force_limit_n=None))
    with np.errstate(all="ignore"):
        trace = run_fast_episode(config, controller, "step", 0).trace
    travel = np.abs(trace.Y1 - trace.Y2)
    k = round(span / config.simulation.control_period_s)
    window = 2000  # the envelope over 2 s, so that the step's decaying modes are gone by then
    simulated = math.log(travel[-window:].max() / travel[2 * k - window:2 * k].max()) / span
    print(f"{controller}: exact {rate:.4f} /s, MuJoCo {simulated:.4f} /s")
    assert simulated == pytest.approx(rate, rel=0.02)


def test_the_nominal_plant_holds_every_design(plants):
    nominal = plants[("nominal", 0)]
    for controller in ("hinf", "h2", "pi", "lqr", "pid"):
        assert _rate(nominal, controller) < 0.0, controller


@pytest.mark.slow  # 88 plants linearised in MuJoCo, about 4 s of CPU (pyproject.toml markers)
def test_lqr_holds_every_plant():
    sweep = load_sweep(rs.DEFAULT_SWEEP)
    result = rs.check(sweep, "lqr")
    assert result["stable"] == result["plants"] == 88


def test_the_preset_reaches_the_controller(plants):
    run = plants[("k1 +/-20 %", 0)]
    radii = {p: sampled_loop_radius(linearise_config(run.config, "quarter_bus"),
                                    rs._form(run, "hinf", p)) for p in rs.PRESETS}
    assert len(set(radii.values())) == 3


def test_a_missing_sweep_is_one_line_and_exit_2():
    done = subprocess.run([sys.executable, "-m", "sim.analysis.robust_stability", "--sweep", "no/such.yaml"],
                          capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 2 and done.stdout == "" and "Traceback" not in done.stderr
    assert done.stderr.count("\n") == 1 and "no/such.yaml" in done.stderr
