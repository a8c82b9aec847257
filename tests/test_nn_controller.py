"""The neural controller of Fig. 3: config, weights files, the CLI, and torch staying out of pid runs."""

import pathlib
import pickle
import re
import subprocess
import sys

import numpy as np
import pytest
import torch

import controllers
from controllers import nn as nn_controller
from controllers import recurrent_hybrid as rh
from sim import run
from sim.config import load_config
from sim.suite.episode import build_controller, run_episode
from sim.errors import ConfigError
from sim.suite.tasks import OBSERVATIONS

ROOT = pathlib.Path(__file__).resolve().parent.parent

SHORT = ["--duration", "0.3"]


def _observation(deflection=0.01, rate=-0.1):
    values = dict.fromkeys(OBSERVATIONS, 0.0)
    values.update(suspension_deflection=deflection, suspension_velocity=rate, body_acceleration=0.5)
    return {name: np.array(value) for name, value in values.items()}


def test_nn_is_registered_lazily():
    assert "nn" in controllers.names()
    assert controllers.controller_class("nn") is nn_controller.NeuralController


def test_force_is_p_plus_network_and_learning_moves_the_weights():
    controller = build_controller(load_config(), "nn")
    force = controller(_observation())
    force_p, force_nn = controller.components
    assert force_p == pytest.approx(-126143.0 * 0.01)
    assert force == pytest.approx(force_p + force_nn)
    before = controller.kernel.theta.copy()
    controller(_observation())
    assert not np.array_equal(before, controller.kernel.theta)
    controller.reset()  # back to the loaded weights
    np.testing.assert_array_equal(controller.kernel.theta, controller._initial_theta)


def test_frozen_weights_do_not_learn():
    controller = build_controller(load_config(overrides=["controllers.nn.learn_online=false"]), "nn")
    before = controller.kernel.theta.copy()
    for _ in range(5):
        controller(_observation())
    np.testing.assert_array_equal(before, controller.kernel.theta)


def test_same_seed_same_episode():
    config = load_config(overrides=["simulation.duration_s=0.3"])
    a, b = (run_episode(config, "nn", "bump", 4) for _ in range(2))
    np.testing.assert_array_equal(a.trace.to_array(), b.trace.to_array())


@pytest.mark.parametrize("override, message", [
    ("controllers.nn.update=sgd", r"controllers.nn.update: 'sgd' must be one of plain, normalised"),
    ("controllers.nn.activation=relu", r"controllers.nn.activation: 'relu' must be one of tanh"),
    ("controllers.nn.recurrence_bound=1.5", r"controllers.nn.recurrence_bound: 1.5 must be in \(beta=0.8, 1\)"),
    ("controllers.nn.n_linear=0", r"controllers.nn.n_linear: 0 must be >= 1"),
    ("controllers.nn.inputs.road_height=1.0", r"controllers.nn.inputs.road_height: 1.0 is not a sensor"),
    ("controllers.nn.inputs.body_velocity=0", r"controllers.nn.inputs.body_velocity: 0 must be a number > 0"),
    ("controllers.nn.inputs={suspension_deflection: null, suspension_velocity: null, body_velocity: null, "
     "body_acceleration: null}", r"controllers.nn.inputs: .* leaves no input \(every scale null\)"),
    ("controllers.nn.weights=3", r"controllers.nn.weights: 3 must be a string"),
    ("controllers.nn.learn_online=1", r"controllers.nn.learn_online: 1 must be true or false"),
    ("controllers.nn.eta=1", r"controllers.nn.eta: unknown key"),
], ids=["update", "activation", "bound", "size", "sensor", "scale", "no input", "weights", "bool", "unknown"])
def test_bad_parameters_are_one_line_config_errors(override, message):
    with pytest.raises(ConfigError, match=message):
        build_controller(load_config(overrides=[override]), "nn")


def test_a_skyhook_teacher_is_the_skyhook_controller_beside_the_network():
    """``teacher: skyhook`` (issue 24): the feedback force, which is also the network's error, is skyhook's
    -c_sky Y1' (``controllers.skyhook`` computes it here, independently), on one bus and on three at once."""
    config = load_config(overrides=["controllers.nn.teacher=skyhook", "controllers.nn.c_sky=12000.0",
                                    "controllers.skyhook.c_sky=12000.0"])
    network, skyhook = build_controller(config, "nn"), build_controller(config, "skyhook")
    observation = {**_observation(), "body_velocity": np.array(0.23)}
    force = network(observation)
    assert network.components[0] == pytest.approx(skyhook(observation), rel=1e-15)
    assert force == pytest.approx(sum(network.components))
    three = {k: np.full(3, float(v)) * (np.arange(3) + 1.0) for k, v in observation.items()}
    network = build_controller(config, "nn")
    network(three)
    np.testing.assert_allclose(network.components[0], -12000.0 * three["body_velocity"], rtol=1e-15)
    with pytest.raises(ConfigError, match=r"controllers.nn.teacher: 'pid' must be one of p, skyhook, lqr"):
        build_controller(load_config(overrides=["controllers.nn.teacher=pid"]), "nn")


def test_an_lqr_teacher_is_the_lqr_controller_beside_the_network():
    """``teacher: lqr``: the feedback force is controllers.lqr's (its default design, unclipped), its
    tyre-deflection estimator carried from step to step and reset with the network."""
    config = load_config(overrides=["controllers.nn.teacher=lqr", "actuator.force_limit_n=null"])
    network, lqr = build_controller(config, "nn"), build_controller(config, "lqr")
    steps = [{**_observation(deflection=0.01 * i, rate=0.1), "body_velocity": np.array(0.05 * i),
              "wheel_acceleration": np.array(-2.0 * i), "wheel_velocity": np.array(0.3)} for i in range(1, 4)]
    for observation in steps:
        network(observation)
        assert network.components[0] == pytest.approx(lqr(observation), rel=1e-14)
    network.reset()
    lqr.reset()
    network(steps[2])
    assert network.components[0] == pytest.approx(lqr(steps[2]), rel=1e-14)


def test_a_null_scale_takes_an_input_away():
    """The config merges mappings, so ``inputs.<sensor>: null`` is how a run keeps fewer inputs (the
    input ablation of bench/nn_inputs.py): the network then has that many input weights."""
    config = load_config(overrides=["controllers.nn.weights=null", "controllers.nn.inputs.body_velocity=null",
                                    "controllers.nn.inputs.body_acceleration=null"])
    controller = build_controller(config, "nn")
    assert controller.input_names == ("suspension_deflection", "suspension_velocity")
    assert controller.network.WI1.shape[1] == 2
    with pytest.raises(ConfigError, match=r"weights were trained on inputs"):  # the shipped file has four
        build_controller(load_config(overrides=["controllers.nn.inputs.body_velocity=null"]), "nn")


# -- weights files --------------------------------------------------------------------------
def test_weights_round_trip(tmp_path):
    config = load_config(overrides=["controllers.nn.weights=null", "controllers.nn.init_seed=3"])
    controller = build_controller(config, "nn")
    for _ in range(20):
        controller(_observation(rate=0.2))  # learn something first
    path = tmp_path / "w.pt"
    controller.save(path, config.to_dict(), {"iterations": 20})
    document = rh.load_weights(path)
    assert document["config"]["controllers"]["nn"]["init_seed"] == 3
    assert document["training"] == {"iterations": 20}
    loaded = build_controller(load_config(overrides=[f"controllers.nn.weights={path}"]), "nn")
    np.testing.assert_array_equal(loaded.kernel.theta, controller.kernel.theta)
    assert loaded(_observation()) == build_controller(
        load_config(overrides=[f"controllers.nn.weights={path}"]), "nn")(_observation())


def test_shipped_weights_load_and_name_their_training():
    document = rh.load_weights(ROOT / "controllers/weights/nn_default.pt")
    assert document["training"]["iterations"] >= 50000
    assert document["config"]["controllers"]["nn"]["update"] == "normalised"


def _bad_weights(kind, path):
    if kind == "missing":
        return path / "nowhere.pt"
    target = path / f"{kind}.pt"
    if kind == "corrupt":
        target.write_bytes(b"\x80\x04 this is not a torch file")
    elif kind == "truncated":
        good = (ROOT / "controllers/weights/nn_default.pt").read_bytes()
        target.write_bytes(good[: len(good) // 2])
    elif kind == "other_network":
        torch.save(torch.nn.Linear(4, 1).state_dict(), target)
    elif kind == "sizes":
        network = rh.RecurrentHybrid(rh.Sizes(4, 5, 6), 0.8, 0.8)
        inputs = ["suspension_deflection", "suspension_velocity", "body_velocity", "body_acceleration"]
        rh.save_weights(target, network, inputs, {}, {})
    elif kind == "inputs":
        rh.save_weights(target, rh.RecurrentHybrid(rh.Sizes(4, 6, 6), 0.8, 0.8),
                        ["wheel_velocity"] * 4, {}, {})
    elif kind == "pickle":
        target.write_bytes(pickle.dumps({"format": rh.FORMAT, "payload": object}))
    elif kind in ("complex", "sparse", "unbounded"):
        good = ROOT / "controllers/weights/nn_default.pt"
        document = torch.load(good, weights_only=True)
        if kind == "complex":
            document["weights"]["WH1"] = document["weights"]["WH1"].to(torch.complex128)
        elif kind == "sparse":
            document["weights"]["WI1"] = document["weights"]["WI1"].to_sparse()
        else:
            document["weights"]["WH2"] = document["weights"]["WH2"] * 100.0
        torch.save(document, target)
    return target


@pytest.mark.parametrize("kind, message", [
    ("missing", r"nowhere.pt: weights file not found"),
    ("corrupt", r"corrupt.pt: not a readable torch weights file"),
    ("truncated", r"truncated.pt: not a readable torch weights file"),
    ("other_network", r"other_network.pt: not recurrent-hybrid weights \(format None"),
    ("sizes", r"sizes.pt: WI1 has shape \(5, 4\), controllers.nn wants \(6, 4\)"),
    ("inputs", r"inputs.pt: weights were trained on inputs \['wheel_velocity'"),
    ("pickle", r"pickle.pt: not a readable torch weights file"),
    ("complex", r"complex.pt: WH1 must be a dense real floating-point CPU matrix"),
    ("sparse", r"sparse.pt: WI1 must be a dense real floating-point CPU matrix"),
    ("unbounded", r"unbounded.pt: the weights break the recurrence bound: beta \+ alpha \|\|WH\|\|_1 = "),
])
def test_each_bad_weights_file_is_one_line_and_exit_2(tmp_path, capsys, kind, message):
    path = _bad_weights(kind, tmp_path)
    code = run.main(["--ctrl", "nn", "--weights", str(path), "--out", str(tmp_path / "out"), *SHORT])
    error = capsys.readouterr().err
    assert code == 2
    assert error.count("\n") == 1 and "Traceback" not in error
    assert str(path) in error
    assert re.search(message, error), error
    assert not (tmp_path / "out").exists()  # nothing half-written


def test_cli_runs_nn_with_the_shipped_weights(tmp_path, capsys):
    assert run.main(["--ctrl", "nn", "--out", str(tmp_path / "nn"), *SHORT]) == 0
    assert re.search(r"\| controller +\| +nn \|", capsys.readouterr().out)


def test_paper_values_diverge_and_are_reported_as_failed():
    """Table 2 as published (plain gradient step, error in N): the run fails, it is not hidden."""
    config = load_config("configs/paper.yaml", ["simulation.duration_s=0.5"])
    result = run_episode(config, "nn", "step", 0)
    assert result.status == "failed" and "diverged" in result.message
    assert result.metrics == {}


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_pid_run_never_imports_torch(tmp_path):
    code = (
        "import sys; from sim import run; "
        f"rc = run.main(['--ctrl', 'pid', '--duration', '0.05', '--out', {str(tmp_path / 'pid')!r}]); "
        "assert rc == 0; assert 'torch' not in sys.modules, 'torch imported'; print('no torch')"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert "no torch" in done.stdout


def test_train_checks_its_output_before_training(tmp_path, capsys):
    from sim import train

    blocker = tmp_path / "file"
    blocker.write_text("")
    assert train.main(["--iterations", "10", "--quiet", "--out", str(blocker / "w.pt")]) == 2
    assert "cannot write there" in capsys.readouterr().err


def test_train_says_when_it_rounds_iterations_up(tmp_path, capsys):
    from sim import train

    out = tmp_path / "w.pt"
    assert train.main(["--iterations", "10", "--episode-s", "0.01", "--quiet", "--out", str(out)]) == 0
    assert out.exists() and "10 iterations" not in capsys.readouterr().err
    assert train.main(["--iterations", "15", "--episode-s", "0.01", "--quiet", "--out", str(out)]) == 0
    assert "15 iterations rounded up to 20, 2 whole episodes of 10 steps" in capsys.readouterr().err


def test_one_learning_step_of_the_default_update_is_the_rules_formula_by_hand():
    # The default (normalised) update of docs/nn.md on its first step from rest, worked by hand:
    # h = 0, y = 0 before it, so a = WI u, h' = [a_lin; tanh(a_nl)], y = WH h' and
    #   dy/dWI[i, k] = WH[i] g_i u_k  (g = 1 linear, 1 - tanh^2 non-linear),  dy/dWH[i] = h'_i;
    # e = F_P / force_scale_n, step = eta e q / (1e-8 + |q|^2) (+ mu 0: no last step),
    # theta' = (theta + step)(1 - leakage), WH' scaled down if beta + alpha ||WH'||_1 > rho.
    controller = build_controller(load_config(), "nn")
    params = controller.params
    assert (params.update, params.learning_rate) == ("normalised", 0.01)  # the default rule
    theta = controller.kernel.theta.copy()
    observation = _observation(deflection=0.004, rate=0.05)
    controller(observation)
    u = np.array([float(observation[name]) / params.inputs[name] for name in params.inputs])
    n_hidden = params.n_linear + params.n_nonlinear
    WI, WH = theta[:n_hidden * len(u)].reshape(n_hidden, len(u)), theta[n_hidden * len(u):]
    a = WI @ u
    h = np.concatenate([a[:params.n_linear], np.tanh(a[params.n_linear:])])
    slope = np.concatenate([np.ones(params.n_linear), 1.0 - np.tanh(a[params.n_linear:]) ** 2])
    q = np.concatenate([np.outer(WH * slope, u).ravel(), h])
    error = -params.kp * 0.004 / params.force_scale_n
    expected = (theta + params.learning_rate * error * q / (1e-8 + q @ q)) * (1.0 - params.leakage)
    allowed = (params.recurrence_bound - params.beta) / params.alpha
    norm = np.abs(expected[n_hidden * len(u):]).sum()
    if norm > allowed:
        expected[n_hidden * len(u):] *= allowed / norm
    change = controller.kernel.theta - theta
    assert np.max(np.abs(expected - theta)) > 1e-4  # a step worth comparing (leakage alone moves ~1e-6)
    np.testing.assert_allclose(change, expected - theta, rtol=1e-9, atol=1e-14)
    assert controller.components[1] == pytest.approx(params.force_scale_n * float(WH @ h), rel=1e-12)


def test_training_over_repeated_episodes_shrinks_the_teachers_force():
    # Feedback-error learning (Fig. 3): the P controller's force F_P is the network's error signal,
    # so training on the same road, the weights carried from episode to episode, makes RMS F_P fall.
    from sim.suite.fast_episode import run_fast_episode

    config = load_config(overrides=["simulation.duration_s=1.0", "controllers.nn.weights=null"])
    controller = build_controller(config, "nn")
    rms = []
    for _ in range(4):
        result = run_fast_episode(config, controller, "step", 0)
        assert result.ok
        controller.keep_learnt()
        rms.append(float(np.sqrt(np.mean((controller.params.kp * result.trace.deflection) ** 2))))
    assert all(later < earlier for earlier, later in zip(rms, rms[1:])), rms
    assert rms[-1] < 0.8 * rms[0], rms  # measured 4735 -> 3340 N
