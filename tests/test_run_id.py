"""The run id is derived from the configuration's schema: every key that can change a result
changes it, each key listed as cosmetic has its reason and changes no result, and a sweep
resumed with another configuration in its folder is refused, never answered with old rows."""

import copy
import json
import math
import re
import textwrap

import pandas as pd
import pytest

import controllers
from sim import config as config_module
from sim.batch import __main__ as batch
from sim.batch import sweep
from sim.errors import ConfigError
from sim.suite.episode import run_episode

_BASES = {  # (vehicle, controller, road): the run whose id every key is changed against
    "quarter-pid-step": {"run": {"vehicle": "quarter_bus", "controller": "pid", "road": "step"}},
    "quarter-lqr-iso": {"run": {"vehicle": "quarter_bus", "controller": "lqr", "road": "iso"}},
    "full-pid-pothole": {"run": {"vehicle": "full_bus", "controller": "pid", "road": "pothole"}},
    # the rig reads two road sections: its own and the road it carries under every wheel
    "full-skyhook-rig-bump": {"run": {"vehicle": "full_bus", "controller": "skyhook", "road": "rig"},
                              "roads": {"rig": {"road": "bump"}}},
}


def _leaves(data, path=()):
    """Every (dotted path, value) of plain config data, lists entered by index."""
    if isinstance(data, dict):
        for key, value in data.items():
            yield from _leaves(value, (*path, key))
    elif isinstance(data, list) and data:
        for index, value in enumerate(data):
            yield from _leaves(value, (*path, index))
    else:
        yield path, data


def _candidates(value):
    """Other values for a leaf, tried in turn until the config accepts one."""
    if isinstance(value, bool):
        return [not value]
    if isinstance(value, int):
        return [value + 1, value - 1, value * 2]
    if isinstance(value, float):
        return [value * 1.5, value * 0.5, value + 0.5, value * 2.0, value + 1e-3, 0.1, 1.0] if value else [0.01, 0.5, 1.0]
    if value is None:
        return [5000.0, 10.0, 1.0, 0.01]
    if isinstance(value, str):
        return [value + " (changed)", value + "_changed"]
    if isinstance(value, list):  # an empty list
        return []
    raise AssertionError(f"no candidates for {value!r}")


def _set(data, path, value):
    data = copy.deepcopy(data)
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return data


def _changed_config(data, path, value):
    """A config with the leaf at ``path`` changed, and the new value; None when the config refuses
    every other value because the key does nothing for this vehicle (sim.config.VEHICLE_ONLY_KEYS):
    then no run of this vehicle can differ in it."""
    candidates, tried, vehicle_only = _candidates(value), {value}, False
    while candidates:
        candidate = candidates.pop(0)
        tried.add(candidate)
        try:
            return config_module.from_mapping(_set(data, path, candidate)), candidate
        except ConfigError as error:  # "must be one of a, b, c": the allowed words are candidates too
            vehicle_only = "does nothing for run.vehicle" in str(error)
            allowed = re.search(r"one of ([\w, ]+)", str(error))
            if isinstance(value, str) and allowed:
                candidates += [w for w in allowed.group(1).split(", ") if w not in tried and w not in candidates]
    if vehicle_only:
        return None, None
    raise AssertionError(f"{'.'.join(map(str, path))}: no other value of {value!r} is accepted; "
                         "add one to _candidates so the key's effect on the run id is checked")


def _cosmetic_reason(path, run, carried) -> str | None:
    """Why a key cannot change this run's result, or None when it can (``carried``: the road the
    rig carries, read on the rig only)."""
    if path[0] in sweep.COSMETIC:
        return sweep.COSMETIC[path[0]]
    if path[0] == "roads" and path[1] != run["road"] and not (run["road"] == "rig" and path[1] == carried):
        return "another road's section: only run.road's (and on the rig the carried road's) is read"
    if path[0] == "controllers" and path[1] != run["controller"]:
        return "another controller's section: only run.controller's is built"
    return None


@pytest.mark.parametrize("base", _BASES)
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_every_key_of_the_schema_changes_the_run_id_or_is_cosmetic_with_a_reason(base):
    data = config_module.merge(config_module.load_config(None, []).to_dict(), _BASES[base], "", "test")
    data["controllers"].setdefault("skyhook", {"c_sky": 1000.0})  # another controller's section
    original = config_module.from_mapping(data)
    reference = sweep.run_id(original)
    run = original.to_dict()["run"]
    decisive, cosmetic = [], []
    for path, value in _leaves(original.to_dict()):
        changed, candidate = _changed_config(data, path, value)
        name = ".".join(map(str, path))
        if changed is None:
            continue  # refused for this vehicle: its runs cannot differ in it
        now = changed.to_dict()
        reason = _cosmetic_reason(path, run if path[:1] != ("run",) else now["run"], now["roads"]["rig"]["road"])
        if reason is None:
            assert sweep.run_id(changed) != reference, f"{name}: {value!r} -> {candidate!r} keeps the run id"
            decisive.append(name)
        else:
            assert sweep.run_id(changed) == reference, f"{name} ({reason}) changes the run id"
            cosmetic.append(name)
    # The sections the old hand-written list left out for the quarter bus are in.
    bus = ("bus",) if run["vehicle"] != "quarter_bus" else ()  # the quarter bus refuses a bus section
    for section in ("nonlinear", "preview", "sensors", "actuator", "simulation", *bus):
        assert any(name.startswith(section + ".") for name in decisive), section
    assert any(name.startswith("roads.") for name in cosmetic)
    assert any(name.startswith("rl.") for name in cosmetic)


def test_the_cosmetic_rl_section_changes_no_result():
    base = config_module.load_config(None, ["simulation.duration_s=0.3", "run.road=bump"])
    data = base.to_dict()
    for path, value in _leaves(data["rl"], ("rl",)):
        data = config_module.from_mapping(_set(data, path, _candidates(value)[0])).to_dict()
    changed = config_module.from_mapping(data)
    assert changed.rl != base.rl
    first, second = run_episode(base, "pid"), run_episode(changed, "pid")
    assert first.ok and first.trace.to_csv() == second.trace.to_csv()
    assert json.dumps(first.metrics, default=repr) == json.dumps(second.metrics, default=repr)


def test_a_plugin_controller_s_source_is_part_of_its_run_id(tmp_path):
    module = tmp_path / "softer_sky.py"
    source = textwrap.dedent('''
        from dataclasses import dataclass
        from controllers import Controller, register

        @register("softer_sky_run_id")
        class SofterSky(Controller):
            @dataclass(frozen=True)
            class Params:
                c_sky: float = 4000.0
            def __call__(self, observation):
                return self.clip(-self.params.c_sky * observation["body_velocity"])
    ''')
    module.write_text(source)
    from sim.batch.execute import load_plugins, plugin_specs

    load_plugins(plugin_specs([str(module)]))
    config = config_module.load_config(None, ["run.controller=softer_sky_run_id"])
    before = sweep.run_id(config)
    module.write_text(source.replace("4000.0", "2000.0"))
    assert sweep.run_id(config) != before


_RESUME_SWEEP = """
duration_s: 0.6
controllers: [pid]
roads: {bump: {}}
"""


def test_a_sweep_resumed_with_another_plant_section_is_refused_not_answered(tmp_path, capsys):
    """The case of issue 20: the base config turns the tyre lift-off on; the folder holds the
    linear plant's row. The old run id left ``nonlinear`` out and resumed with that row."""
    linear = tmp_path / "linear.yaml"
    linear.write_text(textwrap.dedent(_RESUME_SWEEP))
    liftoff_config = tmp_path / "liftoff-config.yaml"
    liftoff_config.write_text("nonlinear: {tyre_liftoff: true}\n")
    liftoff = tmp_path / "liftoff.yaml"
    liftoff.write_text(f"base_config: {liftoff_config}\n" + textwrap.dedent(_RESUME_SWEEP))
    out = tmp_path / "out"
    arguments = ["--out", str(out), "--workers", "1", "--quiet", "--no-plots"]
    assert batch.main([str(linear), *arguments]) == 0
    ids = {path.name: [r.run_id for r in sweep.load_sweep(path).runs] for path in (linear, liftoff)}
    assert ids["linear.yaml"] != ids["liftoff.yaml"]
    capsys.readouterr()
    assert batch.main([str(liftoff), *arguments]) == 2
    error = capsys.readouterr().err.strip()
    assert "holds the output of a different sweep" in error and len(error.splitlines()) == 1
    assert batch.main([str(liftoff), *arguments, "--force"]) == 0
    row = pd.read_parquet(out / "results.parquet").iloc[0]
    fresh = run_episode(sweep.load_sweep(liftoff).runs[0].config, "pid").metrics
    linear_run = run_episode(sweep.load_sweep(linear).runs[0].config, "pid").metrics
    assert row["peak_deflection_m"] == fresh["peak_deflection_m"]
    assert not math.isclose(fresh["peak_deflection_m"], linear_run["peak_deflection_m"], rel_tol=1e-6)


def test_the_rig_s_carried_road_and_the_full_bus_s_two_track_file_are_part_of_the_run_id(tmp_path):
    """A rig run reads the section of the road it carries, and a full-bus CSV run the two-track file:
    a change of either is a new run (before: the same id, so a resumed sweep answered old rows)."""
    rig = ["run.vehicle=full_bus", "run.road=rig", "roads.rig.road=step"]
    assert sweep.run_id(config_module.load_config(None, rig)) != \
        sweep.run_id(config_module.load_config(None, [*rig, "roads.step.height_m=0.05"]))
    track = tmp_path / "tracks.csv"
    track.write_text("distance_m,left_m,right_m\n0,0,0\n10,0.01,0\n20,0,0\n")
    csv = ["run.vehicle=full_bus", "run.road=csv", f"roads.csv.two_track_path={track}"]
    first = sweep.run_id(config_module.load_config(None, csv))
    track.write_text("distance_m,left_m,right_m\n0,0,0\n10,0.02,0\n20,0,0\n")
    assert sweep.run_id(config_module.load_config(None, csv)) != first
