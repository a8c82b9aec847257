"""The equal-budget scan of sim.analysis.budget (issue 24): it matches the budget to its stated tolerance."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest

from sim.analysis import budget

SHORT_S = 1.0  # a 1-s bump run: the scan's logic, not the table's figures


@pytest.mark.slow  # ~5 s quiet, 11 s with the machine shared: some 60 short runs
def test_the_scan_finds_a_budget_set_by_known_gains_to_its_tolerance():
    """A target made by PD at 0.3 x its gains, run by hand with those gains written out: the scan must
    come back with a run within 1 % of it, whose gains, run again, give the figure it reports."""
    by_hand = budget.run("pd", "bump", (), ["controllers.pd.kp=37842.9", "controllers.pd.kd=85035.6"], SHORT_S)
    target = by_hand["rms_force"]
    match = budget.scan("pd", "bump", "rms_force", target, duration_s=SHORT_S)
    assert match.reached
    assert abs(match.metrics["rms_force"] / target - 1.0) <= budget.TOLERANCE
    again = budget.run("pd", "bump", (), budget.gain_overrides("pd", match.factor), SHORT_S)
    assert again["rms_force"] == match.metrics["rms_force"]
    assert match.factor == pytest.approx(0.3, rel=0.05)  # the force grows with the gains here


@pytest.mark.slow  # 51 short runs
def test_an_unreachable_budget_is_said_so_with_the_closest_run():
    match = budget.scan("skyhook", "bump", "rms_force", 1e6, duration_s=SHORT_S)  # 1 MN RMS under a 20 kN limit
    assert not match.reached and match.factor in budget.GRID and match.metrics is not None
    assert match.grid_range[1] < 2e4 and math.isfinite(match.grid_range[0])
    assert match.metrics["rms_force"] == match.grid_range[1]  # the closest to 1 MN is the largest


def test_the_gains_scale_by_the_factor():
    assert budget.gain_overrides("pid", 0.5) == ["controllers.pid.kp=63071.5", "controllers.pid.ki=83716.5",
                                                 "controllers.pid.kd=141726.0"]
    assert budget.gain_overrides("lqr", 2.0) == ["controllers.lqr.force_ref_n=10000.0"]


@pytest.mark.parametrize("argv", [["--road", "moon"], ["--vehicle", "half_bus"]])
def test_bad_input_is_one_line_and_exit_2_before_any_run(argv):
    done = subprocess.run([sys.executable, "-m", "sim.analysis.budget", *argv], capture_output=True, text=True,
                          timeout=60, check=False)
    assert done.returncode == 2 and done.stdout == "" and "Traceback" not in done.stderr
    assert done.stderr.count("\n") == 1 and argv[1] in done.stderr
