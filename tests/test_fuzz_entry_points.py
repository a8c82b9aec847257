"""Property-based fuzzing of every entry point (issue 9): generated configs, sweep files, CSV
roads, option values and plugin behaviours; for every one the contract of
``tests/fuzz_support.check_contract`` holds (exit 0/1/2, at most one stderr line on 1 and 2, no
traceback, nothing left in the output folder on 2, files outside it untouched).

Bounded so that the whole module stays within a minute in CI: ``QB_FUZZ_EXAMPLES`` scales every
test's examples (default 1.0, the same examples every run; ``QB_FUZZ_RANDOM=1`` draws new ones);
``python tests/fuzz_long.py`` runs the same properties for longer, with new examples each time.
"""

import os
import pathlib
import tempfile

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests import fuzz_support as fz

# slow too: the module costs about 90 s of CPU (each property 2 to 19 s); the fast tier keeps the
# hand-written one-line-error cases of tests/test_no_tracebacks.py for the same entry points
pytestmark = [pytest.mark.fuzz, pytest.mark.slow]

SCALE = float(os.environ.get("QB_FUZZ_EXAMPLES", "1"))
# CI (scale 1) draws the same examples every run, so that its time is the same every run;
# a larger scale (tests/fuzz_long.py) draws new ones each time.
DERANDOMIZE = SCALE <= 1 and not os.environ.get("QB_FUZZ_RANDOM")


def bounded(examples: int):
    return settings(max_examples=max(1, round(examples * SCALE)), deadline=None, database=None,
                    derandomize=DERANDOMIZE,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                           HealthCheck.filter_too_much, HealthCheck.data_too_large])


@pytest.fixture(scope="module")
def sandbox():
    with tempfile.TemporaryDirectory(prefix="qb-fuzz-") as folder:
        previous = os.getcwd()
        os.chdir(folder)  # default outputs (runs/...) would land here, and be seen
        try:
            yield pathlib.Path(folder)
        finally:
            os.chdir(previous)


SHORT = ["--duration", "0.05"]


@bounded(80)
@given(text=fz.config_texts(), overrides=fz.set_options())
def test_sim_run_on_generated_configs_and_set_options(sandbox, text, overrides):
    config = fz.write(sandbox, "config.yaml", text)
    out = fz.fresh(sandbox, "out")
    fz.check_contract("sim.run", ["--config", str(config), *overrides, *SHORT, "--out", str(out)], sandbox, out)


@bounded(60)
@given(ctrl=st.one_of(st.sampled_from(["pid", "passive", "lqr", "all", "bogus", ""]), st.text(max_size=6)),
       road=st.one_of(st.sampled_from(["step", "bump", "iso", "sine", "chirp", "bumps", "csv", "gravel"]),
                      st.text(max_size=6)),
       duration=fz.number_text(cheap_max=0.1), seed=fz.seed_text())
def test_sim_run_on_generated_options(sandbox, ctrl, road, duration, seed):
    out = fz.fresh(sandbox, "out")
    fz.check_contract("sim.run", ["--ctrl", ctrl, "--road", road, "--duration", duration, "--seed", seed,
                                  "--set", "roads.iso.length_m=60.0", "--out", str(out)], sandbox, out)


@bounded(50)
@given(text=fz.csv_texts(), speed=fz.number_text(cheap_max=30.0))
def test_sim_run_on_generated_csv_roads(sandbox, text, speed):
    road = fz.write(sandbox, "road.csv", text)
    out = fz.fresh(sandbox, "out")
    fz.check_contract("sim.run", ["--road", "csv", "--set", f"roads.csv.path={road}", "--set",
                                  f"roads.csv.speed_m_s={speed}", *SHORT, "--out", str(out)], sandbox, out)


@bounded(50)
@given(plugin=fz.plugin_sources())
def test_sim_run_on_generated_plugin_controllers(sandbox, plugin):
    name, source = plugin
    path = fz.write(sandbox, f"{name}.py", source)
    out = fz.fresh(sandbox, "out")
    fz.check_contract("sim.run", ["--plugin", str(path), "--ctrl", name, *SHORT, "--out", str(out)], sandbox, out)


@bounded(40)
@given(text=fz.sweep_texts(), chunk=st.sampled_from(["1", "256", "0", "-3", "10" * 20, "x"]))
def test_sim_batch_on_generated_sweep_files(sandbox, text, chunk):
    sweep = fz.write(sandbox, "sweep.yaml", text)
    out = fz.fresh(sandbox, "out")
    fz.check_contract("sim.batch.__main__", [str(sweep), "--out", str(out), "--workers", "1", "--chunk-size", chunk,
                                             "--quiet", "--no-plots"], sandbox, out)


@bounded(30)
@given(episode=fz.number_text(cheap_max=0.05), iterations=st.one_of(
    st.integers(-5, 120).map(str), st.sampled_from(["0", "1" + "0" * 30, "x", ""])), seed=fz.seed_text())
def test_sim_train_on_generated_options(sandbox, episode, iterations, seed):
    out = fz.fresh(sandbox, "out")
    fz.check_contract("sim.train", ["--episode-s", episode, "--iterations", iterations, "--seed", seed, "--quiet",
                                    "--out", str(out) + ".pt"], sandbox, pathlib.Path(str(out) + ".pt"))


@bounded(10)
@given(module=st.sampled_from(["sim.compare", "sim.benchmark"]), duration=fz.number_text(cheap_max=0.02),
       seed=fz.seed_text(), text=fz.config_texts())
def test_sim_compare_and_benchmark_on_generated_options(sandbox, module, duration, seed, text):
    out = fz.fresh(sandbox, "out")
    extra = ["--no-robustness"] if module == "sim.compare" else \
        ["--ctrl", "pid", "--config", str(fz.write(sandbox, "config.yaml", text))]
    fz.check_contract(module, [*extra, "--duration", duration, "--seed", seed, "--out", str(out)], sandbox, out)


@bounded(30)
@given(road_class=st.one_of(st.sampled_from(list("ABCH") + ["Z", "", "AB"]), st.text(max_size=2)),
       speed=fz.number_text(cheap_max=30.0), length=fz.number_text(cheap_max=40.0),
       settle=fz.number_text(cheap_max=0.3),
       ctrl=st.sampled_from(["passive", "skyhook", "lqr", "pid", "nn", "bogus"]))
def test_sim_lyapunov_on_generated_options(sandbox, road_class, speed, length, settle, ctrl):
    fz.check_contract("sim.lyapunov", ["--class", road_class, "--speed", speed, "--length", length, "--settle", settle,
                                       "--ctrl", ctrl], sandbox, sandbox / "never")


@bounded(3)  # a valid config costs a whole validation (8.5 s): 10 examples took 86 s of a one-minute module
@given(text=fz.config_texts())
def test_sim_validate_on_generated_configs(sandbox, text):
    config = fz.write(sandbox, "config.yaml", text)  # the quarter bus: the bus tables take a minute each
    fz.check_contract("sim.validate", ["--config", str(config), "--vehicle", "quarter_bus"], sandbox,
                      sandbox / "never")


@bounded(16)
@given(module=st.sampled_from(["render.still", "render.compare"]), text=fz.config_texts(),
       time=fz.number_text(cheap_max=0.05), size=st.sampled_from(["64x64", "0x0", "100000x100000", "x", "64x"]))
def test_rendering_entry_points_on_generated_input(sandbox, module, text, time, size):
    config = fz.write(sandbox, "config.yaml", text)
    suffix = ".png" if module == "render.still" else ".mp4"
    out = pathlib.Path(str(fz.fresh(sandbox, "out")) + suffix)
    extra = ["--time", time] if module == "render.still" else ["--video-fps", "10"]
    fz.check_contract(module, ["--config", str(config), "--duration", "0.1", "--video-size", size, *extra,
                               "--out", str(out)], sandbox, out)


@bounded(20)
@given(fmin=fz.number_text(cheap_max=1.0), fmax=fz.number_text(cheap_max=50.0),
       points=st.one_of(st.integers(-3, 40).map(str), st.sampled_from(["1" + "0" * 12, "x", "2"])),
       ctrl=st.sampled_from(["passive", "skyhook,lqr", "pid", "nn", "", "bogus", "lqr,lqr"]),
       overrides=fz.set_options())
def test_sim_frequency_on_generated_options(sandbox, fmin, fmax, points, ctrl, overrides):
    out = fz.fresh(sandbox, "out")
    fz.check_contract("sim.frequency", ["--fmin", fmin, "--fmax", fmax, "--points", points, "--ctrl", ctrl,
                                        *overrides, "--out", str(out)], sandbox, out)
