"""Test set-up: offscreen rendering backend, set here rather than at import time of the project."""

import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(autouse=True)
def _own_controller_registry(monkeypatch):
    """A controller a test registers (a plugin) is gone after it: a later ``--ctrl all`` must not meet it."""
    from controllers import registry

    monkeypatch.setattr(registry, "_CLASSES", dict(registry._CLASSES))
    monkeypatch.setattr(registry, "_LAZY", dict(registry._LAZY))  # importing nn moves it from here
