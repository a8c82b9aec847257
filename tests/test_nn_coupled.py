"""The coupled neural scheme (controllers/nn_coupled.py, controllers/rtrl_coupled.py; issue 13 part 1).

The kernel against torch.autograd on a network written out here (Eqs. 3-5 with an explicit
J), and against the network of record (controllers/recurrent_hybrid.py) for J all ones; the
structural reduction (cross-station weights held at zero: the decoupled nn of every corner,
trace for trace); runs through sim.run; bad input one line.
"""

import json

import numpy as np
import pytest
import torch

from controllers import coupled
from controllers import recurrent_hybrid as rh
from controllers.nn_coupled import Layout, NeuralCoupled
from controllers.rtrl_coupled import CoupledRTRLKernel
from models import bus as mb
from sim import run
from sim.config import load_config
from sim.suite.episode import build_bus_controller
from sim.suite.fast_episode import run_fast_bus_episode
from sim.suite.vehicles import bus_parameters

EPS = 1e-8  # the normalised step's eps (controllers.rtrl.NORMALISE_EPS)
LAYOUT = Layout(n_stations=4, n_inputs=3, n_linear=2, n_nonlinear=3)  # small: autograd stays quick


def _config(vehicle="full_bus", *overrides):
    return load_config(None, [f"run.vehicle={vehicle}", "simulation.duration_s=0.3", *overrides])


# -- the kernel against torch.autograd, Eqs. (3)-(5) written out here ---------------------------

def _reference_outputs(wi, wh, inputs, feedback, alpha, beta, n_linear):
    """Eqs. (3)-(5) in torch, step by step: a = WI u + beta h + alpha J y, h = [a_lin; tanh(a_nl)], y = WH h."""
    h = torch.zeros(wi.shape[0], dtype=torch.float64)
    y = torch.zeros(wh.shape[0], dtype=torch.float64)
    for u in inputs:
        a = wi @ u + beta * h + alpha * (feedback @ y)
        h = torch.cat([a[:n_linear], torch.tanh(a[n_linear:])])
        y = wh @ h
    return y


def _setup(feedback, seed=0, scale=0.4):
    rng = np.random.default_rng(seed)
    n, n_in, n_out = LAYOUT.n_hidden, LAYOUT.n_stations * LAYOUT.n_inputs, LAYOUT.n_stations
    theta = rng.uniform(-scale, scale, n * n_in + n_out * n)
    theta[n * n_in:] *= 0.1  # WH small: the recurrence contracts
    station = LAYOUT.hidden_station()
    feedback_of = station if feedback == "station" else np.full(n, -1)
    j = (station[:, None] == np.arange(n_out)[None, :]).astype(float) if feedback == "station" else np.ones((n, n_out))
    inputs = rng.normal(size=(40, n_in))
    return theta, feedback_of, j, inputs


def _kernel(theta, feedback_of, free=None):
    n_lin = LAYOUT.n_stations * LAYOUT.n_linear
    return CoupledRTRLKernel(LAYOUT.n_stations * LAYOUT.n_inputs, n_lin, LAYOUT.n_stations * LAYOUT.n_nonlinear,
                             LAYOUT.n_stations, 0.8, 0.7, theta, feedback_of, free)


def _autograd_jacobian(theta, j, inputs):
    """y after the inputs, and dy/dtheta (nO x P), by torch.autograd through the whole history."""
    n, n_in, n_out = LAYOUT.n_hidden, LAYOUT.n_stations * LAYOUT.n_inputs, LAYOUT.n_stations
    n_lin = LAYOUT.n_stations * LAYOUT.n_linear
    parameters = torch.tensor(theta, dtype=torch.float64, requires_grad=True)

    def outputs(flat):
        return _reference_outputs(flat[: n * n_in].reshape(n, n_in), flat[n * n_in:].reshape(n_out, n),
                                  torch.tensor(inputs), torch.tensor(j), 0.8, 0.7, n_lin)

    jacobian = torch.autograd.functional.jacobian(outputs, parameters)
    return outputs(parameters).detach().numpy(), jacobian.numpy()


@pytest.mark.parametrize("feedback", ["station", "all"])
def test_sensitivities_equal_torch_autograd_through_the_whole_history(feedback):
    theta, feedback_of, j, inputs = _setup(feedback)
    kernel = _kernel(theta, feedback_of)
    for u in inputs:
        y = kernel.forward(u)
    y_ref, jacobian = _autograd_jacobian(theta, j, inputs)
    assert np.allclose(y, y_ref, rtol=0, atol=1e-12)
    assert np.abs(kernel.Q - jacobian).max() <= 1e-12 * max(1.0, np.abs(jacobian).max())


def test_all_ones_feedback_is_the_network_of_record_with_four_outputs():
    theta, feedback_of, _, inputs = _setup("all", seed=3)
    kernel = _kernel(theta, feedback_of)
    network = rh.RecurrentHybrid(rh.Sizes(kernel.n_inputs, kernel.n_linear, kernel.n_nonlinear, 4), 0.8, 0.7)
    with torch.no_grad():
        for name, value in kernel.to_network_weights().items():
            getattr(network, name).copy_(torch.tensor(value))
    reference, _ = network(torch.tensor(inputs))
    ours = np.array([kernel.forward(u).copy() for u in inputs])
    assert np.allclose(ours, reference.detach().numpy(), rtol=0, atol=1e-12)


@pytest.mark.parametrize("update", ["plain", "normalised"])
@pytest.mark.parametrize("feedback,masked", [("station", False), ("all", False), ("station", True)])
def test_one_online_update_is_the_step_computed_from_autograd(update, feedback, masked):
    theta, feedback_of, j, inputs = _setup(feedback, seed=1)
    free = LAYOUT.own_weights() if masked else np.ones(theta.size, bool)
    if masked:
        theta = np.where(free, theta, 0.0)
    kernel = _kernel(theta, feedback_of, free)
    for u in inputs:
        kernel.forward(u)
    error = np.array([0.3, -1.2, 0.05, 0.7])
    before = kernel.theta.copy()
    kernel.learn(error, 0.01, 0.0, update == "normalised")
    _, jacobian = _autograd_jacobian(theta, j, inputs)
    jacobian = jacobian * free[None, :]  # only the free weights move
    if update == "plain":  # theta += lr dy/dtheta' e: descends L = -e . y
        expected = 0.01 * jacobian.T @ error
    else:  # the least-norm step that moves y by lr e to first order
        expected = jacobian.T @ np.linalg.solve(EPS * np.eye(4) + jacobian @ jacobian.T, 0.01 * error)
        assert np.allclose(jacobian @ expected, 0.01 * error, rtol=1e-6, atol=0)
    assert np.abs((kernel.theta - before) - expected).max() <= 1e-12 * max(1e-3, np.abs(expected).max())
    if masked:
        assert not kernel.theta[~free].any()


@pytest.mark.parametrize("feedback", ["station", "all"])
def test_recurrence_bound_holds_after_learning(feedback):
    theta, feedback_of, _, inputs = _setup(feedback, seed=2, scale=1.0)
    kernel = _kernel(theta * 5, feedback_of)
    for u in inputs:
        kernel.forward(u)
        kernel.learn(np.ones(4), 0.5, 0.0, True, 0.0, 0.95)
        norms = np.abs(kernel.WH).sum(axis=1)
        gain = 0.7 + 0.8 * (norms.max() if feedback == "station" else norms.sum())
        assert gain <= 0.95 + 1e-12


# -- the structural reduction: coupling none is the decoupled nn at every corner ------------------

@pytest.mark.parametrize("vehicle,road", [("full_bus", "pothole"), ("half_bus", "bump")])
def test_cross_station_weights_held_at_zero_give_the_decoupled_nn(vehicle, road):
    decoupled = run_fast_bus_episode(_config(vehicle), "nn", road, seed=0)
    own = _config(vehicle).controllers["nn"]["weights"]  # the vehicle's decoupled nn weights, at every station
    masked = run_fast_bus_episode(_config(vehicle, "controllers.nn_coupled.coupling=none",
                                          f"controllers.nn_coupled.weights={own}"), "nn_coupled", road, seed=0)
    assert decoupled.ok and masked.ok
    a, b = decoupled.trace.to_array(), masked.trace.to_array()
    assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max()
    forces = [f"F_{c}" for c in mb.CORNERS[vehicle]]
    assert np.abs(decoupled.trace[forces[0]]).max() > 1000  # the networks did act


def test_coupled_network_starts_as_the_decoupled_one_and_learns_cross_station_weights():
    own = _config("full_bus").controllers["nn"]["weights"]  # a decoupled file: cross-station weights start at zero
    config = _config("full_bus", f"controllers.nn_coupled.weights={own}")
    coupled_nn = build_bus_controller(config, "nn_coupled")
    assert isinstance(coupled_nn, NeuralCoupled) and not coupled_nn.cross_station_weights().any()
    decoupled = run_fast_bus_episode(config, "nn", "pothole", seed=0).trace
    full = run_fast_bus_episode(config, coupled_nn, "pothole", seed=0).trace
    cross = coupled_nn.cross_station_weights()
    assert np.abs(cross).max() > 1e-6  # coupling grew on line
    corner = "F_fl"
    assert full[corner][0] == decoupled[corner][0]  # the first force: the same network
    assert np.abs(np.asarray(full[corner]) - np.asarray(decoupled[corner])).max() > 1.0  # then coupling acts
    limit = config.actuator.force_limit_n
    assert all(np.abs(full[f"F_{c}"]).max() <= limit for c in mb.CORNERS["full_bus"])


def test_forces_are_p_plus_network_clipped_per_corner():
    config = _config("full_bus", "actuator.force_limit_n=500.0")
    controller = coupled.make_coupled("nn_coupled", bus_parameters(config, "full_bus"), 1e-3,
                                      config.controllers["nn_coupled"], 500.0)
    observation = {name: np.array([0.1, -0.002, 0.0, 0.03]) for name in
                   ("suspension_deflection", "suspension_velocity", "body_acceleration", "body_velocity",
                    "wheel_acceleration", "wheel_velocity")}
    force = controller(observation)
    force_p, force_nn = controller.components
    assert np.allclose(force_p, -126143.0 * observation["suspension_deflection"], rtol=1e-15)
    assert np.array_equal(force, np.clip(force_p + force_nn, -500.0, 500.0))
    assert force[0] == -500.0 and force[3] == -500.0  # F_P alone is -12.6 kN and -3.8 kN there
    theta = controller.kernel.theta.copy()
    assert controller.cross_station_weights().any() or not np.array_equal(theta, controller._initial_theta)  # learnt
    frozen = coupled.make_coupled("nn_coupled", bus_parameters(config, "full_bus"), 1e-3,
                                  {**config.controllers["nn_coupled"], "learn_online": False}, 500.0)
    for _ in range(3):
        frozen(observation)
    assert np.array_equal(frozen.kernel.theta, frozen._initial_theta)


# -- the command line ---------------------------------------------------------------------------

@pytest.mark.parametrize("vehicle", ["half_bus", "full_bus"])
def test_sim_run_runs_it(tmp_path, capsys, vehicle):
    out = tmp_path / vehicle
    assert run.main(["--vehicle", vehicle, "--ctrl", "nn_coupled", "--road", "pothole", "--out", str(out),
                     "--duration", "0.3"]) == 0
    document = json.loads((out / "metrics.json").read_text())
    assert document["status"] == "ok" and document["controller"] == "nn_coupled"


def test_bus_ctrl_all_runs_it(tmp_path, capsys):
    out = tmp_path / "all"
    assert run.main(["--vehicle", "half_bus", "--ctrl", "all", "--road", "pothole", "--out", str(out),
                     "--duration", "0.25"]) == 0
    assert "| nn_coupled " in capsys.readouterr().out
    assert json.loads((out / "nn_coupled" / "metrics.json").read_text())["status"] == "ok"


DECOUPLED = "weights=controllers/weights/nn_full_bus.pt"  # a decoupled nn's file, placed at every station


@pytest.mark.parametrize("setting,words", [
    ("coupling=some", "controllers.nn_coupled.coupling: 'some' must be one of full, none"),
    ("output_feedback=sum", "output_feedback: 'sum' must be one of station, all"),
    ("n_linear_per_station=0", "n_linear_per_station: 0 must be >= 1"),
    ("n_nonlinear_per_station=200", "more than 100 hidden neurons a station"),
    ("learning_rate=-0.1", "learning_rate: -0.1 must be >= 0"),
    ("momentum=1.0", "momentum: 1.0 must be in [0, 1)"),
    ("recurrence_bound=0.5", "recurrence_bound: 0.5 must be in (beta=0.8, 1) or null"),
    ("inputs.road_height=1.0", "inputs.road_height: 1.0 is not a sensor"),
    ("weights=missing.pt", "missing.pt: weights file not found"),
    (f"n_linear_per_station=5 {DECOUPLED}", "WI1 has shape (6, 4), controllers.nn_coupled wants (5, 4) a station"),
    (f"output_feedback=all {DECOUPLED}", "the stations share one bound"),  # the decoupled weights break it 4x over
    # the default: the whole-bus network trained on the full bus (python -m sim.train --ctrl nn_coupled)
    ("n_linear_per_station=5", "WI1 has shape (24, 16), controllers.nn_coupled wants (20, 16)"),
    ("output_feedback=all", "weights were trained with output_feedback='station'"),
    ("coupling=none", "coupling: none holds those at zero"),
    ("weights=controllers/weights/nn_coupled_half_bus.pt", "a coupled network of 2 stations; this vehicle has 4"),
    ("bogus=1", "controllers.nn_coupled.bogus: unknown key"),
])
def test_bad_config_is_one_line_and_exit_2(tmp_path, capsys, setting, words):
    out = tmp_path / "x"
    assert run.main(["--vehicle", "full_bus", "--ctrl", "nn_coupled", "--road", "pothole", "--out", str(out),
                     "--duration", "0.1", *(a for part in setting.split() for a in ("--set", f"controllers.nn_coupled.{part}"))]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err
    assert not out.exists()


def test_coupled_table_reads_the_iso_road_and_labels_variants_by_their_controller(tmp_path, capsys):
    from sim.analysis import coupled_table

    for label, extra in (("nn", ["--ctrl", "nn"]), ("nn_coupled_frozen", ["--ctrl", "nn_coupled", "--set",
                                                                          "controllers.nn_coupled.learn_online=false"])):
        assert run.main(["--vehicle", "full_bus", "--road", "iso", *extra, "--out", str(tmp_path / "iso" / label),
                         "--duration", "0.1"]) == 0
    capsys.readouterr()
    assert coupled_table.main([str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("**iso**")
    assert "| nn | decoupled | " in out and "| nn_coupled_frozen | coupled | " in out


def test_all_ones_feedback_runs_from_random_weights(tmp_path):
    config = _config("full_bus", "controllers.nn_coupled.output_feedback=all", "controllers.nn_coupled.weights=null")
    result = run_fast_bus_episode(config, "nn_coupled", "pothole", seed=0)
    assert result.ok
