"""rl_coupled: one PPO policy for the whole vehicle in sim.run's loop, the Gymnasium environment's forces.

On the quarter bus it is rl (the same policy file, the same forces); on the half and full bus a policy
of ``sim.train --vehicle V --ctrl rl`` gives in ``run_fast_episode`` the forces the environment
``<vehicle>/Bump-v0`` applies with the same network, each held over the policy's 10 ms.
"""

import numpy as np
import pytest

pytest.importorskip("gymnasium", reason="the rl extra (gymnasium, stable-baselines3) is not installed")
torch = pytest.importorskip("torch", reason="torch is not installed")

import gymnasium as gym  # noqa: E402

import sim.envs  # noqa: E402,F401  (registers the environments)
from controllers.rl import load_policy  # noqa: E402
from sim.config import load_config  # noqa: E402
from sim.errors import UserError  # noqa: E402
from sim.suite.episode import build_vehicle_controller  # noqa: E402
from sim.suite.fast_episode import run_fast_bus_episode, run_fast_episode  # noqa: E402


@pytest.fixture(scope="module")
def bus_policies(tmp_path_factory):
    """A short PPO run's policy file per bus (2 rollouts of 8 buses; what the test needs is a network)."""
    from sim import train as train_cli

    folder, files = tmp_path_factory.mktemp("rl_coupled"), {}
    for vehicle in ("half_bus", "full_bus"):
        files[vehicle] = folder / f"{vehicle}.pt"
        assert train_cli.main(["--vehicle", vehicle, "--ctrl", "rl", "--iterations", "1024", "--envs", "8",
                               "--episode-s", "1", "--quiet", "--out", str(files[vehicle])]) == 0
    return files


def test_on_the_quarter_bus_it_is_rl():
    config = load_config(None, ["simulation.duration_s=1.0"])
    rl, coupled = (run_fast_episode(config, name, "bump", 0) for name in ("rl", "rl_coupled"))
    assert rl.ok and coupled.ok
    assert np.array_equal(rl.trace.F, coupled.trace.F) and np.array_equal(rl.trace.Y1, coupled.trace.Y1)
    assert np.abs(rl.trace.F).max() > 100.0  # the shipped policy acts


@pytest.mark.parametrize("vehicle", ["half_bus", "full_bus"])
def test_on_a_bus_it_gives_the_environments_forces(bus_policies, vehicle):
    path = bus_policies[vehicle]
    config = load_config(None, [f"run.vehicle={vehicle}", "simulation.duration_s=1.0",
                                f"controllers.rl_coupled.weights={path}"])
    run = run_fast_bus_episode(config, "rl_coupled", "bump", seed=0)
    assert run.ok
    data = torch.load(path, weights_only=True)
    stations = data["stations"]
    forces_run = np.stack([run.trace[f"F_{s}"] for s in stations], axis=1)  # (rows, stations)
    held = forces_run.reshape(100, 10, len(stations))
    assert np.all(held == held[:, :1])  # held over the policy's 10 ms
    network, _ = load_policy(path, data["observations"], data["format"], len(stations))
    scales = np.asarray(data["observation_scales"])
    env = gym.make(f"{vehicle}/Bump-v0", episode_s=1.0)
    observation, _ = env.reset(seed=0)
    applied = []
    for _ in range(100):
        with torch.no_grad():
            action = network(torch.from_numpy(observation.astype(np.float64) / scales)[None]).numpy()[0]
        observation, _, _, _, info = env.step(np.clip(action, -1, 1))
        applied.append(info["force_n"])
    np.testing.assert_allclose(held[:, 0], np.array(applied), rtol=1e-4, atol=1.0)


def test_a_policy_of_another_vehicle_is_one_line(bus_policies):
    half = bus_policies["half_bus"]
    full = load_config(None, ["run.vehicle=full_bus", f"controllers.rl_coupled.weights={half}"])
    with pytest.raises(UserError, match=r"not a 'full_bus rl policy v1' file but a 'half_bus rl policy v1' one"):
        build_vehicle_controller(full, "rl_coupled")
    quarter = load_config(None, ["run.vehicle=full_bus", "controllers.rl_coupled.weights=controllers/weights/rl_default.pt"])
    with pytest.raises(UserError, match=r"not a 'full_bus rl policy v1' file but a 'quarter-bus rl policy v1' one"):
        build_vehicle_controller(quarter, "rl_coupled")


@pytest.mark.parametrize("vehicle", ["half_bus", "full_bus"])
def test_each_bus_runs_its_shipped_policy_by_default(vehicle):
    config = load_config(None, [f"run.vehicle={vehicle}", "simulation.duration_s=0.5"])
    controller = build_vehicle_controller(config, "rl_coupled")
    assert controller.params.weights == f"controllers/weights/rl_coupled_{vehicle}.pt"
    run = run_fast_bus_episode(config, "rl_coupled", "bump", seed=0)
    assert run.ok and np.isfinite(run.metrics["rms_heave_acc_m_s2"])


def test_the_bus_cost_is_the_environments_reward():
    """sim.envs.evaluate's cost on the half bus (each term the mean over the stations, averaged over the 1-ms
    rows) against the Gymnasium environment's own reward, stepped every 1 ms with no force: the same cost to
    the one-row offset (a trace row is the state before its step, the reward the state after)."""
    from sim.envs.evaluate import episode_cost

    config = load_config(None, ["run.vehicle=half_bus", "simulation.duration_s=5.0"])
    run = run_fast_bus_episode(config, "passive", "bump", seed=0)
    cost = episode_cost(run.trace, config.rl.reward, ("fl", "rl"))
    env = gym.make("half_bus/Bump-v0", episode_s=5.0, control_period_s=0.001)
    env.reset(seed=0)
    rewards = {term: [] for term in ("comfort", "travel", "tyre", "force")}
    truncated = False
    while not truncated:
        _, _, terminated, truncated, info = env.step(np.zeros(2))
        assert not terminated
        for term in rewards:
            rewards[term].append(-info[f"reward_{term}"])
    for term in ("comfort", "travel", "tyre"):
        assert cost[term] == pytest.approx(np.mean(rewards[term]), rel=1e-3), term  # measured 2-3e-4
    assert cost["force"] == 0.0 == np.max(rewards["force"])
    assert cost["total"] == pytest.approx(sum(cost[t] for t in rewards), rel=1e-12)


@pytest.mark.parametrize("argv, words", [(["--vehicle", "tram"], "--vehicle 'tram': choose one of quarter_bus, half_bus, full_bus"),
                                         (["--vehicle", "full_bus", "--ctrl", "moon"], "unknown controller 'moon'")])
def test_evaluate_refuses_a_bad_vehicle_or_controller_in_one_line(argv, words, capsys):
    from sim.envs import evaluate

    assert evaluate.main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and len(captured.err.strip().splitlines()) == 1 and words in captured.err, captured.err
