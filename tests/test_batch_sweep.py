"""Sweep files: expansion, stable run ids, and a one-line error with exit code 2 for each bad file."""

import textwrap

import numpy as np
import pytest
import yaml

from sim.batch import __main__ as batch
from sim.batch import sweep
from sim.errors import ConfigError

_GOOD = """
duration_s: 0.2
controllers: [passive, pid]
roads: {step: {height_m: [0.05, 0.1]}, bump: {}}
seeds: [0, 1]
plants:
  - name: nominal
  - name: m1
    m1: {values: [-0.2, 0.2]}
  - name: grid
    k2: {grid: [400000, 600000, 2], relative: false}
  - name: mc
    draws: 4
    seed: 3
    c1: {uniform: [-0.2, 0.2]}
    m2: {normal: [0.0, 0.05]}
"""


def _write(tmp_path, text, name="sweep.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_the_product_of_the_file_is_the_set_of_runs(tmp_path):
    result = sweep.load_sweep(_write(tmp_path, _GOOD))
    plants = 1 + 2 + 2 + 4
    assert len(result.runs) == 2 * 3 * 2 * plants
    assert result.swept_parameters == ("m1", "m2", "k2", "c1")
    first = result.runs[0]
    assert (first.controller, first.road, first.seed, first.plant_group) == ("passive", "step", 0, "nominal")
    assert first.config.simulation.duration_s == 0.2
    m1 = sorted(r.config.plant.m1 for r in result.runs if r.plant_group == "m1")
    assert m1[0] == pytest.approx(2000.0) and m1[-1] == pytest.approx(3000.0)
    k2 = sorted({r.config.plant.k2 for r in result.runs if r.plant_group == "grid"})
    assert k2 == [400000.0, 600000.0]
    heights = {r.config.roads.step.height_m for r in result.runs if r.road == "step"}
    assert heights == {0.05, 0.1}


def test_run_ids_are_stable_and_depend_on_every_decisive_parameter(tmp_path):
    once = sweep.load_sweep(_write(tmp_path, _GOOD))
    again = sweep.load_sweep(_write(tmp_path, _GOOD, "copy.yaml"))
    assert [r.run_id for r in once.runs] == [r.run_id for r in again.runs]
    assert once.sweep_id == again.sweep_id
    assert len({r.run_id for r in once.runs}) == len(once.runs)
    changed = sweep.load_sweep(_write(tmp_path, _GOOD.replace("seed: 3", "seed: 4"), "other.yaml"))
    mc = lambda s: [r.run_id for r in s.runs if r.plant_group == "mc"]  # noqa: E731
    assert set(mc(changed)).isdisjoint(mc(once))
    assert [r.run_id for r in changed.runs if r.plant_group == "nominal"] == \
        [r.run_id for r in once.runs if r.plant_group == "nominal"]


def test_chunks_share_a_batched_model_only_between_runs_that_differ_in_their_plant(tmp_path):
    runs = sweep.load_sweep(_write(tmp_path, _GOOD)).runs
    items = sweep.chunks(runs, batched_size=4, single_size=2)
    assert sorted(r.index for chunk in items for r in chunk) == list(range(len(runs)))
    for chunk in items:
        assert len(chunk) <= 4
        assert len({r.batch_key() for r in chunk}) == 1
    assert sweep.chunks(runs, 4, 2) == items  # deterministic


_BAD = {
    "unknown-top-key": ("controllers: [pid]\nspeed: 3\n", r"speed: unknown key; allowed: description"),
    "unknown-parameter": ("controllers: [pid]\nplants:\n  - {m3: {values: [0.1]}}\n",
                          r"plants\[0\]\.m3: unknown key; allowed: name, draws, seed, m1"),
    "unknown-controller": ("controllers: [pid, fuzzy]\n", r"controllers\[1\]: 'fuzzy' is not a registered"),
    "unknown-road": ("controllers: [pid]\nroads: {cobbles: {}}\n", r"roads\.cobbles: unknown key"),
    "unknown-road-key": ("controllers: [pid]\nroads: {step: {width_m: 1}}\n", r"roads\.step\.width_m: unknown key"),
    "bad-road-value": ("controllers: [pid]\nroads: {step: {rise_time_s: [0.02, -1]}}\n",
                       r"roads\.step\.rise_time_s: -1\.0 must be > 0"),
    "negative-uniform": ("controllers: [pid]\nplants:\n  - {draws: 3, m1: {uniform: [0.2, -0.2]}}\n",
                         r"plants\[0\]\.m1\.uniform: \[0\.2, -0\.2\] is an empty or negative range"),
    "negative-grid": ("controllers: [pid]\nplants:\n  - {k1: {grid: [0.2, -0.2, 3]}}\n",
                      r"plants\[0\]\.k1\.grid: \[0\.2, -0\.2, 3\] is a negative range"),
    "empty-grid": ("controllers: [pid]\nplants:\n  - {k1: {grid: [-0.2, 0.2, 0]}}\n",
                   r"plants\[0\]\.k1\.grid count: 0 must be an integer >= 1"),
    "empty-values": ("controllers: [pid]\nplants:\n  - {c1: {values: []}}\n",
                     r"plants\[0\]\.c1\.values: \[\] must be a non-empty list"),
    "negative-std": ("controllers: [pid]\nplants:\n  - {draws: 2, c1: {normal: [0, -0.1]}}\n",
                     r"plants\[0\]\.c1\.normal: \[0, -0\.1\] needs a standard deviation > 0"),
    "non-positive-plant": ("controllers: [pid]\nplants:\n  - {m1: {values: [-1.5]}}\n",
                           r"plants\[0\]\.m1: -1250\.0 must be > 0"),
    "draws-missing": ("controllers: [pid]\nplants:\n  - {m1: {uniform: [-0.1, 0.1]}}\n",
                      r"plants\[0\]\.draws: missing"),
    "two-kinds": ("controllers: [pid]\nplants:\n  - {m1: {values: [0.1], grid: [0, 1, 2]}}\n",
                  r"must give exactly one of values, grid, uniform, normal"),
    "empty-controllers": ("controllers: []\n", r"controllers: \[\] must be a non-empty list"),
    "empty-plants": ("controllers: [pid]\nplants: []\n", r"plants: \[\] must be a non-empty list"),
    "empty-roads": ("controllers: [pid]\nroads: {}\n", r"roads: \{\} must name at least one road"),
    "empty-seeds": ("controllers: [pid]\nseeds: []\n", r"seeds: \[\] must be a non-empty list"),
    "negative-duration": ("controllers: [pid]\nduration_s: -1\n", r"duration_s: -1 must be > 0"),
    "missing-controllers": ("roads: {step: {}}\n", r"controllers: missing"),
    "missing-base": ("controllers: [pid]\nbase_config: nowhere.yaml\n", r"base_config: 'nowhere.yaml' is not a file"),
    "duplicate-runs": ("controllers: [pid]\nplants:\n  - {name: a}\n  - {name: b}\n", r"appears more than once"),
}


@pytest.mark.parametrize("text, message", list(_BAD.values()), ids=list(_BAD))
def test_a_bad_sweep_file_is_one_line_and_exit_code_2_before_any_work(tmp_path, capsys, text, message):
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError, match=message):
        sweep.load_sweep(path)
    out = tmp_path / "out"
    assert batch.main([str(path), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("python -m sim.batch: error: ") and str(path) in err
    assert not out.exists()


def test_an_unreachable_scheduler_is_one_line_and_exit_code_2_before_any_work(tmp_path, capsys):
    path = _write(tmp_path, "controllers: [pid]\nduration_s: 0.1\n")
    out = tmp_path / "out"
    assert batch.main([str(path), "--out", str(out), "--scheduler", "tcp://127.0.0.1:9", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "--scheduler 'tcp://127.0.0.1:9': cannot connect to the scheduler at 127.0.0.1:9" in err
    assert not out.exists()


@pytest.mark.parametrize("argv, message", [
    (["--workers", "0"], "--workers 0: must be >= 1"),
    (["--chunk-size", "0"], "--chunk-size 0: must be >= 1"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:9"], "--workers and --scheduler exclude each other"),
], ids=["workers", "chunk-size", "workers-and-scheduler"])
def test_bad_options_are_one_line_and_exit_code_2(tmp_path, capsys, argv, message):
    path = _write(tmp_path, "controllers: [pid]\nduration_s: 0.1\n")
    assert batch.main([str(path), "--out", str(tmp_path / "out"), *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


def test_run_ids_change_with_the_contents_of_the_files_a_run_reads(tmp_path):
    profile = tmp_path / "road.csv"
    profile.write_text("0,0\n1,0.01\n2,0.02\n3,0\n4,0\n")
    path = tmp_path / "sweep.yaml"
    path.write_text(textwrap.dedent(f"""
        duration_s: 0.1
        controllers: [passive]
        roads: {{csv: {{path: {str(profile)!r}}}}}
        plants: [{{name: nominal}}]
    """))
    first = sweep.load_sweep(path).runs[0].run_id
    assert sweep.load_sweep(path).runs[0].run_id == first  # stable
    profile.write_text("0,0\n1,0.02\n2,0.04\n3,0\n4,0\n")  # same path, other road
    assert sweep.load_sweep(path).runs[0].run_id != first


def test_run_ids_include_the_sensor_settings(tmp_path):
    ids = []
    for noise in ("0.0", "0.001"):
        base = tmp_path / f"base-{noise}.yaml"
        base.write_text(f"sensors: {{suspension_deflection_std_m: {noise}}}\n")
        path = tmp_path / f"sweep-{noise}.yaml"
        path.write_text(textwrap.dedent(f"""
            base_config: {str(base)!r}
            duration_s: 0.1
            controllers: [pid]
            roads: {{step: {{}}}}
            plants: [{{name: nominal}}]
        """))
        ids.append(sweep.load_sweep(path).runs[0].run_id)
    assert ids[0] != ids[1]  # a noisy sensor is another run


def test_a_grid_that_holds_the_nominal_plant_is_refused_naming_that_group():
    """docs/batch.md's old example: the base k2 is 500 000 N/m, so the grid's third point (draw 2) is the
    nominal group's plant; the message names the repeating group and draw, then the one it repeats."""
    text = ("controllers: [pid]\nplants:\n  - name: nominal\n"
            "  - name: tyre grid\n    k2: {grid: [400000, 600000, 5], relative: false}\n")
    with pytest.raises(ConfigError, match=r"run pid/step/seed 0/plant group 'tyre grid' draw 2 is identical "
                                          r"to run pid/step/seed 0/plant group 'nominal' draw 0"):
        sweep.expand(yaml.safe_load(text), "s.yaml")


def test_monte_carlo_draws_have_the_distributions_the_file_gives(tmp_path):
    # 2000 draws: c1 uniform in 350 x (1 + [-0.2, 0.2]) (std 350 x 0.4 / sqrt(12) = 40.4 N s/m) and
    # m2 normal about 320 kg with std 320 x 0.05 = 16 kg; the sample std is within 5 % of each
    # (the estimate's own spread is about 1.6 %, so over 3 of its standard deviations).
    text = """
    controllers: [passive]
    roads: {step: {}}
    plants:
      - name: mc
        draws: 2000
        seed: 5
        c1: {uniform: [-0.2, 0.2]}
        m2: {normal: [0.0, 0.05]}
    """
    runs = sweep.load_sweep(_write(tmp_path, text)).runs
    c1 = np.array([r.config.plant.c1 for r in runs])
    m2 = np.array([r.config.plant.m2 for r in runs])
    assert len(runs) == 2000 and 280.0 <= c1.min() < 285.0 and 415.0 < c1.max() <= 420.0
    assert np.std(c1) == pytest.approx(350 * 0.4 / np.sqrt(12), rel=0.05)
    assert np.mean(m2) == pytest.approx(320.0, abs=3 * 16 / np.sqrt(2000))
    assert np.std(m2) == pytest.approx(16.0, rel=0.05)
