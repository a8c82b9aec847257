"""Typed config: defaults, overlays, --set, and a one-line error for every bad value."""

import math
import pathlib

import pytest
import yaml

from sim.config import dump_config, from_mapping, load_config, parse_set_option
from sim.errors import ConfigError


def write(tmp_path, text, name="config.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_defaults_hold_table_1_and_a_realistic_limit():
    config = load_config()
    assert (config.plant.m1, config.plant.m2, config.plant.k1, config.plant.k2,
            config.plant.c1, config.plant.c2) == (2500.0, 320.0, 80000.0, 500000.0, 350.0, 15020.0)
    assert config.actuator.force_limit_n == 20000.0
    assert config.controllers["pid"] == {"kp": 126143.0, "ki": 167433.0, "kd": 283452.0}


def test_paper_config_is_unlimited():
    assert load_config("configs/paper.yaml").actuator.force_limit_n is None


def test_a_partial_file_is_laid_over_the_defaults(tmp_path):
    config = load_config(write(tmp_path, "plant: {m1: 3000}\nrun: {road: bump}\n"))
    assert config.plant.m1 == 3000.0 and config.plant.m2 == 320.0 and config.run.road == "bump"


def test_dumped_config_reads_back_to_the_same_config(tmp_path):
    config = load_config("configs/paper.yaml", ["plant.c1=400", "controllers.pid.kp=1000"])
    assert load_config(write(tmp_path, dump_config(config))) == config


@pytest.mark.parametrize("path", sorted(str(p) for p in pathlib.Path("configs").glob("*.yaml")))
@pytest.mark.parametrize("overrides", [[], ["run.vehicle=full_bus", "plant.c1=400.5", "actuator.force_limit_n=null"]])
def test_the_fast_yaml_emitter_writes_the_pure_python_emitters_text(path, overrides):
    """dump_config uses libyaml's emitter for speed: its text must be PyYAML's own, byte for byte."""
    config = load_config(path, overrides)
    assert dump_config(config) == yaml.safe_dump(config.to_dict(), sort_keys=False)


def test_set_options_apply_in_order():
    config = load_config(overrides=["plant.m1=3000", "plant.m1=3100", "actuator.force_limit_n=null"])
    assert config.plant.m1 == 3100.0 and config.actuator.force_limit_n is None


def test_config_is_frozen():
    with pytest.raises(AttributeError):
        load_config().plant.m1 = 1.0


@pytest.mark.parametrize("text, message", [
    ("plant: {mass: 3}", r"config.yaml: plant.mass: unknown key; allowed: m1, m2, k1, k2, c1, c2"),
    ("colour: red", r"config.yaml: colour: unknown key; allowed: run, simulation"),
    ("plant: {m1: heavy}", r"config.yaml: plant.m1: 'heavy' must be a number"),
    ("plant: {m1: true}", r"config.yaml: plant.m1: True must be a number"),
    ("plant: {m1: 2.5e+3}", None),
    ("plant: {m1: 2e3}", r"plant.m1: '2e3' must be a number \(YAML reads 2e3 as text: write e.g. 2.5e\+3"),
    ("plant: {m1: -2500}", r"config.yaml: plant.m1: -2500.0 must be > 0"),
    ("plant: {k2: 0}", r"config.yaml: plant.k2: 0.0 must be > 0"),
    ("plant: {c1: .nan}", r"config.yaml: plant.c1: nan must be a finite number"),
    ("simulation: {timestep_s: -0.001}", r"simulation.timestep_s: -0.001 must be >= 1e-06 s"),
    ("simulation: {duration_s: .inf}", r"simulation.duration_s: inf must be a finite number"),
    ("simulation: {integrator: Verlet}", r"simulation.integrator: 'Verlet' must be one of RK4, Euler"),
    ("simulation: {control_period_s: 0.0015}", r"control_period_s: 0.0015 must be a whole multiple"),
    ("run: {road: gravel}", r"run.road: 'gravel' must be one of step, bump"),
    ("run: {seed: 1.5}", r"run.seed: 1.5 must be an integer"),
    ("run: {seed: 4294967296}", r"run.seed: 4294967296 must be in 0..4294967295"),
    ("roads: {step: {height_m: 0.0}}", r"roads.step.height_m: 0.0 must not be 0"),
    ("roads: {bump: {height_m: 0.0}}", r"roads.bump.height_m: 0.0 must not be 0"),
    ("simulation: {timestep_s: 1.0e-9}", r"simulation.timestep_s: 1e-09 must be >= 1e-06 s"),
    ("simulation: {duration_s: 0.0025}", r"simulation.duration_s: 0.0025 must be a whole multiple of simulation.control_period_s"),
    ("actuator: {force_limit_n: -5}", r"actuator.force_limit_n: -5.0 must be > 0"),
    ("roads: {bump: {speed_m_s: 0}}", r"roads.bump.speed_m_s: 0.0 must be > 0"),
    ("roads: {sine: {speed_m_s: -10}}", r"roads.sine.speed_m_s: -10.0 must be > 0"),
    ("plant: 3", r"config.yaml: plant: 3 is not a mapping of keys"),
    ("controllers: {pid: {kp: .nan}}", r"controllers.pid.kp: nan must be a finite number"),
    ("- a\n- b", r"config.yaml: top level must be a mapping of keys, not list"),
    ("plant: {m1: [", r"config.yaml: not valid YAML at line 1"),
    ("plant:\n  m1: 1.0\n  m1: 2500.0\n", r"config.yaml: not valid YAML at line 3: key 'm1' is given twice in one mapping"),
], ids=lambda v: "accepted" if v is None else (v if len(v) < 30 else v[:30]))
def test_bad_file_gives_one_line_naming_file_key_value_and_allowed(tmp_path, text, message):
    if message is None:  # a control: the same key written as YAML's float is accepted
        assert load_config(write(tmp_path, text)).plant.m1 == 2500.0
        return
    with pytest.raises(ConfigError, match=message) as caught:
        load_config(write(tmp_path, text))
    assert "\n" not in str(caught.value)


def test_a_file_that_is_not_text(tmp_path):
    path = tmp_path / "binary.yaml"
    path.write_bytes(b"plant: {m1: \xff\xfe}")
    with pytest.raises(ConfigError, match=r"binary.yaml: not UTF-8 text \(byte 12\)"):
        load_config(path)


def test_a_relative_config_path_falls_back_to_the_project(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert load_config("configs/paper.yaml").actuator.force_limit_n is None


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match=r"missing.yaml: cannot read config: No such file"):
        load_config(tmp_path / "missing.yaml")


@pytest.mark.parametrize("option, message", [
    ("plant.m1", r"--set 'plant.m1': expected dotted.key=value"),
    ("=3", r"expected dotted.key=value"),
    ("plant..m1=3", r"expected dotted.key=value"),
    ("plant.m1=[", r"value '\[' is not valid YAML"),
])
def test_bad_set_syntax(option, message):
    with pytest.raises(ConfigError, match=message):
        parse_set_option(option)


def test_bad_set_value_names_the_option():
    with pytest.raises(ConfigError, match=r"^--set plant.m1=-3: plant.m1: -3.0 must be > 0$"):
        load_config(overrides=["plant.m1=-3"])


def test_every_key_is_required_in_a_full_mapping():
    data = load_config().to_dict()
    del data["plant"]["c2"]
    with pytest.raises(ConfigError, match=r"plant.c2: missing"):
        from_mapping(data)


def test_defaults_are_finite_numbers():
    plant = load_config().plant
    assert all(math.isfinite(getattr(plant, k)) for k in ("m1", "m2", "k1", "k2", "c1", "c2"))
