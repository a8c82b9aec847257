"""The sweep's plan (``sim.batch.execute.plan``): the loop each group of runs takes and why, printed
before the sweep starts, decided by the code that runs it, and the loop the runs then took."""

from __future__ import annotations

import pathlib

from sim.batch import __main__ as batch_main
from sim.batch import execute
from sim.batch.eligibility import ALONE, BATCHED, COMPILED, TAKEN
from sim.batch.sweep import chunks, load_sweep


def _sweep(tmp_path: pathlib.Path, controllers: list[str], vehicle: str = "quarter_bus", base: str = "",
           road: str = "step", plants: str = "  - name: nominal\n  - name: m1\n    m1: {values: [-0.2, 0.2]}\n"
           ) -> pathlib.Path:
    """A tiny sweep file (0.3-s episodes: the bump starts at 0.2 s), its base config ``base`` (YAML laid over the default)."""
    lines = [f"vehicle: {vehicle}", "duration_s: 0.3", f"controllers: [{', '.join(controllers)}]",
             f"roads: {{{road}: {{}}}}", "plants:", plants.rstrip("\n")]
    if base:
        (tmp_path / "base.yaml").write_text(base)
        lines.insert(0, f"base_config: {tmp_path / 'base.yaml'}")
    path = tmp_path / "sweep.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


def _plans(path: pathlib.Path) -> dict[str, tuple[str, str]]:
    """controller -> (loop, reason) of each chunk of the sweep, as the sweep's main splits it."""
    sweep = load_sweep(path)
    answer = {}
    for chunk in chunks(sweep.runs, 256, 4):
        answer.setdefault(chunk[0].controller, set()).add(execute.plan(chunk))
    assert all(len(plans) == 1 for plans in answer.values()), answer  # one plan per controller here
    return {name: plans.pop() for name, plans in answer.items()}


def test_each_loop_and_its_reason_on_the_quarter_bus(tmp_path):
    plans = _plans(_sweep(tmp_path, ["pid", "skyhook", "lqr", "hinf", "sa_skyhook", "preview_lqr", "nn", "mpc",
                                     "modal_skyhook"]))
    assert plans["pid"] == (COMPILED, "law PID")
    assert plans["skyhook"] == (COMPILED, "law sky/ground dampers")
    assert plans["lqr"] == (COMPILED, "law linear state space (lqr: gain and tyre estimator)")
    assert plans["hinf"][0] == COMPILED and plans["hinf"][1].startswith("law linear state space (hinf: ")
    assert plans["sa_skyhook"] == (COMPILED, "law semi-active (sa_skyhook)")
    assert plans["preview_lqr"][0] == COMPILED
    assert plans["preview_lqr"][1].startswith("law linear state space (preview_lqr: ")
    assert plans["nn"] == (COMPILED, "law nn (4 inputs, 6 + 6 hidden, teacher p, learning on line)")
    assert plans["mpc"] == (ALONE, "mpc: not vectorised")
    assert plans["modal_skyhook"] == (COMPILED, "law linear state space (modal_skyhook: static gain)")


def test_the_whole_vehicle_controllers_on_the_quarter_bus(tmp_path):
    plans = _plans(_sweep(tmp_path, ["roll_skyhook", "full_lqr", "nn_coupled"]))
    assert plans["roll_skyhook"] == (COMPILED, "law linear state space (roll_skyhook: static gain)")
    assert plans["full_lqr"] == (COMPILED, "law linear state space (full_lqr: gain and tyre estimator)")
    assert plans["nn_coupled"] == (COMPILED, "law nn_coupled (1 x 4 inputs, 6 + 6 hidden, coupling full, output "
                                             "feedback station, learning on line; a network per copy)")
    boxed = _plans(_sweep(tmp_path, ["modal_skyhook"], base="controllers: {modal_skyhook: {saturation: forces}}\n"))
    assert boxed["modal_skyhook"][0] == ALONE and "law is not compiled" in boxed["modal_skyhook"][1]


def test_realism_and_the_nonlinear_plant_send_runs_alone(tmp_path):
    realism = _plans(_sweep(tmp_path, ["pid"], base="actuator: {bandwidth_hz: 20.0}\n"))
    assert realism["pid"] == (ALONE, "realism on (actuator dynamics or sensor noise)")
    nonlinear = _plans(_sweep(tmp_path, ["pid"], base="nonlinear: {bump_stops: true}\n"))
    assert nonlinear["pid"] == (ALONE, "nonlinear plant (nonlinear.bump_stops)")


BUS_PLANTS = "  - name: nominal\n  - name: mass\n    mass_kg: {values: [-0.2, 0.2]}\n"


def test_the_bus_integrator_and_a_single_run(tmp_path):
    bus = _plans(_sweep(tmp_path, ["pid", "full_lqr", "roll_skyhook", "nn_coupled", "full_mpc"], vehicle="full_bus",
                        road="bump", plants=BUS_PLANTS))
    assert bus["pid"] == (COMPILED, "law PID")
    assert bus["full_lqr"] == (COMPILED, "law linear state space (full_lqr: gain and 4 tyre estimators)")
    assert bus["roll_skyhook"] == (COMPILED, "law linear state space (roll_skyhook: static gain through pinv(T))")
    assert bus["nn_coupled"] == (COMPILED, "law nn_coupled (4 x 4 inputs, 24 + 24 hidden, coupling full, output "
                                           "feedback station, learning on line; a network per copy)")
    assert bus["full_mpc"] == (ALONE, "full_mpc: a whole-vehicle controller, not linear (of these only "
                                      "modal_skyhook, roll_skyhook, full_lqr batch, compiled by their matrices, "
                                      "nn_coupled, a network per copy, and rl_coupled, a policy per copy)")
    boxed = _plans(_sweep(tmp_path, ["modal_skyhook"], vehicle="half_bus", road="bump", plants=BUS_PLANTS,
                          base="controllers: {modal_skyhook: {saturation: accelerations}}\n"))
    assert boxed["modal_skyhook"] == (ALONE, "modal_skyhook: a whole-vehicle controller whose law is not compiled "
                                             "(modal_skyhook: saturation accelerations (a box-constrained least "
                                             "squares each step, not a linear law))")
    euler = _plans(_sweep(tmp_path, ["pid"], vehicle="full_bus", road="bump", plants=BUS_PLANTS,
                          base="simulation: {integrator: Euler}\n"))
    assert euler["pid"] == (ALONE, "integrator Euler (the bus's batched loop is RK4)")
    single = _plans(_sweep(tmp_path, ["pid"], vehicle="full_bus", road="bump", plants="  - name: nominal\n"))
    assert single["pid"][0] == ALONE and "single bus run" in single["pid"][1]


def test_the_printed_plan_is_the_loop_the_runs_took(tmp_path, capsys):
    path = _sweep(tmp_path, ["lqr", "sa_skyhook", "nn", "rl", "mpc"])
    TAKEN.clear()
    assert batch_main.main([str(path), "--out", str(tmp_path / "out"), "--workers", "1", "--no-plots", "--quiet"]) == 0
    printed = capsys.readouterr().err.splitlines()
    planned = {}
    for line in printed[1:6]:  # after the sweep's line, before any work: one line per controller here
        name, rest = line.strip().split(" on quarter_bus, 3 runs (plant groups nominal, m1): ")
        planned[name] = next(loop for loop in (COMPILED, BATCHED, ALONE) if rest.startswith(loop + ": "))
    assert planned == {"lqr": COMPILED, "sa_skyhook": COMPILED, "nn": COMPILED, "rl": COMPILED, "mpc": ALONE}
    assert dict(TAKEN) == {(name, loop): 3 for name, loop in planned.items()}
    # the batched loop, not compiled: the nn with the lqr teacher (its tyre estimator is not compiled)
    path = _sweep(tmp_path, ["nn"], base="controllers: {nn: {teacher: lqr}}\n")
    TAKEN.clear()
    assert batch_main.main([str(path), "--out", str(tmp_path / "out2"), "--workers", "1", "--no-plots", "--quiet"]) == 0
    line = capsys.readouterr().err.splitlines()[1]
    assert f": {BATCHED}: nn with teacher lqr" in line, line
    assert dict(TAKEN) == {("nn", BATCHED): 3}


def test_a_chunk_that_falls_back_is_counted_alone(tmp_path, monkeypatch):
    """A batched model that cannot give the results of record (``Fallback``) sends its chunk alone,
    and the count says so rather than repeating the plan."""
    from sim.batch import eligibility

    def refuse(*args, **kwargs):
        raise eligibility.Fallback("refused for the test")

    monkeypatch.setattr("sim.batch.batched.run_batched_episodes", refuse)
    (chunk,) = chunks(load_sweep(_sweep(tmp_path, ["pid"])).runs, 256, 4)
    assert execute.plan(chunk)[0] == COMPILED
    TAKEN.clear()
    table = execute.run_chunk(chunk)
    assert [row["status"] for row in table] == ["ok"] * 3
    assert dict(TAKEN) == {("pid", ALONE): 3}


def test_the_bus_sweeps_printed_plan_is_the_loop_its_runs_took(tmp_path, capsys):
    path = _sweep(tmp_path, ["lqr", "sa_skyhook", "full_lqr", "nn_coupled"], vehicle="full_bus", road="bump",
                  plants=BUS_PLANTS)
    TAKEN.clear()
    assert batch_main.main([str(path), "--out", str(tmp_path / "out"), "--workers", "1", "--no-plots", "--quiet"]) == 0
    planned = {}
    for line in capsys.readouterr().err.splitlines()[1:5]:
        name, rest = line.strip().split(" on full_bus, 3 runs (plant groups nominal, mass): ")
        planned[name] = next(loop for loop in (COMPILED, BATCHED, ALONE) if rest.startswith(loop + ": "))
    assert planned == {"lqr": COMPILED, "sa_skyhook": COMPILED, "full_lqr": COMPILED, "nn_coupled": COMPILED}
    assert dict(TAKEN) == {(name, loop): 3 for name, loop in planned.items()}


def test_the_quarter_buss_whole_vehicle_linear_laws_take_the_compiled_loop_they_print(tmp_path, capsys):
    path = _sweep(tmp_path, ["full_lqr", "modal_skyhook"])
    TAKEN.clear()
    assert batch_main.main([str(path), "--out", str(tmp_path / "out"), "--workers", "1", "--no-plots", "--quiet"]) == 0
    printed = capsys.readouterr().err.splitlines()[1:3]
    assert all(f": {COMPILED}: law linear state space (" in line for line in printed), printed
    assert dict(TAKEN) == {("full_lqr", COMPILED): 3, ("modal_skyhook", COMPILED): 3}


def test_a_model_with_nq_not_nv_sends_its_runs_alone_and_the_plan_says_why(tmp_path, monkeypatch):
    """No project model has a ball or free joint: one given in place of the vehicle's model."""
    import mujoco

    free = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body><freejoint/><geom size=".1" mass="1"/></body></worldbody></mujoco>')
    (chunk,) = chunks(load_sweep(_sweep(tmp_path, ["pid"])).runs, 256, 4)
    assert execute.plan(chunk)[0] == COMPILED
    monkeypatch.setattr("sim.suite.vehicles.compile_vehicle", lambda *args, **kwargs: free)
    assert execute.plan(chunk) == (ALONE, "nq 7 != nv 6 (a ball or free joint): the batched loops read qvel at "
                                          "qpos's addresses")
