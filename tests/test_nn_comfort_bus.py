"""The network trained on the comfort objective on the half and full bus (issue 24): the N-station rollout against
MuJoCo, the worst seat's term, the bus's training roads, and the files through sim.train and sim.run (the adjoint
against autograd on the bus: tests/test_nn_comfort.py)."""

import dataclasses

import numpy as np
import pytest
import torch

from controllers import recurrent_hybrid as rh
from controllers.decoupled import Decoupled
from models import bus as mb
from sim import run, train
from sim.analysis.seats import seat_acceleration
from sim.config import load_config
from sim.suite import comfort_cost as cc
from sim.suite import comfort_rollout as cr
from sim.suite import comfort_training
from sim.suite.fast_episode import run_fast_bus_episode
from sim.suite.roads import vehicle_road

STEPS = 1500
T = np.arange(STEPS) * 1e-3


class Replay:
    """Every corner's fixed force sequence (two sines, 3 and 1.5 kN, a phase per corner), whatever it observes."""

    name = "replay"
    vectorised = True

    def __init__(self, corners: int):
        phase = np.arange(corners)
        self.forces = (3000.0 * np.sin(2 * np.pi * 1.3 * T[:, None] + phase)
                       + 1500.0 * np.sin(2 * np.pi * 7.0 * T[:, None] + 0.5 * phase))
        self.k = 0

    def reset(self):
        self.k = 0

    def __call__(self, observation):
        self.k += 1
        return self.forces[self.k - 1]


def _config(vehicle, *overrides, same_yaw_inertia=False):
    config = load_config(None, [f"run.vehicle={vehicle}", f"simulation.duration_s={STEPS * 1e-3!r}", *overrides])
    if same_yaw_inertia:  # Izz = Iyy: the roll's second-order coupling into the pitch inertia vanishes (docs/bus.md)
        config = config.replace(bus=dataclasses.replace(config.bus, yaw_inertia_kg_m2=config.bus.pitch_inertia_kg_m2))
    return config


def _matrices(config, vehicle):
    plant, seats = comfort_training.plant_of(config, vehicle)
    return cr.loop_matrices(plant, config.simulation.timestep_s, config.simulation.control_period_s, seats)


def _state_columns(vehicle):
    names = {"heave": "Z", "pitch": "pitch", "roll": "roll"}
    dofs = ("heave", "pitch") if vehicle == "half_bus" else ("heave", "pitch", "roll")
    columns = [c for d in dofs for c in (names[d], f"{names[d]}_dot")]
    return columns + [c for corner in mb.CORNERS[vehicle] for c in (f"Y2_{corner}", f"Y2_dot_{corner}")]


# (vehicle, road, Izz = Iyy, the bound on each state's error over its peak): the half bus and the full bus with
# Izz = Iyy are the linear equations (measured 1.7e-8, 5.2e-8); the default full bus leaves the roll's second-order
# coupling (Izz - Iyy) sin^2(roll) out, as the reference does (measured 4.5e-5 on the roll, 1.1e-6 on the wheels)
CASES = [("half_bus", "bump", False, 1e-7), ("full_bus", "pothole", True, 1e-7), ("full_bus", "bump", False, 1e-4)]


@pytest.mark.parametrize("vehicle,road,same_yaw_inertia,bound", CASES, ids=["half_bump", "full_pothole_izz_iyy",
                                                                            "full_bump_default"])
def test_the_bus_rollouts_plant_is_mujocos_for_fixed_forces(vehicle, road, same_yaw_inertia, bound):
    """Every corner's held force and road plate, the body's dofs and the wheels, against MuJoCo's RK4 run; the
    comfort term's seat accelerations against the trace's (sim.analysis.seats), to the same bound."""
    config = _config(vehicle, same_yaw_inertia=same_yaw_inertia)
    matrices = _matrices(config, vehicle)
    replay = Replay(matrices.stations)
    trace = run_fast_bus_episode(config, Decoupled(lambda: replay, mb.CORNERS[vehicle], True, "replay"), road, 0,
                                 vehicle).trace
    batch = cr.free_response(matrices, [vehicle_road(config, road, vehicle)], STEPS)
    held, states = np.zeros(matrices.a.shape[0]), []
    for k in range(STEPS):
        states.append(batch.free[k, 0] + held)
        held = matrices.phi @ held + matrices.gamma_matrix @ replay.forces[k]
    states = np.array(states)
    for i, name in enumerate(_state_columns(vehicle)):
        assert np.max(np.abs(states[:, i] - trace[name])) < bound * np.max(np.abs(trace[name])), name
    out = cr.outputs(torch.as_tensor(states[:, None]), torch.as_tensor(replay.forces[:, None]), batch.heights,
                     matrices)
    seats = comfort_training.plant_of(config, vehicle)[1]
    for k, (x, y) in enumerate(seats.values()):
        expected = seat_acceleration(trace, x, y)
        got = out["body_acc"][:, 0, k].numpy()
        assert np.max(np.abs(got - expected)) < bound * np.max(np.abs(expected))
    for s, corner in enumerate(mb.CORNERS[vehicle]):
        travel = trace[f"Y1_{corner}"] - trace[f"Y2_{corner}"]
        assert np.max(np.abs(out["deflection"][:, 0, s].numpy() - travel)) < bound * np.max(np.abs(travel))


@pytest.mark.parametrize("vehicle,road", [("half_bus", "bump"), ("full_bus", "pothole")])
def test_the_rollout_of_a_frozen_network_at_every_corner_is_its_mujoco_run(vehicle, road):
    """The loop's sampling on the bus (each corner's own sensors, its body acceleration under every corner's last
    force), one network at every corner, the P term and the clip: the frozen shipped (P-taught) bus network's forces
    to 1e-7 of 20 kN (measured 1.4e-8 on the half bus, 1.9e-8 on the full bus)."""
    config = _config(vehicle, "controllers.nn.learn_online=false", same_yaw_inertia=True)
    params = config.controllers["nn"]
    matrices = _matrices(config, vehicle)
    rows = cr.observation_rows(matrices, dict(params["inputs"]))
    scheme = cr.Scheme(params["kp"], params["force_scale_n"], config.actuator.force_limit_n, params["alpha"],
                       params["beta"])
    weights = rh.load_weights(params["weights"])["weights"]
    simulated = cr.rollout(weights, scheme, matrices, rows,
                           cr.free_response(matrices, [vehicle_road(config, road, vehicle)], STEPS))
    trace = run_fast_bus_episode(config, "nn", road, 0, vehicle).trace
    assert max(np.max(np.abs(trace[f"F_{corner}"])) for corner in mb.CORNERS[vehicle]) > 5000.0
    for s, corner in enumerate(mb.CORNERS[vehicle]):
        assert np.max(np.abs(trace[f"F_{corner}"])) > 500.0  # every corner's network works (the pothole's: one side)
        np.testing.assert_allclose(simulated["force"][:, 0, s].numpy(), trace[f"F_{corner}"], rtol=0,
                                   atol=1e-7 * 20000.0)


def test_the_comfort_term_is_the_worst_seats():
    """Two seats, the second shaken twice as hard: the term is its mean square, not the mean of the two."""
    steps = 400
    shake = torch.as_tensor(np.sin(2 * np.pi * 5.0 * np.arange(steps) * 1e-3))
    acc = torch.stack([shake, 2.0 * shake], dim=-1)[:, None, :]  # (T, B = 1, S = 2)
    zeros = torch.zeros(steps, 1, 2, dtype=torch.float64)
    h = torch.as_tensor(cc.impulse_response(cc.wk_state_space(1000.0), steps))
    terms = cc.cost_terms({"deflection": zeros, "tyre_deflection": zeros, "force": zeros, "body_acc": acc}, h,
                          cc.CostWeights())
    second = float(torch.mean(cc.weighted(2.0 * shake[:, None], h) ** 2))
    assert terms["comfort"].item() == pytest.approx(second, rel=1e-12)


def test_the_bus_training_roads_are_the_bus_tasks_roads():
    """ISO C on two coherent tracks, the bumps under the tracks, the rear wheels wheelbase / speed later."""
    config = load_config(None, ["run.vehicle=full_bus"])
    roads = comfort_training.training_roads(0, 2.0, 16, config, "full_bus")
    assert len(roads) == 16 and all(r.corners == mb.CORNERS["full_bus"] for r in roads)
    iso = roads[0]
    t = np.arange(2000) * 1e-3
    left, right = iso.height(t)[:, 0], iso.height(t)[:, 1]
    assert np.std(left) > 1e-3 and not np.allclose(left, right)  # two tracks, not one twice
    wheelbase = load_config().bus.wheelbase_m
    delay = wheelbase / iso.roads[0].speed_m_s
    np.testing.assert_allclose(iso.height(t + delay)[:, 2], iso.height(t)[:, 0], rtol=0, atol=1e-12)


def test_a_bus_training_writes_a_file_that_runs_frozen_on_its_bus(tmp_path, capsys):
    out = tmp_path / "half.pt"
    assert train.main(["--vehicle", "half_bus", "--ctrl", "nn", "--objective", "comfort", "--iterations", "2",
                       "--episode-s", "0.3", "--quiet", "--out", str(out)]) == 0
    training = rh.load_weights(out)["training"]
    assert training["vehicle"] == "half_bus" and training["cost_last"] < training["cost_first"]
    assert "worst seat" in training["method"]
    capsys.readouterr()
    assert run.main(["--vehicle", "half_bus", "--ctrl", "nn", "--road", "bump", "--duration", "0.5", "--out",
                     str(tmp_path / "runs"), "--set", f"controllers.nn.weights={out}", "--set",
                     "controllers.nn.learn_online=false"]) == 0


SHIPPED = {v: f"controllers/weights/nn_comfort_{v}.pt" for v in ("half_bus", "full_bus")}


@pytest.mark.parametrize("vehicle", ["half_bus", "full_bus"])
def test_the_shipped_bus_weights_are_the_default_commands_seed_0_and_run_from_the_config(vehicle, tmp_path):
    """configs/nn_comfort.yaml names each vehicle's own file; each is the documented default command (seed 0),
    which docs/nn.md names. Retraining it takes minutes (docs/nn.md), so CI does not: bench/nn_comfort_bus.py
    says whether its seed 0 gives the file."""
    import pathlib

    training = rh.load_weights(SHIPPED[vehicle])["training"]
    assert training["objective"] == "comfort" and training["seed"] == 0 and training["vehicle"] == vehicle
    assert training["iterations"] == comfort_training.DEFAULT_STEPS and training["kp"] == 126143.0
    command = training["command"].replace(" --quiet", "")
    assert command == (f"python -m sim.train --vehicle {vehicle} --ctrl nn --objective comfort "
                       f"--out {SHIPPED[vehicle]}")
    assert f"`{command}`" in pathlib.Path("docs/nn.md").read_text()
    config = load_config("configs/nn_comfort.yaml", [f"run.vehicle={vehicle}"])
    assert config.controllers["nn"]["weights"] == SHIPPED[vehicle]
    assert run.main(["--vehicle", vehicle, "--ctrl", "nn", "--config", "configs/nn_comfort.yaml", "--road", "bump",
                     "--duration", "0.5", "--out", str(tmp_path / "runs")]) == 0
