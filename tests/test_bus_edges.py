"""The bus's hostile edges (issue 20): each class of bad input refused in one line before any work.

Classes: degenerate controller parameters; vacuous runs (a road feature never reached, a CSV road
shorter than the run, a preview delay as long as the run, a corner without static load); a key that
does nothing for the vehicle; a plugin over a built-in name; a frequency band the loop cannot mean;
a road too large for memory; the bus's own list of controllers.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re

import pytest

import controllers
from controllers import coupled
from controllers.registry import whole_vehicle_names
from sim import frequency, run
from sim.config import load_config
from sim.errors import ConfigError, UserError
from sim.suite.episode import build_bus_controller, bus_controller_names
from sim.suite.roads import vehicle_road
from sim.suite.vehicles import bus_parameters
from sim.suite.preview import sample_count
from sim.suite.roads import ROADS as QUARTER_ROADS


def _one_error_line(capsys, prog: str = "python -m sim.run") -> str:
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{prog}: error: "), err
    return lines[0]


# -- degenerate controller parameters -------------------------------------------------------------
def _float_fields():
    """(controller name, Params field) of every float parameter of every built-in controller."""
    import typing

    classes = {name: controllers.controller_class(name) for name in controllers.names() if name != "rl"}
    classes.update(coupled.COUPLED)
    for name, cls in classes.items():
        hints = typing.get_type_hints(cls.Params)
        for f in dataclasses.fields(cls.Params):
            if hints[f.name] in (float, float | None):
                yield name, cls, f.name


FLOAT_FIELDS = list(_float_fields())


@pytest.mark.parametrize("value", [1e-300, 5e-324, 1e300, -1e300], ids=["tiny", "denormal", "huge", "-huge"])
@pytest.mark.parametrize(("name", "cls", "key"), FLOAT_FIELDS, ids=[f"{n}.{k}" for n, _, k in FLOAT_FIELDS])
def test_every_float_parameter_refuses_degenerate_magnitudes(name, cls, key, value):
    with pytest.raises(ConfigError, match=rf"^controllers\.{name}\.{key}: {re.escape(repr(value))} must be 0 or of magnitude "
                                          r"1e-12 to 1e\+12"):
        cls.params_from_mapping({key: value}, f"controllers.{name}")


def test_the_list_of_float_parameters_is_the_controllers_own():
    names = {(n, k) for n, _, k in FLOAT_FIELDS}
    assert {("full_lqr", "acc_ref_m_s2"), ("lqr", "m1"), ("pid", "kp"), ("modal_skyhook", "c_heave"),
            ("nn", "learning_rate"), ("nn_coupled", "force_scale_n"), ("sa_hybrid_onoff", "c_off")} <= names


def test_a_network_input_scale_is_checked_inside_its_mapping():
    cls = controllers.controller_class("nn")
    with pytest.raises(ConfigError, match=r"^controllers\.nn\.inputs\.body_velocity: 1e-200 must be 0 or of magnitude"):
        cls.params_from_mapping({"inputs": {"body_velocity": 1e-200}}, "controllers.nn")


def test_full_lqr_reference_of_1e300_is_one_line_exit_2(tmp_path, capsys):
    argv = ["--vehicle", "full_bus", "--ctrl", "full_lqr", "--set", "controllers.full_lqr.acc_ref_m_s2=1.0e-300",
            "--duration", "0.2", "--out", str(tmp_path / "o")]
    assert run.main(argv) == 2
    assert "controllers.full_lqr.acc_ref_m_s2: 1e-300 must be 0 or of magnitude 1e-12 to 1e+12" in _one_error_line(capsys)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(("vehicle", "name", "key", "value", "reason"), [
    ("full_bus", "full_lqr", "acc_ref_m_s2", 1e-9, "the Riccati equation has no finite solution"),
    ("full_bus", "full_lqr", "force_ref_n", 1e11, "the closed loop it gives is not stable"),
    ("half_bus", "full_lqr", "acc_ref_m_s2", 1e-9, "the Riccati equation has no finite solution"),
    ("half_bus", "lqr", "m1", 1e-11, "the Riccati equation has no finite solution"),
])
def test_an_lqr_design_without_a_stable_finite_gain_is_refused(vehicle, name, key, value, reason):
    text = f"{value:.1e}"  # 1.0e-09: YAML 1.1 reads 1e-9 (no point) as text
    config = load_config(None, [f"run.vehicle={vehicle}", f"controllers.{name}.{key}={text}"])
    with pytest.raises(ConfigError, match=rf"controllers\.{name}: the LQR design fails with {key}={re.escape(repr(value))}: {reason}"):
        build_bus_controller(config, name)


def test_the_quarter_bus_lqr_design_is_checked_too():
    # Which check refuses it is rounding: the Riccati solver fails (here) or returns a gain whose
    # closed loop is unstable (on the machine this test was written on; not scipy's version: 1.16.3,
    # 1.17.0 and 1.17.1 fail alike here). Both are the design's one-line refusal.
    with pytest.raises(ConfigError, match=r"controllers\.preview_lqr: the LQR design fails with tyre_ref_m=1e-12: the "
                                          r"(closed loop it gives is not stable|Riccati equation has no finite solution)"):
        controllers.make("preview_lqr", 0.001, {"tyre_ref_m": 1e-12})
    with pytest.raises(ConfigError, match=r"controllers\.lqr: the LQR design fails with m1=1e-11"):
        controllers.make("lqr", 0.001, {"m1": 1e-11})


# -- vacuous runs -----------------------------------------------------------------------------------
REACH = [  # (vehicle, road, --set options, the key the message names)
    ("quarter_bus", "step", ["roads.step.start_s=5.0"], r"roads\.step\.start_s: the step starts at t = 5 s"),
    ("quarter_bus", "bump", ["roads.bump.start_m=60.0"], r"roads\.bump\.start_m / speed_m_s: the bump starts at t = 6 s"),
    ("quarter_bus", "bumps", ["roads.bumps.start_m=60.0"], r"roads\.bumps\.start_m / speed_m_s: the first bump"),
    ("half_bus", "bump", ["roads.bump.start_m=1000.0"], r"roads\.bump\.start_m / speed_m_s: the bump starts at t = 100 s"),
    ("full_bus", "step", ["roads.step.start_s=7.0"], r"roads\.step\.start_s: the step starts at t = 7 s"),
    ("full_bus", "pothole", ["roads.pothole.start_m=50.0"], r"roads\.pothole\.start_m / speed_m_s: the pothole"),
    ("half_bus", "kerb", ["roads.kerb.start_m=15.0"], r"roads\.kerb\.start_m / speed_m_s: the kerb starts at t = 5 s"),
    ("full_bus", "rig", ["roads.rig.road=bump", "roads.bump.start_m=80.0"], r"roads\.bump\.start_m / speed_m_s"),
]


@pytest.mark.parametrize(("vehicle", "road", "sets", "message"), REACH, ids=[f"{v}-{r}" for v, r, _, _ in REACH])
def test_a_road_feature_the_run_never_reaches_is_refused(vehicle, road, sets, message):
    config = load_config(None, [f"run.vehicle={vehicle}", f"run.road={road}", *sets])
    with pytest.raises(ConfigError, match=message + r".*at or after the end of the run \(simulation.duration_s 5 s\)"):
        if vehicle == "quarter_bus":
            QUARTER_ROADS[road](config, None)
        else:
            vehicle_road(config, road, random=0)


def test_a_feature_met_just_before_the_end_is_run():
    config = load_config(None, ["run.road=bump", "roads.bump.start_m=49.0"])  # 4.9 s of a 5-s run
    QUARTER_ROADS["bump"](config, None)
    config = load_config(None, ["run.road=bumps", "simulation.duration_s=1.0"])
    QUARTER_ROADS["bumps"](config, None)  # the first of the three bumps, at 0.2 s: a run that means something


def test_the_run_command_refuses_an_unreached_bump_in_one_line(tmp_path, capsys):
    argv = ["--vehicle", "half_bus", "--road", "bump", "--set", "roads.bump.start_m=1000.0", "--duration", "0.5",
            "--out", str(tmp_path / "o")]
    assert run.main(argv) == 2
    assert "the run would never meet it" in _one_error_line(capsys)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(("vehicle", "sets", "end"), [
    ("quarter_bus", ["simulation.duration_s=20.5"], "205"),
    ("half_bus", ["roads.csv.start_m=190.0"], "240"),
    ("full_bus", ["roads.csv.speed_m_s=50.0"], "250"),
])
def test_a_csv_road_that_ends_before_the_run_is_refused(vehicle, sets, end):
    config = load_config(None, [f"run.vehicle={vehicle}", "run.road=csv", *sets])
    with pytest.raises(UserError, match=rf"example_(two_track|profile)\.csv: the profile ends at 200 m, the run drives "
                                        rf"from [0-9.]+ m to {end} m"):
        if vehicle == "quarter_bus":
            QUARTER_ROADS["csv"](config, None)
        else:
            vehicle_road(config, "csv", random=0)


def test_a_csv_road_as_long_as_the_run_is_run():
    config = load_config(None, ["run.road=csv", "simulation.duration_s=20.0"])  # 0 to 200 m of 200
    QUARTER_ROADS["csv"](config, None)


@pytest.mark.parametrize("vehicle", ["quarter_bus", "full_bus"])
def test_a_preview_delay_as_long_as_the_run_is_refused(vehicle):
    config = load_config(None, [f"run.vehicle={vehicle}", "preview.range_m=1.0", "preview.delay_s=0.5",
                                "simulation.duration_s=0.5"])
    with pytest.raises(ConfigError, match=r"--set preview.delay_s=0.5: preview\.delay_s: 0\.5 s is at or after the end "
                                          r"of the run .* no scan would reach the controller"):
        sample_count(config, "step", vehicle)
    shorter = load_config(None, [f"run.vehicle={vehicle}", "preview.range_m=1.0", "preview.delay_s=0.4",
                                 "simulation.duration_s=0.5"])
    assert sample_count(shorter, "step", vehicle) == 100


def test_a_centre_of_mass_that_leaves_a_corner_without_load_is_refused():
    # cg 2.9 m ahead and 1.0 m left: the rear right corner's spring would pull the body down
    # (-22 540 N), its tyre pull on the road (-19 400 N): lever rule on the stiffness solve, docs/bus.md
    config = load_config(None, ["run.vehicle=full_bus", "bus.cg_x_m=2.9", "bus.cg_y_m=1.0"])
    with pytest.raises(ConfigError, match=r"^--set bus.cg_x_m=2.9, --set bus.cg_y_m=1.0: bus.cg_x_m, bus.cg_y_m: "
                                          r"\(2.9, 1\) m leave corner rr a static load of -22540 N at rest \(its tyre "
                                          r"-19400 N"):
        bus_parameters(config)
    # 2.9 m ahead alone: the rear axle still carries M g (0.1 / 6) / 2 = 817.5 N a corner
    loaded = bus_parameters(load_config(None, ["run.vehicle=full_bus", "bus.cg_x_m=2.9"]))
    assert loaded.cg_x_m == 2.9


def test_the_static_load_rule_is_the_lever_rule_on_the_half_bus():
    # The half bus is statically determinate: each axle carries M g times the other axle's distance
    # from the centre of mass over the wheelbase (a = 3 - 2.9 = 0.1 m to the front, b = 5.9 m to the rear).
    from models.bus import static_corner_loads_n

    params = bus_parameters(load_config(None, ["run.vehicle=half_bus", "bus.cg_x_m=2.9"]))
    loads = static_corner_loads_n(params)
    assert loads["rl"] == pytest.approx(5000.0 * 9.81 * 0.1 / 6.0, rel=1e-9)
    assert loads["fl"] == pytest.approx(5000.0 * 9.81 * 5.9 / 6.0, rel=1e-9)


# -- configuration that does nothing for the vehicle ---------------------------------------------
@pytest.mark.parametrize(("name", "key", "value"), [
    ("modal_skyhook", "k_roll", 1000.0), ("modal_skyhook", "c_roll", 5000.0), ("roll_skyhook", "k_roll", 1.0),
    ("full_lqr", "roll_ref_rad", 0.01), ("full_lqr", "roll_acc_ref_rad_s2", 0.5), ("full_lqr", "roll_angle", "gyro"),
])
def test_a_roll_parameter_on_the_half_bus_is_refused(name, key, value):
    config = load_config(None, ["run.vehicle=half_bus", f"controllers.{name}.{key}={value}"])
    with pytest.raises(ConfigError, match=rf"^--set controllers.{name}.{key}={value}: controllers\.{name}\.{key}: "
                                          rf"{re.escape(repr(value))} does nothing on the half_bus \(it has no roll\)"):
        build_bus_controller(config, name)
    full = load_config(None, ["run.vehicle=full_bus", f"controllers.{name}.{key}={value}"])
    build_bus_controller(full, name)  # where there is a roll, it is a design choice


def test_the_roll_controllers_build_on_the_half_bus_with_their_defaults():
    config = load_config(None, ["run.vehicle=half_bus"])
    for name in ("modal_skyhook", "roll_skyhook", "full_lqr"):
        build_bus_controller(config, name)


@pytest.mark.parametrize(("vehicle", "key", "value", "readers"), [
    ("quarter_bus", "bus.mass_kg", "12000.0", "half_bus and full_bus"),
    ("quarter_bus", "bus.corners.fl.k1", "90000.0", "half_bus and full_bus"),
    ("quarter_bus", "roads.step.speed_m_s", "5.0", "half_bus and full_bus"),
    ("quarter_bus", "preview.rear", "wheelbase", "half_bus and full_bus"),
    ("half_bus", "bus.roll_inertia_kg_m2", "20000.0", "full_bus"),
    ("half_bus", "bus.yaw_inertia_kg_m2", "20000.0", "full_bus"),
    ("half_bus", "bus.track_m", "2.3", "full_bus"),
    ("half_bus", "roads.iso.coherence_model", "identical", "full_bus"),
    ("half_bus", "roads.iso.coherence_separation_m", "1.5", "full_bus"),
])
def test_a_key_the_vehicle_does_not_read_is_refused(vehicle, key, value, readers):
    with pytest.raises(ConfigError, match=rf"^--set {key}={value}: {key}: .* does nothing for run\.vehicle {vehicle} "
                                          rf"\(it is read by the {readers} only\); allowed: its default"):
        load_config(None, [f"run.vehicle={vehicle}", f"{key}={value}"])


@pytest.mark.parametrize("vehicle", ["quarter_bus", "half_bus", "full_bus"])
def test_the_shipped_configs_load_for_every_vehicle(vehicle):
    for path in (None, "configs/paper.yaml", "configs/realistic.yaml", "configs/semi_active.yaml"):
        load_config(path, [f"run.vehicle={vehicle}"])


def _plugin(tmp_path, name: str):
    path = tmp_path / f"plugin_{name}.py"
    path.write_text("from controllers import Controller, register\n\n"
                    f"@register({name!r})\nclass Mine(Controller):\n    def __call__(self, observation):\n"
                    "        return 0.0\n")
    return path


@pytest.mark.parametrize(("name", "holder"), [
    ("skyhook", r"the built-in controllers\.skyhook\.Skyhook"),
    ("nn", r"the built-in controllers\.nn\.NeuralController"),  # registered lazily: never imported to ask
    ("full_lqr", r"the built-in whole-vehicle controller of controllers\.coupled \(every vehicle\)"),
])
def test_a_plugin_over_a_built_in_name_is_refused(tmp_path, capsys, name, holder):
    argv = ["--plugin", str(_plugin(tmp_path, name)), "--ctrl", name, "--vehicle", "full_bus", "--duration", "0.2",
            "--out", str(tmp_path / "o")]
    assert run.main(argv) == 2
    assert re.search(rf"controller name '{name}' is taken by {holder}; register yours under another name",
                     _one_error_line(capsys))


def test_a_plugin_over_a_lazily_registered_name_is_refused_before_it_is_imported(tmp_path, capsys, monkeypatch):
    # As a fresh command finds it: nn registered by module path only (torch not imported yet).
    from controllers import registry

    monkeypatch.setattr(registry, "_CLASSES", {k: v for k, v in registry._CLASSES.items() if k != "nn"})
    monkeypatch.setitem(registry._LAZY, "nn", "controllers.nn:NeuralController")
    argv = ["--plugin", str(_plugin(tmp_path, "nn")), "--ctrl", "nn", "--duration", "0.2", "--out", str(tmp_path / "o")]
    assert run.main(argv) == 2
    assert "controller name 'nn' is taken by the built-in controllers.nn.NeuralController" in _one_error_line(capsys)


def test_the_registry_reserves_exactly_the_whole_vehicle_controllers():
    assert set(whole_vehicle_names()) == set(coupled.COUPLED)
    assert {cls.__module__ for cls in coupled.COUPLED.values()} >= {"controllers.coupled"}


# -- the bus's controllers --------------------------------------------------------------------------
def test_the_unknown_controller_message_of_the_bus_lists_the_bus_controllers(tmp_path, capsys):
    assert run.main(["--vehicle", "full_bus", "--ctrl", "nosuch", "--out", str(tmp_path / "o")]) == 2
    line = _one_error_line(capsys)
    listed = line.partition("choose one of: ")[2].split(", ")
    assert listed == list(bus_controller_names())
    assert {"modal_skyhook", "roll_skyhook", "full_lqr", "nn_coupled", "pid", "lqr"} <= set(listed)


def test_a_whole_vehicle_controller_runs_on_the_quarter_bus_as_one_station(tmp_path, capsys):
    assert run.main(["--ctrl", "full_lqr", "--duration", "0.2", "--out", str(tmp_path / "o")]) == 0
    document = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert document["controller"] == "full_lqr" and document["status"] == "ok" and "vehicle" not in document


# -- frequency band ---------------------------------------------------------------------------------
@pytest.mark.parametrize(("option", "value", "message"), [
    ("--fmax", "1e300", r"--fmax 1e\+300: above the Nyquist frequency of simulation.control_period_s \(500 Hz"),
    ("--fmax", "501", r"--fmax 501.0: above the Nyquist frequency"),
    ("--fmin", "1e-300", r"--fmin 1e-300: below 0.0001 Hz the responses are rounding"),
])
def test_a_frequency_band_the_loop_cannot_mean_is_one_line(tmp_path, capsys, option, value, message):
    assert frequency.main([option, value, "--ctrl", "passive", "--points", "10", "--out", str(tmp_path / "f")]) == 2
    assert re.search(message, _one_error_line(capsys, "python -m sim.frequency"))
    assert not (tmp_path / "f").exists()


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_the_widest_allowed_band_runs_without_a_numerical_warning(tmp_path):
    # pyproject turns RuntimeWarnings from sim.* into errors: the edges of the band compute cleanly
    assert frequency.main(["--fmin", "1e-4", "--fmax", "500", "--ctrl", "passive,pd", "--points", "20",
                           "--out", str(tmp_path / "f")]) == 0


# -- sizes ------------------------------------------------------------------------------------------
def test_a_200_km_two_track_road_is_refused_with_its_estimate():
    # 2e7 nodes of 290 bytes (bench/bench_road_memory.py measures 282 for the full bus): 5.4 GiB > 4 GiB
    with pytest.raises(ConfigError, match=r"roads\.iso\.length_m: 200000.0 m \(20,000,000 profile points of 290 bytes, "
                                         r"run\.vehicle full_bus\): needs about 5\.4 GiB of memory; the limit is 4 GiB"):
        load_config(None, ["run.vehicle=full_bus", "run.road=iso", "roads.iso.length_m=200000.0"])
    assert math.isclose(2e7 * 290 / 2**30, 5.4, rel_tol=0.01)
    load_config(None, ["run.vehicle=full_bus", "run.road=iso", "roads.iso.length_m=100000.0"])  # 2.7 GiB



# -- diverging runs: one line each ------------------------------------------------------------------
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_ctrl_all_with_diverging_runs_reports_one_line_per_run(tmp_path, capsys):
    # unlimited force and gains 1e11 (inside the magnitude range): pd and skyhook leave MuJoCo's range
    argv = ["--vehicle", "half_bus", "--ctrl", "all", "--set", "actuator.force_limit_n=null",
            "--set", "controllers.pd.kd=1.0e+11", "--set", "controllers.skyhook.c_sky=1.0e+11",
            "--duration", "0.1", "--out", str(tmp_path / "all")]
    assert run.main(argv) == 1
    lines = capsys.readouterr().err.splitlines()
    diverged = sorted(line.split(": ")[1].split(" on ")[0] for line in lines)
    assert diverged == ["pd", "skyhook"], lines
    assert all(re.match(r"python -m sim\.run: (pd|skyhook) on step: diverged at t=", line) for line in lines)


def test_render_compare_with_a_diverging_run_reports_it_in_one_line(tmp_path, capsys):
    from render import compare

    argv = ["--vehicle", "half_bus", "--ctrl", "passive,pd", "--set", "actuator.force_limit_n=null",
            "--set", "controllers.pd.kd=1.0e+11", "--duration", "0.3", "--video-size", "64x48",
            "--out", str(tmp_path / "c.mp4")]
    assert compare.main(argv) == 1
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and re.match(r"python -m render\.compare: pd on bump: diverged at t=.*; left out of the "
                                        r"video$", lines[0]), lines


def test_a_bus_config_file_runs_the_bus_chosen_by_an_option(tmp_path):
    # The file alone is a quarter-bus config (no run.vehicle); --vehicle / --set run.vehicle makes it the bus's.
    path = tmp_path / "heavy.yaml"
    path.write_text("bus:\n  mass_kg: 12000.0\n  track_m: 2.3\n")
    assert load_config(path, ["run.vehicle=full_bus"]).bus.mass_kg == 12000.0
    with pytest.raises(ConfigError, match=r"bus.mass_kg: 12000.0 does nothing for run.vehicle quarter_bus"):
        load_config(path)
    with pytest.raises(ConfigError, match=r"bus.track_m: 2.3 does nothing for run.vehicle half_bus"):
        load_config(path, ["run.vehicle=half_bus"])
