"""``QuarterBusEnv``: one quarter bus as a Gymnasium environment, stepped by the suite's lean loop.

The episode is the suite's (``sim.suite.tasks.load``: the same Physics, Task and
road as ``python -m sim.run``), stepped by ``sim.suite.fast_episode.EpisodeLoop``: one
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
from sim.suite.fast_episode import EpisodeLoop
from sim.suite.tasks import OBSERVATIONS
from sim.suite.tasks import load_task as load

gym = require("rl", "gymnasium", "sim.envs")

RENDER_MODES = ("rgb_array",)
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
        render_mode: None, or ``rgb_array``: ``render()`` returns the frame of the current state
            (``render.live``; Stable-Baselines3's ``make_vec_env`` asks for it, and Gymnasium's
            RecordVideo records it). Comparison videos of trained policies: ``render.compare --ctrl rl``.
        render_size: (width, height) of the frames, pixels (default 480 x 270; rgb_array only).
        **options: ``config`` (a Config or a YAML path laid over configs/default.yaml),
            ``overrides`` (``--set`` strings), ``episode_s``, ``control_period_s``, ``history``,
            ``reward_weights``, ``randomise`` (a sweep-like spec), ``plant`` (parameter values):
            ``sim.envs.setup.Setup``.

    ``reset(seed=s)`` gives the episode of ``python -m sim.run --seed s`` (the same ISO road);
    the road, then the randomised plant, are drawn from ``numpy.random.RandomState(s)``.
    """

    # render_fps: one frame per step, i.e. 1 / rl.control_period_s (100 with the default 10 ms; the
    # instance's metadata has its own period's).
    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 100}

    def __init__(self, task: str = "step", render_mode: str | None = None,
                 render_size: tuple[int, int] | None = None, **options):
        check_render_mode(render_mode)
        self.render_mode = render_mode
        self._render_size = check_render_size(render_size, render_mode)
        check_options(options)
        self.setup = setup = Setup(task, **options)
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / setup.period_s}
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
        self._episodes = 0  # episodes started: the renderer draws the current one's road
        self._renderer = None  # render.live.LiveRenderer, made by the first render()
        self._drawn_episode = 0
        self._drawn_state = (0.0, 0.0, 0.0)  # W, Y2, Y1 of the last finite state drawn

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
        self._loop = EpisodeLoop(self._env, False, self.setup.steps)
        self._frames[:] = [float(observation[name]) for name in OBSERVATIONS]
        self._steps, self._done = 0, False
        self._episodes += 1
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

    def render(self):
        """The frame of the current state, (height, width, 3) uint8 (``render_size``, default 480 x 270),
        drawn by the project's renderer (``render.live``: the video's scene, the road scrolling at its
        speed); None when made with ``render_mode=None`` (Gymnasium's convention).

        The first call creates the OpenGL context (``MUJOCO_GL``, egl when unset; a missing backend is
        ``render.backend.RenderBackendError``, one line). A diverged state shows the last finite one.
        """
        if self.render_mode is None:
            return None
        if self._loop is None:
            raise UserError("render(): there is no episode to draw yet: call reset() first")
        loop = self._loop
        state = (float(loop.qpos[loop.road_dof]), float(loop.qpos[loop.wheel_dof]), float(loop.qpos[loop.body_dof]))
        if all(math.isfinite(v) and abs(v) < DIVERGED_LIMIT for v in state):
            self._drawn_state = state
        if self._renderer is None:
            from render.live import LiveRenderer

            width, height = self._render_size
            self._renderer = LiveRenderer(self.setup.config, self.plant, self.road, self.setup.episode_s,
                                          width, height)
            self._drawn_episode = self._episodes
        elif self._drawn_episode != self._episodes:
            self._renderer.new_episode(self.plant, self.road, self.setup.episode_s)
            self._drawn_episode = self._episodes
        return self._renderer.render(*self._drawn_state, float(loop.data.time))

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close()


def check_render_mode(render_mode) -> None:
    """None or ``rgb_array``; anything else is a UserError naming the allowed modes."""
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise UserError(f"render_mode {render_mode!r}: allowed: None, " + ", ".join(repr(m) for m in RENDER_MODES)
                        + " (frames of height x width x 3 uint8; videos: gymnasium.wrappers.RecordVideo)")


def check_render_size(size, render_mode) -> tuple[int, int]:
    """``render_size`` (width, height) in pixels: even, within render.options' bounds; only with rgb_array."""
    from render.live import DEFAULT_RENDER_SIZE
    from render.options import MAX_SIZE, MIN_SIDE

    if size is None:
        return DEFAULT_RENDER_SIZE
    if render_mode is None:
        raise UserError(f"render_size {size!r}: given with render_mode=None, it would do nothing; "
                        "add render_mode='rgb_array'")
    if (isinstance(size, (str, bytes)) or not hasattr(size, "__len__") or len(size) != 2
            or not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in size)):
        raise UserError(f"render_size {size!r}: must be (width, height), two integers of pixels")
    width, height = int(size[0]), int(size[1])
    if not (MIN_SIDE <= width <= MAX_SIZE[0] and MIN_SIDE <= height <= MAX_SIZE[1]) or width % 2 or height % 2:
        raise UserError(f"render_size {size!r}: width must be {MIN_SIDE}..{MAX_SIZE[0]} and height "
                        f"{MIN_SIDE}..{MAX_SIZE[1]} pixels, both even (H.264 videos)")
    return width, height
