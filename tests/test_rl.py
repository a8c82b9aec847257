"""The RL baseline: a short PPO training, the rl controller in sim.run / sim.batch, its policy files."""

import numpy as np
import pytest

pytest.importorskip("gymnasium")
pytest.importorskip("stable_baselines3")
torch = pytest.importorskip("torch")

import gymnasium as gym  # noqa: E402

import sim.envs  # noqa: E402,F401
from controllers.rl import RLController, RLParams, load_policy  # noqa: E402
from sim.config import load_config  # noqa: E402
from sim.envs.setup import Setup  # noqa: E402
from sim.envs.training import actor_state_dict, observation_scales, save_policy, train  # noqa: E402
from sim.errors import UserError  # noqa: E402
from sim.suite.tasks import OBSERVATIONS  # noqa: E402


class Payload:
    """An arbitrary object: a policy file holding one must not be unpickled."""

    def __reduce__(self):
        return (print, ("unpickled!",))


@pytest.fixture(scope="module")
def short_training():
    config = load_config()
    state, description = train(config, 49152, num_envs=16, seed=0, episode_s=0.5, progress=False,
                               on_line=lambda line: None, randomise={}, env_id="quarter_bus/Bump-v0")
    return config, state, description


@pytest.mark.slow  # short_training: a 49152-step PPO run
def test_a_short_training_run_is_finite_and_improves(short_training):
    config, state, description = short_training
    assert description["timesteps"] == 49152 and description["episodes"] == 976
    assert all(bool(torch.isfinite(t).all()) for t in state.values())
    assert np.isfinite(description["first_tenth_mean_return"])
    # The episodes of the last tenth of training (the same bump, the same plant) are better than the first's.
    assert description["last_tenth_mean_return"] > description["first_tenth_mean_return"]


@pytest.mark.slow  # short_training: a 49152-step PPO run
def test_the_rl_controller_in_sim_run_is_the_env_s_policy(short_training, tmp_path):
    from sim.suite.fast_episode import run_fast_episode

    config, state, _ = short_training
    setup = Setup("bump", config, episode_s=1.0)
    path = tmp_path / "policy.pt"
    save_policy(path, state, setup, {"note": "test"})
    controller = RLController(RLParams(str(path)), 0.001, 20000.0)
    assert controller.hold == 10
    run = run_fast_episode(config.replace(simulation=config.simulation.__class__(
        timestep_s=0.001, control_period_s=0.001, duration_s=1.0, integrator="RK4")), controller, "bump", 0)
    assert run.ok
    # The same policy stepped through the Gymnasium env: the same forces, each held over 10 ms.
    network, data = load_policy(path, OBSERVATIONS)
    scales = np.asarray(data["observation_scales"])
    env = gym.make("quarter_bus/Bump-v0", episode_s=1.0)
    observation, _ = env.reset(seed=0)
    forces = []
    for _ in range(100):
        with torch.no_grad():
            action = network(torch.from_numpy(observation.astype(np.float64) / scales)[None]).numpy()[0]
        observation, _, _, _, info = env.step(np.clip(action, -1, 1))
        forces.append(info["force_n"])
    held = run.trace.F.reshape(100, 10)
    assert np.all(held == held[:, :1])
    np.testing.assert_allclose(held[:, 0], forces, rtol=1e-4, atol=1.0)
    assert np.abs(forces).max() > 100.0  # the policy acts


@pytest.mark.slow  # short_training: a 49152-step PPO run
def test_the_rl_controller_runs_batched_as_alone(short_training, tmp_path):
    from sim.batch.batched import run_batched_episodes
    from sim.suite.fast_episode import run_fast_episode
    import controllers

    config, state, _ = short_training
    path = tmp_path / "policy.pt"
    save_policy(path, state, Setup("step", config, episode_s=1.0), {})
    controllers.controller_class("rl")
    config = load_config(None, ["simulation.duration_s=0.5", f"controllers.rl.weights={path}"])
    plants = [config.plant, config.plant.__class__(**{**config.plant.__dict__, "m1": 3000.0})]
    batched = run_batched_episodes(config, plants, "rl", "step", 0)
    alone = run_fast_episode(config.replace(plant=plants[1]), "rl", "step", 0)
    assert all(r.ok for r in batched)
    np.testing.assert_allclose(batched[1].trace.F, alone.trace.F, rtol=1e-6, atol=1e-3)


@pytest.mark.slow  # short_training: a 49152-step PPO run
def test_policy_files_for_another_space_or_pickles_are_one_clear_error(short_training, tmp_path):
    config, state, _ = short_training
    setup = Setup("step", config, episode_s=1.0)
    good = tmp_path / "good.pt"
    save_policy(good, state, setup, {})
    data = torch.load(good, weights_only=True)

    other = dict(data, observations=["suspension_deflection", "body_velocity"])
    torch.save(other, tmp_path / "other.pt")
    with pytest.raises(UserError, match=r"trained on observations \['suspension_deflection', 'body_velocity'\] "
                                        r"x 1 frames; this controller observes .*another observation space"):
        RLController(RLParams(str(tmp_path / "other.pt")), 0.001, 20000.0)

    stacked = dict(data, history=3, observation_scales=data["observation_scales"] * 3)
    torch.save(stacked, tmp_path / "stacked.pt")
    with pytest.raises(UserError, match=r"network's input \(weights \(64, 6\)\) does not match its observation "
                                        r"space of 6 sensors x 3 frames = 18"):
        RLController(RLParams(str(tmp_path / "stacked.pt")), 0.001, 20000.0)

    torch.save({"format": "quarter-bus rl policy v1", "object": Payload()}, tmp_path / "pickle.pt")
    with pytest.raises(UserError, match=r"not a policy file torch.load\(weights_only=True\) can read"):
        RLController(RLParams(str(tmp_path / "pickle.pt")), 0.001, 20000.0)
    with pytest.raises(UserError, match=r"no such policy file"):
        RLController(RLParams(str(tmp_path / "missing.pt")), 0.001, 20000.0)
    with pytest.raises(UserError, match=r"acts every 0.01 s, which is not a whole number of control periods"):
        RLController(RLParams(str(good)), 0.003, 20000.0)


def test_the_clis_say_one_line_and_exit_2(tmp_path, capsys):
    from sim import run, train as train_cli

    (tmp_path / "junk.pt").write_text("not torch")
    code = run.main(["--ctrl", "rl", "--duration", "0.1", "--set", f"controllers.rl.weights={tmp_path / 'junk.pt'}",
                     "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "not a policy file" in err
    assert train_cli.main(["--ctrl", "rl", "--set", "rl.reward.comfort=-1", "--quiet",
                           "--out", str(tmp_path / "p.pt")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "rl.reward.comfort: -1.0 must be >= 0" in err
    assert train_cli.main(["--ctrl", "rl", "--envs", "0", "--quiet"]) == 2
    assert train_cli.main(["--ctrl", "pid"]) == 2
    assert "only the nn, nn_coupled and rl controllers learn" in capsys.readouterr().err


def test_the_cost_of_an_episode_is_the_reward_s_terms(capsys):
    from sim.envs import evaluate
    from sim.suite.fast_episode import run_fast_episode

    config = load_config(None, ["simulation.duration_s=0.5"])
    trace = run_fast_episode(config, "passive", "bump", 0).trace
    cost = evaluate.episode_cost(trace, config.rl.reward)
    assert cost["force"] == 0.0 and cost["total"] == pytest.approx(cost["comfort"] + cost["travel"] + cost["tyre"])
    assert cost["travel"] == pytest.approx(np.mean(((trace.Y1 - trace.Y2) / 0.05) ** 2))
    assert evaluate.main(["--seeds", "0"]) == 2
    assert evaluate.main(["--ctrl", "moon"]) == 2
    assert "unknown controller 'moon'" in capsys.readouterr().err


@pytest.mark.parametrize("vehicle, stations", [("half_bus", 2), ("full_bus", 4)])
def test_sim_train_rl_trains_a_policy_of_the_whole_bus(vehicle, stations, tmp_path, capsys):
    # A short budget: 2 rollouts of 8 buses x 64 steps (the default n_steps), 1-s episodes.
    from sim import train as train_cli

    out = tmp_path / f"{vehicle}.pt"
    assert train_cli.main(["--vehicle", vehicle, "--ctrl", "rl", "--iterations", "1024", "--envs", "8",
                           "--episode-s", "1", "--quiet", "--out", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    data = torch.load(out, weights_only=True)
    setup = Setup("random", load_config(), episode_s=1.0, vehicle=vehicle)
    assert data["format"] == f"{vehicle} rl policy v1" and data["vehicle"] == vehicle
    assert data["observations"] == list(setup.observation_names) and len(data["stations"]) == stations
    assert data["training"]["env"] == f"{vehicle}/Random-v0" and data["training"]["timesteps"] == 1024
    scales = dict(zip(data["observations"], data["observation_scales"]))
    assert scales["suspension_deflection_rl"] == pytest.approx(0.05) and scales["pitch"] == pytest.approx(0.02)
    weights = data["state_dict"]  # the actor: every station sensor and body dof -> one force fraction per station
    assert weights["0.weight"].shape == (64, len(data["observations"])) and weights["4.weight"].shape == (stations, 64)
    assert all(torch.isfinite(t).all() for t in data["state_dict"].values())
    with pytest.raises(UserError, match=rf"not a 'quarter-bus rl policy v1' file"):
        RLController(RLParams(str(out)), 0.001, 20000.0)  # the quarter bus's controller refuses it


def test_sim_train_refuses_an_unknown_vehicle(capsys):
    from sim import train as train_cli

    for ctrl in ("rl", "nn", "nn_coupled"):
        assert train_cli.main(["--vehicle", "tram", "--ctrl", ctrl, "--quiet"]) == 2
        err = capsys.readouterr().err
        assert "--vehicle 'tram': choose one of quarter_bus, half_bus, full_bus" in err and len(err.splitlines()) == 1, err


@pytest.mark.slow  # a 64-step PPO run: ~1 s, with torch's and SB3's set-up ~7 s here
def test_training_leaves_no_sb3_log_folder_in_the_temp_dir(tmp_path, monkeypatch):
    """SB3's default logger makes an empty tempdir/SB3-<date> folder per learn() even with verbose=0; training
    sets a logger with no outputs instead (the suite's own SB3_LOGDIR is taken away here to see it)."""
    import tempfile

    monkeypatch.delenv("SB3_LOGDIR", raising=False)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    train(load_config(), 64, num_envs=2, seed=0, episode_s=0.5, progress=False, on_line=lambda line: None,
          randomise={}, env_id="quarter_bus/Bump-v0")
    assert list(tmp_path.glob("SB3-*")) == []
