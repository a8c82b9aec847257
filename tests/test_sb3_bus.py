"""A short PPO run on the full bus through Stable-Baselines3: by an id through SB3's own ``make_vec_env``
(single environments in its DummyVecEnv) and through the project's batched vector env wrapped for SB3
(``sim.envs.training.sb3_vec_env`` over ``sim.envs.bus_vector.BatchedBusEnv``), as docs/rl.md shows."""

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="the rl extra (gymnasium) is not installed")
pytest.importorskip("stable_baselines3", reason="the rl extra (stable-baselines3) is not installed")

import sim.envs  # noqa: E402,F401  (registers the ids)

SHORT = {"episode_s": 0.3}  # 30 policy steps of 10 ms: the bump starts at 0.2 s, autoresets happen
STEPS = 30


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


def test_ppo_through_the_batched_bus_env_wrapped_for_sb3():
    from gymnasium.vector import AutoresetMode
    from stable_baselines3 import PPO

    from sim.envs.vector import BatchedVehicleEnv
    from sim.envs.training import sb3_vec_env

    venv = gym.make_vec("full_bus/Bump-v0", num_envs=4, vectorization_mode="vector_entry_point",
                        autoreset_mode=AutoresetMode.SAME_STEP, **SHORT)
    assert isinstance(venv.unwrapped, BatchedVehicleEnv)
    env = sb3_vec_env(venv.unwrapped)
    env.seed(0)
    episodes = []

    from stable_baselines3.common.callbacks import BaseCallback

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
