"""Real clients of the Gymnasium environments: a headless import, Stable-Baselines3, rendering, RecordVideo."""

import os
import subprocess
import sys

import pytest


@pytest.mark.parametrize("module", ["sim.envs", "sim.suite.bus_tasks", "sim.suite.tasks"])
def test_import_on_a_headless_machine_prints_nothing(module):
    # No display and no MUJOCO_GL: dm_control then probes GLFW at import, which warned on stderr.
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL")}
    result = subprocess.run([sys.executable, "-c", f"import {module}"], capture_output=True, text=True, env=env,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""
