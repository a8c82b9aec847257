"""The RL baseline: PPO (Stable-Baselines3) on the batched vector env over random roads and perturbed plants.

Why PPO and not SAC: the environment is cheap and batched (hundreds of buses per
``mj_step``), and two CPU cores are the budget. PPO's cost per sample is a share
of a few minibatch passes, so its samples per second follow the simulator's; SAC
takes one gradient step per environment step, so on two cores it would be bound
by the network at a few hundred samples per second and use none of the batching.
The task is a linear plant with a quadratic cost, where an on-policy method with
millions of samples is reliable.

Training: ``train`` (``python -m sim.train --ctrl rl``) steps ``quarter_bus/Random-v0``
(steps, bumps and ISO B-D roads per episode, ``sim.envs.roads.random_road``) with each
copy's plant drawn per episode from ``TRAINING_RANDOMISE`` (the robustness sweep's Monte
Carlo ranges), N copies in one model. The policy sees the observation divided by
``OBSERVATION_SCALES``; rewards are normalised by a running estimate of the return's
spread (SB3's VecNormalize, rewards only: the shipped policy needs no statistics).
The actor (the mean of PPO's Gaussian) is saved as a plain state_dict with its
spaces (``save_policy``) and loaded with ``torch.load(weights_only=True)`` by the
``rl`` controller (controllers/rl.py).

``python -m sim.train --vehicle half_bus|full_bus --ctrl rl`` trains the same PPO on that bus's
``<vehicle>/Random-v0`` (the same training roads under both tracks, the rear wheels delayed; the
config's bus, not randomised): one policy for the whole bus, its observation every station's
sensors and the body's dofs, its action one force per station. Its file says its vehicle in its
format (``<vehicle> rl policy v1``): the quarter bus's ``rl`` controller refuses it in one line.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping

import numpy as np

from sim.envs.setup import OBSERVATION_SCALES

# Domain randomisation of training: the robustness sweep's Monte Carlo group (configs/sweeps/robustness.yaml).
TRAINING_RANDOMISE = {"m1": {"uniform": [-0.2, 0.4]}, "k1": {"uniform": [-0.2, 0.2]}, "c1": {"uniform": [-0.2, 0.2]}}
TRAINING_ENV = "quarter_bus/Random-v0"
POLICY_FORMAT = "quarter-bus rl policy v1"
# The body's observations of the bus (SI units, rad), scaled as the station sensors are: O(1) on the training roads.
BODY_OBSERVATION_SCALES = dict(heave=0.05, heave_velocity=0.5, heave_acceleration=5.0, pitch=0.02, pitch_rate=0.2,
                               pitch_acceleration=2.0, roll=0.02, roll_rate=0.2, roll_acceleration=2.0)
HIDDEN = (64, 64)
PPO_SETTINGS = dict(n_steps=64, batch_size=1024, n_epochs=5, gamma=0.99, gae_lambda=0.95, learning_rate=3e-4,
                    clip_range=0.2, ent_coef=0.0, max_grad_norm=0.5)
LOG_STD_INIT = -1.0  # exploration noise of the force: std e^-1 = 0.37 of the force limit
# The learning rate falls linearly from PPO_SETTINGS' to 0 over --iterations (SB3's progress_remaining).
ANNEAL_LEARNING_RATE = True


def observation_scales(history: int, names=None) -> np.ndarray:
    """The scale of every entry of the observation of ``names`` (a ``Setup.observation_names``; default the quarter
    bus's sensors) over ``history`` frames: a station sensor's ``OBSERVATION_SCALES``, a body dof's own."""
    from sim.suite.tasks import OBSERVATIONS

    scales = []
    for name in OBSERVATIONS if names is None else names:
        base = next((b for b in OBSERVATION_SCALES if name == b or name.startswith(b + "_")), None)
        scales.append(OBSERVATION_SCALES[base] if base is not None else BODY_OBSERVATION_SCALES[name])
    return np.tile(scales, history).astype(np.float32)


def sb3_vec_env(venv):
    """Stable-Baselines3's VecEnv over a ``BatchedVehicleEnv`` (any vehicle) in SAME_STEP autoreset mode, with the
    observations divided by ``OBSERVATION_SCALES`` and each finished episode's return in ``info["episode"]``."""
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv

    class _Adapter(VecEnv):
        def __init__(self, env):
            import gymnasium as gym

            self.env = env
            self.scales = observation_scales(env.setup.history, env.setup.observation_names)
            space = gym.spaces.Box(-np.inf, np.inf, shape=env.single_observation_space.shape, dtype=np.float32)
            super().__init__(env.num_envs, space, env.single_action_space)
            self._actions = None
            self._returns = np.zeros(env.num_envs)
            self._lengths = np.zeros(env.num_envs, dtype=np.int64)
            self._seed = None

        def reset(self):
            observation, _ = self.env.reset(seed=self._seed)
            self._seed = None
            self._returns[:] = 0.0
            self._lengths[:] = 0
            return observation / self.scales

        def seed(self, seed=None):
            self._seed = seed
            return [None if seed is None else seed + i for i in range(self.num_envs)]

        def step_async(self, actions):
            self._actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1)

        def step_wait(self):
            observation, reward, terminated, truncated, info = self.env.step(self._actions)
            self._returns += reward
            self._lengths += 1
            done = terminated | truncated
            infos = [{} for _ in range(self.num_envs)]
            for i in np.flatnonzero(done):
                infos[i]["terminal_observation"] = info["final_obs"][i] / self.scales
                infos[i]["TimeLimit.truncated"] = bool(truncated[i])
                infos[i]["episode"] = {"r": float(self._returns[i]), "l": int(self._lengths[i]), "t": 0.0}
                self._returns[i], self._lengths[i] = 0.0, 0
            return observation / self.scales, reward.astype(np.float32), done, infos

        def close(self):
            self.env.close()

        def get_attr(self, attr_name, indices=None):
            return [getattr(self.env, attr_name)] * len(self._indices(indices))

        def set_attr(self, attr_name, value, indices=None):
            setattr(self.env, attr_name, value)

        def env_method(self, method_name, *args, indices=None, **kwargs):
            return [getattr(self.env, method_name)(*args, **kwargs)] * len(self._indices(indices))

        def env_is_wrapped(self, wrapper_class, indices=None):
            return [False] * len(self._indices(indices))

        def _indices(self, indices):
            if indices is None:
                return range(self.num_envs)
            return [indices] if isinstance(indices, int) else indices

    return _Adapter(venv)


def actor_state_dict(model) -> dict:
    """The mean of PPO's Gaussian as ``controllers.rl.policy_network``'s state_dict (plain tensors)."""
    policy = model.policy
    layers = [m for m in policy.mlp_extractor.policy_net if hasattr(m, "weight")] + [policy.action_net]
    state = {}
    for index, layer in zip(range(0, 2 * len(layers), 2), layers):
        state[f"{index}.weight"] = layer.weight.detach().cpu().clone()
        state[f"{index}.bias"] = layer.bias.detach().cpu().clone()
    return state


def save_policy(path, state_dict: Mapping, setup, training: Mapping) -> None:
    """Writes the policy file the ``rl`` controller loads (plain tensors, numbers and strings only)."""
    import torch

    vehicle = getattr(setup, "vehicle", "quarter_bus")
    spaces = {} if vehicle == "quarter_bus" else {"vehicle": vehicle, "stations": list(setup.stations)}
    torch.save({
        "format": POLICY_FORMAT if vehicle == "quarter_bus" else f"{vehicle} rl policy v1",
        "algorithm": "PPO (stable-baselines3)",
        "state_dict": dict(state_dict),
        "hidden": list(HIDDEN),
        "activation": "tanh",
        "observations": list(setup.observation_names),
        "history": int(setup.history),
        "observation_scales": [float(v) for v in observation_scales(setup.history, setup.observation_names)],
        "control_period_s": float(setup.period_s),
        "force_scale_n": float(setup.force_scale_n),
        "training": dict(training),
        **spaces,
    }, path)


def train(config, timesteps: int, num_envs: int = 64, seed: int = 0, episode_s: float = 5.0,
          max_minutes: float | None = None, progress: bool = True, on_line: Callable[[str], None] = print,
          randomise: Mapping | None = None, env_id: str = TRAINING_ENV,
          vehicle: str = "quarter_bus") -> tuple[dict, dict]:
    """Trains PPO; returns (the actor's state_dict, a description of the training).

    ``timesteps`` counts environment steps (one bus, one policy period); training stops early,
    after a whole rollout, once ``max_minutes`` have passed. The description holds the mean
    return of the episodes finished in the first and in the last tenth of the training. ``vehicle``: a bus
    trains on its own ``<vehicle>/Random-v0`` (``env_id`` and ``randomise`` are the quarter bus's).
    """
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import VecNormalize
    from tqdm import tqdm

    import sim.envs  # noqa: F401  (registers the ids)
    from gymnasium.vector import AutoresetMode

    torch.set_num_threads(1)  # two cores shared: one for the simulator's process is plenty
    randomise = TRAINING_RANDOMISE if randomise is None else randomise
    options = {"randomise": randomise}
    if vehicle != "quarter_bus":
        env_id, randomise, options = sim.envs.VEHICLE_ENV_IDS[vehicle]["random"], {}, {}
    venv = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point",
                        autoreset_mode=AutoresetMode.SAME_STEP, config=config, episode_s=episode_s, **options)
    env = sb3_vec_env(venv.unwrapped)
    env.seed(seed)
    env = VecNormalize(env, norm_obs=False, norm_reward=True, gamma=PPO_SETTINGS["gamma"])
    settings = dict(PPO_SETTINGS)
    settings["batch_size"] = min(settings["batch_size"], settings["n_steps"] * num_envs)
    rate = settings.pop("learning_rate")
    schedule = (lambda remaining: rate * remaining) if ANNEAL_LEARNING_RATE else rate
    model = PPO("MlpPolicy", env, seed=seed, device="cpu", verbose=0, learning_rate=schedule,
                policy_kwargs=dict(net_arch=dict(pi=list(HIDDEN), vf=list(HIDDEN)), activation_fn=torch.nn.Tanh,
                                   log_std_init=LOG_STD_INIT), **settings)
    # A logger with no outputs: SB3's default (verbose=0) still makes an empty tempdir/SB3-<date> folder per run.
    model.set_logger(Logger(folder=None, output_formats=[]))
    settings["learning_rate"] = f"{rate:g} x the fraction of --iterations left" if ANNEAL_LEARNING_RATE else rate
    returns: list[tuple[int, float]] = []
    started = time.perf_counter()
    deadline = None if max_minutes is None else started + 60.0 * max_minutes

    class _Progress(BaseCallback):
        def __init__(self):
            super().__init__()
            self.bar = tqdm(total=timesteps, unit="step", disable=not progress, desc="training rl (PPO)",
                            mininterval=1.0)
            self.stopped_early = False
            self.steps_done = 0

        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                if "episode" in info:
                    returns.append((self.num_timesteps, info["episode"]["r"]))
            self.bar.update(self.training_env.num_envs)
            if returns and self.n_calls % 20 == 0:
                recent = [r for _, r in returns[-num_envs:]]
                self.bar.set_postfix_str(f"episode return {np.mean(recent):,.0f}")
            return True

        def _on_rollout_end(self) -> None:
            self.steps_done = self.model.num_timesteps
            if deadline is not None and time.perf_counter() > deadline:
                self.stopped_early = True
                self.model.num_timesteps = timesteps  # ends learn() after this rollout's update

        def _on_training_end(self) -> None:
            self.bar.close()

    callback = _Progress()
    model.learn(total_timesteps=timesteps, callback=callback)
    wall = time.perf_counter() - started
    done_steps = callback.steps_done
    state = actor_state_dict(model)
    for name, tensor in state.items():
        if not torch.isfinite(tensor).all():
            raise FloatingPointError(f"training left non-finite weights in {name}")
    tenth = max(1, len(returns) // 10)
    first = float(np.mean([r for _, r in returns[:tenth]])) if returns else math.nan
    last = float(np.mean([r for _, r in returns[-tenth:]])) if returns else math.nan
    description = {
        "algorithm": "PPO",
        "settings": dict(settings),
        "log_std_init": LOG_STD_INIT,
        "env": env_id,
        "randomise": {k: dict(v) for k, v in randomise.items()},
        "num_envs": num_envs,
        "episode_s": episode_s,
        "timesteps": int(done_steps),
        "stopped_early": callback.stopped_early,
        "wall_s": round(wall, 1),
        "episodes": len(returns),
        "first_tenth_mean_return": first,
        "last_tenth_mean_return": last,
        "seed": seed,
    }
    on_line(f"trained PPO for {done_steps:,} environment steps ({len(returns):,} episodes of {episode_s:g} s, "
            f"{num_envs} buses in one model) in {wall:,.0f} s; mean episode return {first:,.1f} in the first "
            f"tenth, {last:,.1f} in the last" + (" (stopped at --minutes)" if callback.stopped_early else ""))
    return state, description
