"""The network trained on the comfort objective (issue 24): the differentiable rollout against MuJoCo and the
reference, the Wk filter, the descent, and the weights file through sim.train and sim.run."""

import numpy as np
import pytest
import torch

from controllers import recurrent_hybrid as rh
from models.vehicle import from_plant
from sim import run, train
from sim.analysis import reference as ref
from sim.analysis.comfort import weighted_acceleration
from sim.config import load_config
from sim.roads.base import BumpRoad
from sim.suite import comfort_cost as cc
from sim.suite import comfort_rollout as cr
from sim.suite import comfort_training
from sim.suite.fast_episode import run_fast_episode

STEPS = 1500
ROAD = BumpRoad(0.08, 3.0, 10.0, 2.0)
T = np.arange(STEPS) * 1e-3
FORCES = 3000.0 * np.sin(2 * np.pi * 1.3 * T) + 1500.0 * np.sin(2 * np.pi * 7.0 * T)  # a fixed sequence, N


class Replay:
    """Applies FORCES, one per control period, whatever it observes."""

    name = "replay"

    def __init__(self):
        self.k = 0

    def reset(self):
        self.k = 0

    def __call__(self, observation):
        self.k += 1
        return FORCES[self.k - 1]


def _config(*overrides):
    return load_config(None, [f"simulation.duration_s={STEPS * 1e-3!r}", *overrides])


def _held(matrices, free, forces):
    """The rollout's plant (free response plus the held forces), in numpy."""
    held, states = np.zeros(4), []
    for k, force in enumerate(forces):
        states.append(free[k] + held)
        held = matrices.phi @ held + matrices.gamma * force
    return np.array(states)


def test_the_rollouts_plant_is_mujocos_and_the_references_for_a_fixed_force_sequence():
    """The exact discretisation (ZOH force, the plate's quadratic drive) against MuJoCo's RK4 run: 1e-7 of
    each column's peak (measured 1.7e-8, on Y2'); against the reference's continuous road (DOP853), which
    MuJoCo's plate follows piecewise-quadratically: 1e-6 (measured 2.7e-7, on Y2', as MuJoCo's own run is)."""
    config = _config()
    matrices = cr.loop_matrices(config.plant, config.simulation.timestep_s, config.simulation.control_period_s)
    states = _held(matrices, cr.free_response(matrices, [ROAD], STEPS).free[:, 0], FORCES)
    trace = run_fast_episode(config, Replay(), "bump", 0, road_profile=ROAD).trace
    exact = ref.simulate(from_plant(config.plant), ref.profile_road(ROAD), 1e-3, STEPS, forces_n=FORCES[:, None])
    for i, name in enumerate(("Y1", "Y1_dot", "Y2", "Y2_dot")):
        peak = np.max(np.abs(trace[name]))
        assert np.max(np.abs(states[:, i] - trace[name])) < 1e-7 * peak, name
        assert np.max(np.abs(states[:, i] - exact[name])) < 1e-6 * peak, name
    acc = states @ matrices.a[1] + FORCES / matrices.m1
    assert np.max(np.abs(acc - trace["body_acc"])) < 1e-7 * np.max(np.abs(trace["body_acc"]))


def test_the_rollout_of_the_shipped_network_is_the_frozen_nn_run_in_mujoco():
    """The loop's sampling (the inputs at the period's start, the body acceleration under the last force, the P
    term, the clip) and Eqs. 3-5 over a batch: the force of the frozen shipped nn to 1e-7 of its peak."""
    config = _config("controllers.nn.learn_online=false")
    params = config.controllers["nn"]
    matrices = cr.loop_matrices(config.plant, 1e-3, 1e-3)
    rows = cr.observation_rows(matrices, dict(params["inputs"]))
    scheme = cr.Scheme(params["kp"], params["force_scale_n"], config.actuator.force_limit_n, params["alpha"],
                       params["beta"])
    weights = rh.load_weights("controllers/weights/nn_default.pt")["weights"]
    other = BumpRoad(-0.05, 2.0, 15.0, 1.0)
    simulated = cr.rollout(weights, scheme, matrices, rows, cr.free_response(matrices, [ROAD, other], STEPS))
    for i, road in enumerate((ROAD, other)):
        trace = run_fast_episode(config, "nn", "bump", 0, road_profile=road).trace
        assert np.max(np.abs(trace["F"])) > 5000.0
        np.testing.assert_allclose(simulated["force"][:, i, 0].numpy(), trace["F"], rtol=0, atol=1e-7 * 20000.0)
        np.testing.assert_allclose(simulated["body_acc"][:, i, 0].numpy(), trace["body_acc"], rtol=0,
                                   atol=1e-7 * np.max(np.abs(trace["body_acc"])))


def test_the_state_space_wk_filter_is_comforts_filter():
    acc = np.random.RandomState(1).standard_normal(3000)
    h = torch.as_tensor(cc.impulse_response(cc.wk_state_space(1000.0), acc.size))
    ours = cc.weighted(torch.as_tensor(acc)[:, None], h)[:, 0].numpy()
    expected = weighted_acceleration(acc, 1000.0)
    assert np.max(np.abs(ours - expected)) < 1e-10 * np.max(np.abs(expected))


def test_the_batched_network_step_is_the_network_of_record():
    """The rollout's batched Eqs. 3-5 against RecurrentHybrid.forward, on the inputs the rollout fed it."""
    network = rh.RecurrentHybrid(rh.Sizes(4, 6, 6), 0.8, 0.8)
    rh.initialise(network, 3, 0.3)
    weights = {k: getattr(network, k).detach() for k in rh.WEIGHT_NAMES}
    config = _config()
    matrices = cr.loop_matrices(config.plant, 1e-3, 1e-3)
    rows = cr.observation_rows(matrices, dict(config.controllers["nn"]["inputs"]))
    scheme = cr.Scheme(0.0, 10000.0, None, 0.8, 0.8)
    batch = cr.free_response(matrices, [ROAD], 300)
    out = cr.rollout(weights, scheme, matrices, rows, batch)
    x, force = out["state"][:, 0].numpy(), out["force"][:, 0, 0].numpy()
    previous = np.concatenate([[0.0], force[:-1]])
    inputs = torch.as_tensor(x @ rows[0, :, :4].T + previous[:, None] * rows[0, :, 4])
    with torch.no_grad():
        y, _ = network(inputs)
    np.testing.assert_allclose(force, 10000.0 * y[:, 0].numpy(), rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("barrier", [True, False], ids=["barrier", "no_barrier"])
def test_a_short_descent_reduces_the_cost_and_keeps_the_recurrence_bound(barrier):
    config = load_config()
    network = rh.RecurrentHybrid(rh.Sizes(4, 6, 6), 0.8, 0.8)
    rh.initialise(network, 0, 0.1)
    weights = cc.CostWeights(barrier=barrier)
    log = comfort_training.train(network, config, 0.5, 0, 4, weights, roads=2)
    assert log.failed is None and len(log.costs) == 5
    assert log.costs[-1] < 0.5 * log.costs[0], log.costs
    assert network.recurrence_gain() <= 0.95
    terms = log.final_terms
    parts = sum(v for k, v in terms.items() if k not in ("total", "stop"))
    assert terms["total"] == pytest.approx(parts + (terms["stop"] if barrier else 0.0), rel=1e-12)


def test_the_trained_file_runs_frozen_through_sim_run_and_refuses_otherwise(tmp_path, capsys):
    out = tmp_path / "comfort.pt"
    assert train.main(["--ctrl", "nn", "--objective", "comfort", "--iterations", "2", "--episode-s", "0.3",
                       "--quiet", "--out", str(out)]) == 0
    document = rh.load_weights(out)
    assert document["training"]["objective"] == "comfort" and document["training"]["kp"] == 126143.0
    assert document["training"]["cost_last"] < document["training"]["cost_first"]
    capsys.readouterr()
    base = ["--ctrl", "nn", "--duration", "0.3", "--out", str(tmp_path / "runs"), "--set",
            f"controllers.nn.weights={out}"]
    assert run.main([*base, "--set", "controllers.nn.learn_online=false"]) == 0
    for extra, words in ((["--set", "controllers.nn.learn_online=false", "--set", "controllers.nn.kp=0.0"],
                          "beside kp=126143.0; controllers.nn.kp is 0.0"),
                         ([], "set controllers.nn.learn_online=false")):
        capsys.readouterr()
        assert run.main([*base, *extra]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and words in err, err


def test_nn_coupled_given_the_comfort_file_runs_it_frozen_beside_its_kp_only():
    """nn_coupled places a decoupled file at every station and learns on line by default: a comfort-trained file
    is refused as controllers.nn refuses it, and runs frozen beside the kp it was trained with."""
    from sim.errors import ConfigError
    from sim.suite.episode import build_vehicle_controller

    shipped = "controllers.nn_coupled.weights=controllers/weights/nn_comfort.pt"
    for extra, words in (([], "set controllers.nn_coupled.learn_online=false"),
                         (["controllers.nn_coupled.learn_online=false", "controllers.nn_coupled.kp=0.0"],
                          "controllers.nn_coupled.kp is 0.0")):
        config = load_config(None, ["run.vehicle=full_bus", shipped, *extra])
        with pytest.raises(ConfigError, match=words):
            build_vehicle_controller(config, "nn_coupled")
    frozen = load_config(None, ["run.vehicle=full_bus", shipped, "controllers.nn_coupled.learn_online=false"])
    assert build_vehicle_controller(frozen, "nn_coupled").weights_path.name == "nn_comfort.pt"


@pytest.mark.parametrize("argv,words", [
    (["--objective", "joy"], "--objective 'joy': choose one of fel, comfort"),
    (["--objective", "comfort", "--ctrl", "nn_coupled", "--vehicle", "half_bus"],
     "--objective comfort trains the decoupled nn"),
    (["--objective", "comfort", "--ctrl", "rl"], "--objective comfort: for --ctrl nn"),
    (["--objective", "comfort", "--set", "nonlinear.bump_stops=true"], "nonlinear.bump_stops: true"),
    (["--no-barrier"], "--no-barrier: a term of --objective comfort's cost"),
    (["--objective", "comfort", "--episode-s", "61"], "--episode-s 61: at most 60 s with --objective comfort"),
    (["--objective", "comfort", "--vehicle", "full_bus", "--episode-s", "16"],
     "--episode-s 16: at most 15 s with --objective comfort on the full_bus"),
    (["--objective", "comfort", "--set", "sensors.body_velocity_std_m_s=0.01"], "sensors.body_velocity_std_m_s: 0.01"),
    (["--objective", "comfort", "--set", "controllers.nn.inputs.wheel_velocity=0.1"],
     "controllers.nn.inputs.wheel_velocity: 0.1; --objective comfort models the inputs"),
])
def test_bad_comfort_training_input_is_one_line_and_exit_2(tmp_path, capsys, argv, words):
    out = tmp_path / "w.pt"
    assert train.main([*argv, "--iterations", "2", "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err
    assert not out.exists()


@pytest.mark.parametrize("vehicle,kp,limit", [("quarter_bus", 126143.0, 20000.0), ("quarter_bus", 0.0, None),
                                              ("quarter_bus", 126143.0, 3000.0), ("half_bus", 126143.0, 3000.0),
                                              ("full_bus", 126143.0, 3000.0)],
                         ids=["p_term_20kN", "no_p_term_unlimited", "saturating", "half_bus_saturating",
                              "full_bus_saturating"])
def test_the_compiled_adjoint_is_autograds_gradient(vehicle, kp, limit):
    """The compiled rollout and its hand-written backward pass against torch.autograd through the readable rollout
    (on a bus: every corner's network, the worst seat's term): the cost to 1e-12, every weight's gradient to 1e-9
    of its largest entry (measured 2e-13)."""
    config = load_config(None, [f"run.vehicle={vehicle}"])
    duration, roads = (0.6, 4) if vehicle == "quarter_bus" else (0.4, 2)
    scheme, matrices, rows, batch, h = comfort_training.setup(config, duration, 3, roads, vehicle)
    scheme = cr.Scheme(kp, scheme.force_scale_n, limit, scheme.alpha, scheme.beta)
    network = rh.RecurrentHybrid(rh.Sizes(4, 6, 6), 0.8, 0.8)
    rh.initialise(network, 1, 0.1)
    weights = {k: getattr(network, k) for k in rh.WEIGHT_NAMES}
    simulated = cr.rollout(weights, scheme, matrices, rows, batch)
    expected = cc.cost_terms(simulated, h, cc.CostWeights())
    expected["total"].backward()
    if limit == 3000.0:  # the clip is met: its mask is tested
        assert float((simulated["force"].detach().abs() == limit).double().mean()) > 0.02
    from sim.suite import comfort_adjoint

    terms, grads = comfort_training.cost_and_gradient({k: v.detach().numpy() for k, v in weights.items()}, scheme,
                                                      matrices, rows, batch, h, comfort_adjoint.inputs_of(batch, rows))
    assert terms["total"] == pytest.approx(float(expected["total"].detach()), rel=1e-12)
    for name in rh.WEIGHT_NAMES:
        reference = weights[name].grad.numpy()
        assert np.max(np.abs(grads[name] - reference)) <= 1e-9 * np.max(np.abs(reference)), name


# -- the shipped file: configs/nn_comfort.yaml runs it; it is what its documented command writes -----------------

SHIPPED = "controllers/weights/nn_comfort.pt"


def test_the_shipped_comfort_weights_run_from_their_config_and_name_the_documented_command(tmp_path):
    import pathlib

    training = rh.load_weights(SHIPPED)["training"]
    assert training["objective"] == "comfort" and training["seed"] == 0 and training["kp"] == 126143.0
    page = pathlib.Path("docs/nn.md").read_text()
    assert f"`{training['command'].replace(' --quiet', '')}`" in page, training["command"]
    assert run.main(["--ctrl", "nn", "--config", "configs/nn_comfort.yaml", "--duration", "0.3", "--out",
                     str(tmp_path / "runs")]) == 0


@pytest.mark.slow  # about 45 s: the whole documented training
def test_the_shipped_comfort_weights_are_what_their_command_writes(tmp_path):
    """Seed 0's 2000 Adam steps again. The compiled kernels are scalar loops (no BLAS) and torch's part is the
    cost's FFT: on this machine the weights come back bit for bit; elsewhere rounding may differ, so 1e-6."""
    import shlex

    argv = shlex.split(rh.load_weights(SHIPPED)["training"]["command"])[3:]  # after "python -m sim.train"
    argv[argv.index("--out") + 1] = str(tmp_path / "again.pt")
    assert train.main(argv) == 0
    a, b = (rh.load_weights(p)["weights"] for p in (SHIPPED, tmp_path / "again.pt"))
    for name in rh.WEIGHT_NAMES:
        assert float((a[name] - b[name]).abs().max()) <= 1e-6 * float(a[name].abs().max()), name


def test_the_barrier_counts_travel_beyond_60_mm_and_no_barrier_leaves_it_out():
    """A record of constant 70 mm travel: the barrier's term is (10 mm / 2 mm)^2 = 25, the travel's (70/50)^2."""
    steps = 100
    run = {"deflection": torch.full((steps, 1), 0.07, dtype=torch.float64),
           "tyre_deflection": torch.zeros(steps, 1, dtype=torch.float64),
           "force": torch.zeros(steps, 1, dtype=torch.float64), "body_acc": torch.zeros(steps, 1, dtype=torch.float64)}
    h = torch.zeros(steps, dtype=torch.float64)
    with_barrier = cc.cost_terms(run, h, cc.CostWeights())
    assert float(with_barrier["stop"]) == pytest.approx(25.0) and float(with_barrier["travel"]) == pytest.approx(1.96)
    assert float(with_barrier["total"]) == pytest.approx(26.96)
    without = cc.cost_terms(run, h, cc.CostWeights(barrier=False))
    assert float(without["stop"]) == pytest.approx(25.0) and float(without["total"]) == pytest.approx(1.96)
