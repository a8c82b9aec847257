"""Test set-up: offscreen rendering backend, set here rather than at import time of the project."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
