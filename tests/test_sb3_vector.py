"""Short PPO runs through Stable-Baselines3: the batched vector env of every vehicle wrapped for SB3
(``sim.envs.training.sb3_vec_env`` over ``sim.envs.vector.BatchedVehicleEnv``), and the full bus by an id
through SB3's own ``make_vec_env`` (single environments in its DummyVecEnv), as docs/rl.md shows."""

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="the rl extra (gymnasium) is not installed")
pytest.importorskip("stable_baselines3", reason="the rl extra (stable-baselines3) is not installed")

import sim.envs  # noqa: E402,F401  (registers the ids)

SHORT = {"episode_s": 0.3}  # 30 policy steps of 10 ms: the bump starts at 0.2 s, autoresets happen
STEPS = 30
STATIONS = {"quarter_bus": 1, "half_bus": 2, "full_bus": 4}


@pytest.mark.slow  # about 5 s: two dm_control full-bus environments stepped one at a time
def test_ppo_through_make_vec_env_on_the_full_bus():
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env("full_bus/Bump-v0", n_envs=2, env_kwargs=SHORT)
    assert venv.action_space.shape == (4,)  # one force fraction per corner
    model = PPO("MlpPolicy", venv, n_steps=40, batch_size=80, n_epochs=1, device="cpu", seed=0)
    model.learn(total_timesteps=80)  # one rollout of 40 steps per bus: past the first episode's end
    assert model.num_timesteps == 80
    venv.close()


@pytest.mark.parametrize("vehicle", list(STATIONS))
def test_ppo_through_the_batched_env_wrapped_for_sb3(vehicle):
    from gymnasium.vector import AutoresetMode
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv

    from sim.envs.training import observation_scales, sb3_vec_env
    from sim.envs.vector import BatchedVehicleEnv

    venv = gym.make_vec(f"{vehicle}/Bump-v0", num_envs=4, vectorization_mode="vector_entry_point",
                        autoreset_mode=AutoresetMode.SAME_STEP, **SHORT)
    assert isinstance(venv.unwrapped, BatchedVehicleEnv)
    env = sb3_vec_env(venv.unwrapped)
    assert isinstance(env, VecEnv) and env.num_envs == 4 and env.action_space.shape == (STATIONS[vehicle],)
    env.seed(0)
    # The adapter's observations are the env's divided by the fixed scales (sim.envs.training).
    raw = venv.unwrapped.reset(seed=0)[0]
    env.seed(0)
    scales = observation_scales(venv.unwrapped.setup.history, venv.unwrapped.setup.observation_names)
    np.testing.assert_array_equal(env.reset(), raw / scales)
    env.seed(0)
    episodes = []

    class Episodes(BaseCallback):
        def _on_step(self) -> bool:
            episodes.extend(info["episode"] for info in self.locals["infos"] if "episode" in info)
            return True

    model = PPO("MlpPolicy", env, n_steps=64, batch_size=64, n_epochs=1, device="cpu", seed=0)
    model.learn(total_timesteps=256, callback=Episodes())
    assert model.num_timesteps == 256
    # one rollout of 64 steps of 4 buses: every bus finished two 30-step episodes, autoreset after each
    assert len(episodes) == 4 * (256 // 4 // STEPS) and all(e["l"] == STEPS for e in episodes)
    assert all(np.isfinite(e["r"]) and e["r"] < 0 for e in episodes)  # every reward term is a cost
    env.close()
