"""``sim.train --vehicle V --ctrl nn|nn_coupled``: training on every vehicle, seeded; the shipped weights per
vehicle are what the documented command writes; each vehicle's config uses its own weights by default."""

import pathlib
import re
import shlex

import numpy as np
import pytest
import torch

from controllers import recurrent_hybrid as rh
from controllers.nn_coupled import NeuralCoupled
from sim import train
from sim.config import dump_config, load_config, resolve_path
from sim.config.vehicle_weights import resolve_vehicle_weights
from sim.errors import ConfigError
from sim.suite import training
from sim.suite.fast_episode import run_fast_bus_episode
from sim.suite.episode import build_vehicle_controller

ROOT = pathlib.Path(__file__).resolve().parents[1]
NN_DOC = (ROOT / "docs" / "nn.md").read_text()
# (vehicle, controller) -> the shipped weights of that controller on that vehicle
SHIPPED = {("half_bus", "nn"): "controllers/weights/nn_half_bus.pt",
           ("full_bus", "nn"): "controllers/weights/nn_full_bus.pt",
           ("half_bus", "nn_coupled"): "controllers/weights/nn_coupled_half_bus.pt",
           ("full_bus", "nn_coupled"): "controllers/weights/nn_coupled_full_bus.pt"}
LEARNERS = [("quarter_bus", "nn"), *SHIPPED]


def _weights(path) -> dict:
    return rh.load_weights(path)["weights"]


def _train(tmp_path, vehicle, ctrl, *extra, name="w.pt"):
    out = tmp_path / name
    assert train.main(["--vehicle", vehicle, "--ctrl", ctrl, "--quiet", "--out", str(out), *extra]) == 0
    return out


# -- each vehicle's own weights by default ------------------------------------------------------

@pytest.mark.parametrize("vehicle,ctrl", LEARNERS)
def test_each_vehicle_uses_its_own_weights_by_default(vehicle, ctrl):
    config = load_config(None, [f"run.vehicle={vehicle}"])
    expected = SHIPPED.get((vehicle, ctrl), "controllers/weights/nn_default.pt")
    assert config.controllers[ctrl]["weights"] == expected
    document = rh.load_weights(resolve_path(expected))
    assert document["training"].get("vehicle", "quarter_bus") == vehicle  # trained on the bus it drives
    if vehicle != "quarter_bus":
        assert document["training"]["controller"] == ctrl


def test_the_quarter_bus_config_is_written_as_before():
    # The per-vehicle mapping is resolved when read: a run's config.yaml names one file, as before.
    text = dump_config(load_config(None, []))
    assert text.count("weights: controllers/weights/nn_default.pt") == 2  # nn and nn_coupled
    assert "nn_half_bus" not in text and "quarter_bus: controllers" not in text


def test_one_file_set_for_every_vehicle_is_that_file():
    for vehicle in ("quarter_bus", "full_bus"):
        config = load_config(None, [f"run.vehicle={vehicle}", "controllers.nn.weights=mine.pt"])
        assert config.controllers["nn"]["weights"] == "mine.pt"
    config = load_config(None, ["run.vehicle=half_bus", "controllers.nn.weights.half_bus=null"])
    assert config.controllers["nn"]["weights"] is None


def test_a_bad_mapping_by_vehicle_is_named(tmp_path):
    with pytest.raises(ConfigError, match=re.escape("controllers.nn.weights.truck: not a vehicle")):
        load_config(None, ["run.vehicle=full_bus", "controllers.nn.weights.truck=x.pt"])
    with pytest.raises(ConfigError, match=re.escape("x.yaml: controllers.nn.weights: no file for run.vehicle "
                                                    "full_bus (it has quarter_bus)")):
        resolve_vehicle_weights({"nn": {"weights": {"quarter_bus": "a.pt"}}}, "full_bus", "x.yaml")


def test_default_coupled_weights_hold_the_learnt_cross_station_weights():
    controller = build_vehicle_controller(load_config(None, ["run.vehicle=full_bus"]), "nn_coupled")
    assert isinstance(controller, NeuralCoupled)
    assert np.abs(controller.cross_station_weights()).max() > 1e-3  # learnt on the bus, not zero
    assert controller.kernel.recurrence_gain() <= 0.95 + 1e-12


# -- training: seeded, reproducible, what it keeps -------------------------------------------------

@pytest.mark.parametrize("vehicle,ctrl", LEARNERS)
def test_training_is_reproducible_from_its_seed(tmp_path, vehicle, ctrl):
    budget = ["--iterations", "600", "--episode-s", "0.3"]  # 2 episodes: one weight carry between them
    first = _weights(_train(tmp_path, vehicle, ctrl, *budget, name="a.pt"))
    again = _weights(_train(tmp_path, vehicle, ctrl, *budget, name="b.pt"))
    other = _weights(_train(tmp_path, vehicle, ctrl, *budget, "--seed", "1", name="c.pt"))
    assert all(torch.equal(first[k], again[k]) for k in rh.WEIGHT_NAMES)
    assert not all(torch.equal(first[k], other[k]) for k in rh.WEIGHT_NAMES)  # another seed, other roads


def test_the_bus_nn_keeps_the_mean_of_its_corners_networks():
    config = load_config(None, ["run.vehicle=full_bus", "simulation.duration_s=0.3", "controllers.nn.weights=null"])
    controller = build_vehicle_controller(config, "nn")
    nn = controller.controllers[0]
    start = nn.kernel.theta.copy()
    road = training.random_vehicle_road(np.random.RandomState(0), config, "full_bus")
    assert run_fast_bus_episode(config, controller, "step", 0, road_profile=road).ok
    corners = nn.batch.theta.copy()
    assert np.abs(corners[0] - corners[2]).max() > 1e-6  # each corner learnt on its own signals
    nn.keep_learnt()
    np.testing.assert_array_equal(nn.kernel.theta, corners.mean(axis=0))
    nn.reset()  # the next episode starts every corner from the mean
    np.testing.assert_array_equal(nn.kernel.theta, corners.mean(axis=0))
    assert np.abs(nn.kernel.theta - start).max() > 1e-6


@pytest.mark.parametrize("vehicle", ["half_bus", "full_bus"])
def test_bus_training_roads_are_the_quarter_buses_under_its_tracks(vehicle):
    config = load_config(None, [f"run.vehicle={vehicle}"])
    quarter, bus = np.random.RandomState(5), np.random.RandomState(5)
    sides = set()
    for _ in range(12):
        road = training.random_road(quarter)
        if vehicle == "full_bus":
            quarter.uniform()  # the full bus's one more draw: which tracks
        drawn = training.random_vehicle_road(bus, config, vehicle)
        t = np.linspace(0.0, 2.0, 401)
        heights = {c: np.abs(r.height(t)).max() for c, r in zip(drawn.corners, drawn.roads)}
        front, rear = ("fl", "rl") if heights["fl"] > 0 else ("fr", "rr")  # a track that carries the road
        assert drawn.roads[drawn.corners.index(front)] == road  # its front wheel meets the quarter bus's road
        speed = getattr(road, "speed_m_s", config.roads.step.speed_m_s)
        delay = config.bus.wheelbase_m / speed
        np.testing.assert_allclose(drawn.roads[drawn.corners.index(rear)].height(t),
                                   np.where(t > delay, road.height(t - delay), 0.0), atol=1e-15)
        if vehicle == "full_bus":
            sides.add((heights["fl"] > 0, heights["fr"] > 0))
    assert vehicle == "half_bus" or sides == {(True, True), (True, False), (False, True)}


def test_coupled_weights_round_trip(tmp_path):
    out = _train(tmp_path, "half_bus", "nn_coupled", "--iterations", "300", "--episode-s", "0.3")
    config = load_config(None, ["run.vehicle=half_bus", f"controllers.nn_coupled.weights={out}"])
    loaded = build_vehicle_controller(config, "nn_coupled")
    w = _weights(out)
    theta = np.concatenate([torch.cat([w["WI1"], w["WI2"]]).reshape(-1).numpy(),
                            torch.cat([w["WH1"], w["WH2"]], dim=1).reshape(-1).numpy()])
    np.testing.assert_array_equal(loaded.kernel.theta, theta)
    assert w["WH1"].shape == (2, 12) and w["WI1"].shape == (12, 8)  # one output per station, 6 + 6 per station


@pytest.mark.parametrize("argv,words", [
    (["--ctrl", "nn_coupled"], "--ctrl nn_coupled trains the one network of a bus's stations"),
    (["--ctrl", "pid"], "--ctrl 'pid': only the nn, nn_coupled and rl controllers learn"),
    (["--vehicle", "truck"], "--vehicle 'truck': choose one of quarter_bus, half_bus, full_bus"),
])
def test_bad_training_input_is_one_line_and_exit_2(tmp_path, capsys, argv, words):
    out = tmp_path / "w.pt"
    assert train.main([*argv, "--iterations", "10", "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err
    assert not out.exists()


# -- the shipped weights are what the documented command writes ---------------------------------

@pytest.mark.parametrize("vehicle,ctrl", SHIPPED)
def test_shipped_weights_name_the_documented_command(vehicle, ctrl):
    command = rh.load_weights(resolve_path(SHIPPED[vehicle, ctrl]))["training"]["command"]
    assert f"`{command}`" in NN_DOC or f"`{command.replace(' --quiet', '')}`" in NN_DOC, command
    assert rh.load_weights(resolve_path(SHIPPED[vehicle, ctrl]))["training"]["iterations"] == 50000


@pytest.mark.slow  # 3 to 8 s of CPU each: the whole documented training
@pytest.mark.parametrize("vehicle,ctrl", LEARNERS)
def test_shipped_weights_are_what_the_documented_command_writes(tmp_path, vehicle, ctrl):
    # the quarter bus's too: its training moved to sim/suite/training.py and must still write nn_default.pt
    shipped = resolve_path(SHIPPED.get((vehicle, ctrl), "controllers/weights/nn_default.pt"))
    argv = shlex.split(rh.load_weights(shipped)["training"]["command"])[3:]  # after "python -m sim.train"
    out = argv.index("--out") + 1
    argv[out] = str(tmp_path / "again.pt")
    assert train.main(argv) == 0
    a, b = _weights(shipped), _weights(tmp_path / "again.pt")
    if vehicle == "quarter_bus":  # written at an earlier commit: main's code too gives it to 4e-16 (rounding), not bits
        assert max(float((a[k] - b[k]).abs().max()) for k in rh.WEIGHT_NAMES) < 1e-12
    else:
        assert all(torch.equal(a[k], b[k]) for k in rh.WEIGHT_NAMES)


def test_a_skyhook_teacher_trains_and_reports_its_force(tmp_path, capsys):
    """``controllers.nn.teacher=skyhook`` (issue 24): the file records the teacher, and the line names the force it
    reports (the skyhook teacher's, not F_P) and gives the file's figure."""
    out = tmp_path / "sky.pt"
    assert train.main(["--quiet", "--iterations", "2000", "--out", str(out), "--set",
                       "controllers.nn.teacher=skyhook"]) == 0
    printed = capsys.readouterr().out
    assert "RMS skyhook teacher's force in the last episode" in printed
    document = torch.load(out, weights_only=True)
    assert document["config"]["controllers"]["nn"]["teacher"] == "skyhook"
    rms_printed = float(printed.split("force in the last episode ")[1].split(" N")[0].replace(",", ""))
    assert rms_printed == pytest.approx(document["training"]["last_episode_rms_force_p_n"], abs=0.5)
    assert 0 < rms_printed < 20_000


def test_a_skyhook_teacher_teaches_the_bus_corners(tmp_path):
    """``controllers.nn.teacher=skyhook`` on the half bus (issue 24, bench/nn_teacher_bus.py): the recorded training
    signal is -c_sky Y1' of the corners' bodies in the replayed episode (not F_P of their deflections), and the
    weights learnt differ from the P teacher's of the same seed."""
    sky = _train(tmp_path, "half_bus", "nn", "--iterations", "2000", "--set", "controllers.nn.teacher=skyhook",
                 name="sky.pt")
    p_taught = _train(tmp_path, "half_bus", "nn", "--iterations", "2000", name="p.pt")
    recorded = torch.load(sky, weights_only=True)["training"]["last_episode_rms_force_p_n"]
    config = load_config(None, ["run.vehicle=half_bus", "run.controller=nn", "simulation.duration_s=2.0",
                                "controllers.nn.weights=null", "controllers.nn.teacher=skyhook"])
    road = training.random_vehicle_road(np.random.RandomState(0), config, "half_bus")  # episode 1 of seed 0
    result = run_fast_bus_episode(config, build_vehicle_controller(config, "nn"), "step", 0, road_profile=road)
    assert result.ok
    corners = [result.trace.station(c) for c in result.trace.corners]
    body_velocity = np.concatenate([s.Y1_dot for s in corners])
    assert recorded == pytest.approx(18_400.0 * np.sqrt(np.mean(body_velocity ** 2)), rel=1e-9)
    deflection = np.concatenate([s.Y1 - s.Y2 for s in corners])
    assert recorded < 0.5 * 126_143.0 * np.sqrt(np.mean(deflection ** 2))  # not the P controller's force
    a, b = _weights(sky), _weights(p_taught)
    assert max(float((a[k] - b[k]).abs().max()) for k in rh.WEIGHT_NAMES) > 1e-6
