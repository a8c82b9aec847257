"""The whole-vehicle controllers on the quarter bus: one station under a body in heave only (issue 21).

Each reduces to its station law there (controllers/coupled.py): full_lqr's gain is lqr's (to 1e-9,
both against python-control on Appendix A's state matrices written out here from Table 1),
modal_skyhook and roll_skyhook are the skyhook bit for bit, nn_coupled is the nn. They run through
every door of the quarter bus: sim.run, the dm_control environment (sim.load's), sim.batch and
sim.benchmark; a pitch or roll parameter, which does nothing there, is refused in one line.
"""

import csv
import json

import control
import numpy as np
import pytest

from controllers import coupled
from controllers.full_lqr import FullLQRParams
from controllers.full_lqr import lqr_gain as full_lqr_gain
from controllers.lqr import LQRParams
from controllers.lqr import lqr_gain
from models.vehicle import from_plant
from sim import benchmark, run
from sim.batch import __main__ as batch
from sim.config import load_config
from sim.suite.episode import build_controller, run_episode
from sim.suite.fast_episode import run_fast_episode

# Table 1 (the paper), written out here: the independent figures of Appendix A.
M1, M2, K1, K2, C1, C2 = 2500.0, 320.0, 80000.0, 500000.0, 350.0, 15020.0
# lqr's state (Y1 - Y2, Y1', Y2 - W, Y2') of full_lqr's (Z, Y2, Z', Y2') with the road level (W = 0).
TO_LQR_STATE = np.array([[1.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def _config(*overrides, duration="0.5"):
    return load_config(None, [f"simulation.duration_s={duration}", *overrides])


def _appendix_a_gain(acc_ref, travel_ref, tyre_ref, force_ref):
    """K of python-control's lqr on Appendix A (W = 0): m1 Y1'' = -k1 (Y1 - Y2) - c1 (Y1' - Y2') + F,
    m2 Y2'' = k1 (Y1 - Y2) + c1 (Y1' - Y2') - k2 Y2 - c2 Y2' - F; x = (Y1, Y2, Y1', Y2'); the cost
    (Y1''/a)^2 + ((Y1 - Y2)/s)^2 + (Y2/t)^2 + (F/F_r)^2 with its cross term."""
    a = np.array([[0, 0, 1, 0], [0, 0, 0, 1],
                  [-K1 / M1, K1 / M1, -C1 / M1, C1 / M1],
                  [K1 / M2, -(K1 + K2) / M2, C1 / M2, -(C1 + C2) / M2]])
    b = np.array([[0.0], [0.0], [1 / M1], [-1 / M2]])
    acc_row, acc_force = a[2], b[2, 0]
    travel, tyre = np.array([1.0, -1.0, 0, 0]), np.array([0.0, 1.0, 0, 0])
    q = (np.outer(acc_row, acc_row) / acc_ref**2 + np.outer(travel, travel) / travel_ref**2
         + np.outer(tyre, tyre) / tyre_ref**2)
    r = np.array([[acc_force**2 / acc_ref**2 + 1 / force_ref**2]])
    gain, _, _ = control.lqr(a, b, q, r, (acc_row * acc_force / acc_ref**2).reshape(4, 1))
    return np.asarray(gain).ravel()


# -- full_lqr is lqr -------------------------------------------------------------------------------

@pytest.mark.parametrize("refs", [(1.0, 0.05, 0.005, 5000.0), (0.3, 0.02, 0.01, 12000.0)], ids=["default", "other"])
def test_full_lqr_gain_on_one_station_is_lqrs_and_python_controls(refs):
    acc, travel, tyre, force = refs
    plant = load_config().plant
    assert (plant.m1, plant.m2, plant.k1, plant.k2, plant.c1, plant.c2) == (M1, M2, K1, K2, C1, C2)
    full = full_lqr_gain(from_plant(plant), FullLQRParams(acc_ref_m_s2=acc, travel_ref_m=travel, tyre_ref_m=tyre,
                                                          force_ref_n=force)).ravel()
    single = lqr_gain(LQRParams(acc_ref_m_s2=acc, travel_ref_m=travel, tyre_ref_m=tyre, force_ref_n=force))
    assert np.allclose(full, single @ TO_LQR_STATE, rtol=1e-9, atol=0)
    independent = _appendix_a_gain(acc, travel, tyre, force)  # on (Y1, Y2, Y1', Y2') = full_lqr's state
    assert np.allclose(full, independent, rtol=1e-9, atol=0)
    assert np.allclose(single @ TO_LQR_STATE, independent, rtol=1e-9, atol=0)


def test_full_lqr_reads_lqrs_gains_on_the_sensors():
    """On (d, t_hat) and (Y1', Y2'): lqr's (k1, k3) and (k2, k4), the least squares of (d, t) exact on one station."""
    config = _config()
    built = build_controller(config, "full_lqr").coupled
    k = lqr_gain(LQRParams())
    assert np.allclose(built.position_gain.ravel(), [k[0], k[2]], rtol=1e-9, atol=0)
    assert np.allclose(built.velocity_gain.ravel(), [k[1], k[3]], rtol=1e-9, atol=0)


@pytest.mark.parametrize("road", ["step", "bump"])
def test_full_lqr_drives_the_quarter_bus_as_lqr(road):
    """The same law; the tyre estimates' Ft differ in the last bits (m1 Y1'' + m2 Y2'' against
    m2 Y2'' + the suspension's force, equal in the model): 1e-9 of each column's largest value
    (measured 2e-13)."""
    config = _config()
    lqr, full = (run_fast_episode(config, name, road, 0).trace.to_array() for name in ("lqr", "full_lqr"))
    scale = np.abs(lqr).max(axis=0)
    assert np.all(np.abs(full - lqr) <= 1e-9 * scale)
    assert np.abs(lqr[:, 7]).max() > 100.0  # the force column: the controller did act


# -- the skyhooks are the skyhook ------------------------------------------------------------------

@pytest.mark.parametrize("name,overrides", [
    ("modal_skyhook", []),
    ("roll_skyhook", []),  # its roll loop has nothing to act on: modal skyhook, as on the half bus
    ("modal_skyhook", ["controllers.modal_skyhook.c_heave=9000.0", "controllers.skyhook.c_sky=9000.0"]),
    ("modal_skyhook", ["controllers.modal_skyhook.c_corner=9000.0", "controllers.skyhook.c_sky=9000.0"]),
    ("modal_skyhook", ["controllers.modal_skyhook.saturation=forces", "actuator.force_limit_n=800.0"]),
    ("modal_skyhook", ["controllers.modal_skyhook.saturation=accelerations", "actuator.force_limit_n=800.0"]),
], ids=["default", "roll", "c_heave", "c_corner", "box-forces", "box-accelerations"])
def test_modal_skyhook_on_one_station_is_skyhook_bit_for_bit(name, overrides):
    config = _config(*overrides)
    sky, modal = (run_fast_episode(config, n, "bump", 0) for n in ("skyhook", name))
    assert sky.ok and modal.ok
    assert np.array_equal(sky.trace.to_array(), modal.trace.to_array())
    assert sky.metrics == modal.metrics and np.abs(sky.trace.F).max() > 100.0


# -- nn_coupled is the nn --------------------------------------------------------------------------

@pytest.mark.parametrize("overrides", [[], ["controllers.nn_coupled.coupling=none"],
                                       ["controllers.nn_coupled.output_feedback=all",
                                        "controllers.nn_coupled.recurrence_bound=null",
                                        "controllers.nn.recurrence_bound=null"]],
                         ids=["full", "none", "all-ones"])
def test_nn_coupled_on_one_station_is_the_nn(overrides):
    """One network, the same weights, the same on-line step: on one station there are no cross-station
    weights and J is 1x1, so every option is the nn. Two compiled kernels (controllers.rtrl_coupled and
    rtrl_compiled) may order a sum differently: 1e-12 of each column's largest value, the bus's bound for
    its decoupled reduction (measured: equal to the bit)."""
    config = _config(*overrides)
    nn, joint = (run_fast_episode(config, name, "step", 0) for name in ("nn", "nn_coupled"))
    assert nn.ok and joint.ok
    a, b = nn.trace.to_array(), joint.trace.to_array()
    assert np.all(np.abs(a - b) <= 1e-12 * np.abs(a).max(axis=0))
    assert np.abs(a[:, 7]).max() > 1000.0  # the network and its P controller did act


def test_nn_coupled_components_are_the_nns():
    config = _config()
    nn, joint = build_controller(config, "nn"), build_controller(config, "nn_coupled")
    observation = {"suspension_deflection": np.array(0.02), "suspension_velocity": np.array(-0.1),
                   "body_acceleration": np.array(0.5), "body_velocity": np.array(0.05),
                   "wheel_acceleration": np.array(-2.0), "wheel_velocity": np.array(0.3)}
    for _ in range(3):
        assert nn(observation) == pytest.approx(joint(observation), rel=1e-12)
    assert np.allclose(nn.components, joint.components, rtol=1e-12, atol=0)


# -- every door of the quarter bus -----------------------------------------------------------------

@pytest.mark.parametrize("name", list(coupled.COUPLED))
def test_the_dm_control_environment_gives_the_lean_loops_episode(name):
    """sim.load's environment (run_episode steps it) and sim.run's lean loop: the same trace, bit for bit."""
    config = _config(duration="0.3")
    slow, fast = run_episode(config, name, "bump", 0), run_fast_episode(config, name, "bump", 0, compiled=False)
    assert slow.ok and fast.ok and slow.controller == fast.controller == name  # the compiled loop's: its own tests
    assert np.array_equal(slow.trace.to_array(), fast.trace.to_array())


def test_sim_load_drives_them_as_any_quarter_bus_controller():
    """dm_control's own loop over sim.load's environment, a controller of build_controller: the lean loop's trace."""
    import sim

    config = _config(duration="0.3")
    controller = build_controller(config, "full_lqr")
    env = sim.load("quarter_bus", "bump", {"config": config, "random": 0, "record": True})
    controller.reset()
    timestep = env.reset()
    while not timestep.last():
        timestep = env.step(controller(timestep.observation))
    fast = run_fast_episode(config, "full_lqr", "bump", 0, compiled=False).trace.to_array()
    assert np.array_equal(env.task.recorder.trace().to_array(), fast)


def test_sim_run_ctrl_all_runs_the_whole_vehicle_controllers_on_the_quarter_bus(tmp_path, capsys):
    out = tmp_path / "all"
    assert run.main(["--ctrl", "all", "--road", "bump", "--duration", "0.3", "--out", str(out)]) == 0
    table = (out / "comparison.md").read_text()
    for name in coupled.COUPLED:
        document = json.loads((out / name / "metrics.json").read_text())
        assert document["status"] == "ok" and "vehicle" not in document  # the quarter bus's own files
        assert f"| {name} " in table
    sky = json.loads((out / "skyhook" / "metrics.json").read_text())["metrics"]
    assert json.loads((out / "modal_skyhook" / "metrics.json").read_text())["metrics"] == sky


def test_a_quarter_bus_sweep_runs_them(tmp_path, capsys):
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text("duration_s: 0.3\ncontrollers: [skyhook, modal_skyhook, full_lqr]\nroads: {bump: {}}\n")
    out = tmp_path / "out"
    assert batch.main([str(sweep), "--out", str(out), "--workers", "1", "--quiet", "--no-plots"]) == 0
    rows = {row["controller"]: row for row in csv.DictReader((out / "results.csv").open())}
    assert rows.keys() == {"skyhook", "modal_skyhook", "full_lqr"} and all(r["status"] == "ok" for r in rows.values())
    # skyhook runs in the batched model (sim.batch.batched), a whole-vehicle controller in the lean loop,
    # run by run: the same episode, its metrics summed in another order (measured: 1e-15 relative).
    figures = [k for k in rows["skyhook"] if k.endswith(("_m", "_m_s2", "_n", "_j", "_w"))]
    assert len(figures) > 8
    assert all(float(rows["modal_skyhook"][k]) == pytest.approx(float(rows["skyhook"][k]), rel=1e-12, abs=1e-300)
               for k in figures)


def test_the_quarter_benchmark_runs_them_with_their_stationary_cells(tmp_path):
    out = tmp_path / "bench"
    assert benchmark.main(["--ctrl", "skyhook", "modal_skyhook", "nn_coupled", "--duration", "0.3", "--seeds", "2",
                           "--out", str(out)]) == 0
    text = (out / "benchmark.md").read_text()
    rows = {tuple(line.split(" | ")[:2]): line.split(" | ")[2:] for line in text.splitlines()
            if line.startswith("| step 0.1 m")}
    assert rows[("| step 0.1 m", "modal_skyhook")] == rows[("| step 0.1 m", "skyhook")]
    assert "| ISO C, 20 m/s | modal_skyhook | no form |" in text and "'no form': a linear whole-vehicle law" in text
    assert "| ISO C, 20 m/s | nn_coupled | not linear |" in text


# -- what does nothing on one station is refused ---------------------------------------------------

@pytest.mark.parametrize("setting,words", [
    ("controllers.modal_skyhook.c_pitch=1000.0", "controllers.modal_skyhook.c_pitch: 1000.0 does nothing on the "
                                                 "quarter_bus (it has no pitch); allowed: its default None"),
    ("controllers.roll_skyhook.k_roll=1000.0", "controllers.roll_skyhook.k_roll: 1000.0 does nothing on the "
                                               "quarter_bus (it has no roll)"),
    ("controllers.full_lqr.pitch_acc_ref_rad_s2=0.5", "controllers.full_lqr.pitch_acc_ref_rad_s2: 0.5 does nothing"),
    ("controllers.full_lqr.roll_angle=gyro", "controllers.full_lqr.roll_angle: 'gyro' does nothing on the quarter_bus"),
])
def test_a_pitch_or_roll_parameter_is_refused_in_one_line(tmp_path, capsys, setting, words):
    name = setting.split(".")[1]
    assert run.main(["--ctrl", name, "--set", setting, "--duration", "0.2", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err
    assert not (tmp_path / "o").exists()


def test_an_unknown_name_lists_every_controller_of_the_quarter_bus(tmp_path, capsys):
    assert run.main(["--ctrl", "nosuch", "--out", str(tmp_path / "o")]) == 2
    listed = capsys.readouterr().err.strip().partition("choose one of: ")[2].split(", ")
    assert listed == list(coupled.vehicle_controller_names("quarter_bus")) and "full_lqr" in listed
