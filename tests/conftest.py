"""Test set-up: offscreen rendering backend, set here rather than at import time of the project."""

import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
# One BLAS (and OpenMP) thread per test process, set before numpy loads OpenBLAS: the suite's matrices are small,
# and OpenBLAS's threads spin on every call on a shared 2-core machine (tests/test_design_lq.py's 25 H-infinity
# syntheses: 11.5 s of CPU with its default threads, 0.95 s with one). pytest-xdist's workers are the suite's
# parallelism; the project's entry points do the same (sim/batch/__main__.py, sim/design/__main__.py).
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")


@pytest.fixture(autouse=True, scope="session")
def _sb3_logs_in_pytest_tmp(tmp_path_factory):
    """The tests that call SB3's PPO as a user would log where pytest cleans up, not in an SB3-<date> folder of
    the system's temp dir per run (SB3's default, even with verbose=0)."""
    os.environ["SB3_LOGDIR"] = str(tmp_path_factory.mktemp("sb3_logs"))


@pytest.fixture(autouse=True)
def _own_controller_registry(monkeypatch):
    """A controller a test registers (a plugin) is gone after it: a later ``--ctrl all`` must not meet it."""
    from controllers import registry

    monkeypatch.setattr(registry, "_CLASSES", dict(registry._CLASSES))
    monkeypatch.setattr(registry, "_LAZY", dict(registry._LAZY))  # importing nn moves it from here


def pytest_collection_modifyitems(config, items):
    """The slow tier first (a stable sort: each file's order kept). pytest-xdist hands the tests out in this
    order, so the long ones start on every core at once instead of last on one."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)


@pytest.fixture
def one_two_track_setup(monkeypatch):
    """sim.analysis.stationary's road set-up (its per-line solves of the bus, most of an exact value's CPU) computed
    once per (config, seed, controller) while the test runs: ``exact_seat_rms``, ``exact_corner_rms`` and
    ``exact_corner_power`` of one design each compute it whole, the same arrays, which all only read."""
    from sim.analysis import stationary, stationary_power

    solve, done = stationary.two_track_setup, {}

    def once(config, seed, controller):
        key = (id(config), seed, controller)
        if key not in done:
            done[key] = (config, solve(config, seed, controller))  # the config held: its id stays its own
        return done[key][1]

    monkeypatch.setattr(stationary, "two_track_setup", once)
    monkeypatch.setattr(stationary_power, "two_track_setup", once)


@pytest.fixture
def small_lq_sweep(monkeypatch):
    """tests/design_support.py's ``use_small_lq_sweep`` while the test runs."""
    from tests.design_support import use_small_lq_sweep

    use_small_lq_sweep(monkeypatch)
