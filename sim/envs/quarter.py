"""``QuarterBusEnv``: one quarter bus as a Gymnasium environment, stepped by the suite's lean loop.

The episode is the suite's (``sim.suite.tasks.load``: the same Physics, Task and
road as ``python -m sim.run``), stepped by ``sim.suite.fast_episode._Loop``: one
``step`` is one policy period (``rl.control_period_s``, 10 ms) over which the
force is held, i.e. ``period / simulation.timestep_s`` physics steps with the
road plate driven at each. Spaces, reward and options: ``sim.envs`` and docs/rl.md.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from dm_control.rl.control import PhysicsError

from sim.envs.setup import DIVERGED_LIMIT, REWARD_TERMS, Setup, check_options, write_plant
from sim.errors import DivergenceError, UserError
from sim.extras import require
from sim.suite.fast_episode import _Loop
from sim.suite.tasks import OBSERVATIONS, load

gym = require("rl", "gymnasium", "sim.envs")

INFO_KEYS = (*(f"reward_{term}" for term in REWARD_TERMS), "reward_divergence", "force_n", "time_s")


def observation_space(setup: Setup) -> gym.spaces.Box:
    """The task's sensors (``sim.suite.tasks.OBSERVATIONS`` order, SI units), ``history`` frames oldest first."""
    size = setup.observation_size
    return gym.spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float32)


def action_space() -> gym.spaces.Box:
    """The actuator force as a fraction of ``actuator.force_limit_n``."""
    return gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)


def check_action(action, shape: tuple[int, ...]) -> np.ndarray:
    """The action as float64 clipped to [-1, 1]; a wrong shape or a non-finite value is a ValueError."""
    values = np.asarray(action, dtype=np.float64)
    if values.size != math.prod(shape):
        raise ValueError(f"action {action!r} must have shape {shape} (one force fraction in [-1, 1] per bus)")
    values = values.reshape(shape)
    if not np.isfinite(values).all():
        raise ValueError(f"action {action!r} must be finite")
    return np.clip(values, -1.0, 1.0)


class QuarterBusEnv(gym.Env):
    """One quarter bus on a road task; ``gymnasium.make("quarter_bus/Step-v0", **options)`` builds it.

    Args:
        task: a road task of ``sim.suite.tasks`` (step, bump, iso, sine, chirp, bumps, csv) or
            ``random`` (training roads: ``sim.envs.setup.random_road``).
        render_mode: None (the videos are ``render.compare`` with the ``rl`` controller).
        **options: ``config`` (a Config or a YAML path laid over configs/default.yaml),
            ``overrides`` (``--set`` strings), ``episode_s``, ``control_period_s``, ``history``,
            ``reward_weights``, ``randomise`` (a sweep-like spec), ``plant`` (parameter values):
            ``sim.envs.setup.Setup``.

    ``reset(seed=s)`` gives the episode of ``python -m sim.run --seed s`` (the same ISO road);
    the road, then the randomised plant, are drawn from ``numpy.random.RandomState(s)``.
    """

    metadata = {"render_modes": []}

    def __init__(self, task: str = "step", render_mode: str | None = None, **options):
        if render_mode is not None:
            raise UserError(f"render_mode {render_mode!r}: these environments do not render; "
                            "videos: python -m render.compare --ctrl rl")
        check_options(options)
        self.setup = setup = Setup(task, **options)
        self.observation_space = observation_space(setup)
        self.action_space = action_space()
        # One suite environment for every episode: each reset writes its road and plant.
        self._env = load("step", {"config": setup.config, "random": 0})
        self._model = self._env.physics.model.ptr
        self._scratch = mujoco.MjData(self._model)
        self._gravity = -float(self._model.opt.gravity[2])
        self._loop = None
        self._frames = np.zeros((setup.history, len(OBSERVATIONS)))
        self._steps = 0
        self._done = True
        self.plant = self._written_plant = setup.base_plant
        self.road = None

    def reset(self, *, seed: int | None = None, options=None):
        super().reset(seed=seed)
        if options:
            raise UserError(f"reset options {sorted(options)!r}: none are taken; give options to gymnasium.make")
        episode_seed = seed if seed is not None else int(self.np_random.integers(2**32))
        random = np.random.RandomState(episode_seed)
        self.road, self.plant = self.setup.draw(random)
        if self.plant != self._written_plant:  # the model was compiled with the base plant
            write_plant(self._model, "", self.plant, self._gravity)
            mujoco.mj_setConst(self._model, self._scratch)
            self._written_plant = self.plant
        task = self._env.task
        task.road = self.road
        task._random = random  # noqa: SLF001 - the task's episode stream (sensor noise, when configured)
        observation = self._env.reset().observation
        self._loop = _Loop(self._env, False, self.setup.steps)
        self._frames[:] = [float(observation[name]) for name in OBSERVATIONS]
        self._steps, self._done = 0, False
        info = {key: 0.0 for key in INFO_KEYS}
        info["seed"] = episode_seed
        return self._observation(), info

    def step(self, action):
        if self._done:
            raise UserError("the episode has ended (terminated or truncated): call reset() first")
        fraction = float(check_action(action, (1,))[0])
        force = fraction * self.setup.force_scale_n
        loop = self._loop
        diverged = False
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                loop.step(force)
                observation = loop.observation()
        except (PhysicsError, DivergenceError, FloatingPointError):
            diverged = True
        self._steps += 1
        state = np.concatenate([loop.qpos, loop.qvel])
        diverged = diverged or not bool(np.all(np.abs(state) < DIVERGED_LIMIT))
        info = {key: 0.0 for key in INFO_KEYS}
        info["force_n"], info["time_s"] = force, float(loop.data.time)
        if diverged:
            reward = -self.setup.reward.divergence_penalty
            info["reward_divergence"] = reward
            self._frames[:] = 0.0  # the state is not finite: the last observation is zeros
        else:
            self._frames = np.roll(self._frames, -1, axis=0)
            self._frames[-1] = [float(observation[name]) for name in OBSERVATIONS]
            tyre = float(loop.qpos[loop.wheel_dof] - loop.qpos[loop.road_dof])
            terms = self.setup.reward_terms(float(observation["body_acceleration"]),
                                            float(observation["suspension_deflection"]), tyre, force)
            reward = 0.0
            for term in REWARD_TERMS:
                info[f"reward_{term}"] = float(terms[term])
                reward += float(terms[term])
        truncated = not diverged and self._steps >= self.setup.steps
        self._done = diverged or truncated
        return self._observation(), float(reward), diverged, truncated, info

    def _observation(self) -> np.ndarray:
        return self._frames.reshape(-1).astype(np.float32)
