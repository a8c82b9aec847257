"""``VehicleEnv``: one quarter, half or full bus as a Gymnasium environment.

The episode is the suite's (``sim.suite.tasks.load``: the same Physics, Task and road as
``python -m sim.run --vehicle V``), advanced by the vehicle's stepper (``sim.envs.steppers``:
the lean loop on the quarter bus, the suite's ``Environment.step`` on the bus): one ``step``
is one policy period (``rl.control_period_s``, 10 ms) over which the forces are held, i.e.
``period / simulation.timestep_s`` physics steps with the road plates driven at each.
Spaces, reward and options: ``sim.envs`` and docs/rl.md.
"""

from __future__ import annotations

import math

import numpy as np

from models import quarter_bus as qb
from sim.envs.setup import DIVERGED_LIMIT, REWARD_TERMS, Setup, check_options
from sim.envs.steppers import stepper
from sim.errors import UserError
from sim.extras import require

gym = require("rl", "gymnasium", "sim.envs")

RENDER_MODES = ("rgb_array",)
INFO_KEYS = (*(f"reward_{term}" for term in REWARD_TERMS), "reward_divergence", "force_n", "time_s")


def observation_space(setup: Setup) -> gym.spaces.Box:
    """The station sensors at every station, then the body's dofs (``Setup.observation_names``, SI units),
    ``history`` frames oldest first."""
    size = setup.observation_size
    return gym.spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float32)


def action_space(setup: Setup) -> gym.spaces.Box:
    """Each station's actuator force as a fraction of ``actuator.force_limit_n``, in station order; with
    ``action="body"`` the body's forces as fractions of the most the corners give (``sim.envs.actions``)."""
    return gym.spaces.Box(-1.0, 1.0, shape=(setup.actions.size,), dtype=np.float32)


def check_action(action, shape: tuple[int, ...]) -> np.ndarray:
    """The action as float64 clipped to [-1, 1]; a wrong shape or a non-finite value is a ValueError."""
    values = np.asarray(action, dtype=np.float64)
    if values.size != math.prod(shape):
        raise ValueError(f"action {action!r} must have shape {shape} (one force fraction in [-1, 1] per bus)")
    values = values.reshape(shape)
    if not np.isfinite(values).all():
        raise ValueError(f"action {action!r} must be finite")
    return np.clip(values, -1.0, 1.0)


class VehicleEnv(gym.Env):
    """One vehicle on a road task; ``gymnasium.make("full_bus/Pothole-v0", **options)`` builds it.

    Args:
        task: a road task of the vehicle (``sim.suite.tasks.DOMAINS``) or ``random`` (training roads:
            ``sim.envs.roads``).
        vehicle: quarter_bus, half_bus or full_bus (the id's namespace).
        render_mode: None, or ``rgb_array``: ``render()`` returns the frame of the current state
            (``render.live`` for the quarter bus, ``sim.envs.frames`` for the bus; Stable-Baselines3's
            ``make_vec_env`` asks for it, and Gymnasium's RecordVideo records it).
        render_size: (width, height) of the frames, pixels (default 480 x 270; rgb_array only).
        **options: ``config`` (a Config or a YAML path laid over configs/default.yaml),
            ``overrides`` (``--set`` strings), ``episode_s``, ``control_period_s``, ``history``,
            ``reward_weights``, ``action`` (``stations``, or ``body`` on the bus: ``sim.envs.actions``); the
            quarter bus also ``randomise`` (a sweep-like spec) and ``plant``
            (parameter values): ``sim.envs.setup.Setup``.

    ``reset(seed=s)`` gives the episode of ``python -m sim.run --vehicle V --seed s`` (the same ISO road);
    the road, then the randomised plant, are drawn from ``numpy.random.RandomState(s)``.
    """

    # render_fps: one frame per step, i.e. 1 / rl.control_period_s (100 with the default 10 ms; the
    # instance's metadata has its own period's).
    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 100}

    def __init__(self, task: str = "step", vehicle: str = "quarter_bus", render_mode: str | None = None,
                 render_size: tuple[int, int] | None = None, **options):
        check_render_mode(render_mode)
        self.render_mode = render_mode
        self._render_size = check_render_size(render_size, render_mode)
        check_options(options)
        self.setup = setup = Setup(task, vehicle=vehicle, **options)
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / setup.period_s}
        self.observation_space = observation_space(setup)
        self.action_space = action_space(setup)
        self._stations = len(setup.stations)
        # One suite environment for every episode: each reset writes its road (and plant).
        self.stepper = stepper(setup)
        self._frames = np.zeros((setup.history, len(setup.observation_names)))
        self._steps = 0
        self._done = True
        self.plant = setup.base_plant
        self.road = None
        self._episodes = 0  # episodes started: the renderer draws the current one's road
        self._renderer = None  # made by the first render()
        self._drawn_episode = 0
        self._drawn_state = None  # the joints of the last finite state drawn

    def reset(self, *, seed: int | None = None, options=None):
        super().reset(seed=seed)
        if options:
            raise UserError(f"reset options {sorted(options)!r}: none are taken; give options to gymnasium.make")
        episode_seed = seed if seed is not None else int(self.np_random.integers(2**32))
        random = np.random.RandomState(episode_seed)
        self.road, self.plant = self.setup.draw(random)
        self._frames[:] = self.stepper.start(self.road, self.plant, random)
        self._steps, self._done = 0, False
        self._episodes += 1
        info = {key: 0.0 for key in INFO_KEYS}
        info["seed"] = episode_seed
        return self._observation(), info

    def step(self, action):
        if self._done:
            raise UserError("the episode has ended (terminated or truncated): call reset() first")
        fractions = check_action(action, (self.setup.actions.size,))
        if self.setup.actions.body:  # the body's forces to the corners, within their limits (sim.envs.actions)
            forces = self.setup.actions.forces(fractions)
        else:
            forces = fractions * self.setup.force_scale_n
        diverged, frame, body_acc, deflection, tyre = self.stepper.step(forces)
        self._steps += 1
        info = {key: 0.0 for key in INFO_KEYS}
        info["force_n"] = float(forces[0]) if self._stations == 1 else forces
        info["time_s"] = self.stepper.time_s()
        if diverged:
            reward = -self.setup.reward.divergence_penalty
            info["reward_divergence"] = reward
            self._frames[:] = 0.0  # the state is not finite: the last observation is zeros
        else:
            self._frames = np.roll(self._frames, -1, axis=0)
            self._frames[-1] = frame
            # One station: its Python floats, as ever. N stations: each term the mean over the stations.
            terms = self.setup.reward_terms(body_acc, deflection, tyre, info["force_n"])
            reward = 0.0
            for term in REWARD_TERMS:
                info[f"reward_{term}"] = float(np.mean(terms[term]))
                reward += info[f"reward_{term}"]
        truncated = not diverged and self._steps >= self.setup.steps
        self._done = diverged or truncated
        return self._observation(), float(reward), diverged, truncated, info

    def _observation(self) -> np.ndarray:
        return self._frames.reshape(-1).astype(np.float32)

    def render(self):
        """The frame of the current state, (height, width, 3) uint8 (``render_size``, default 480 x 270),
        drawn by the project's renderer (the video's scene, the road scrolling at its speed); None when
        made with ``render_mode=None`` (Gymnasium's convention).

        The first call creates the OpenGL context (``MUJOCO_GL``, egl when unset; a missing backend is
        ``render.backend.RenderBackendError``, one line). A diverged state shows the last finite one.
        """
        if self.render_mode is None:
            return None
        if not self.stepper.started:
            raise UserError("render(): there is no episode to draw yet: call reset() first")
        joints = self.stepper.joint_positions()
        if all(math.isfinite(v) and abs(v) < DIVERGED_LIMIT for v in joints.values()) or self._drawn_state is None:
            self._drawn_state = joints
        if self._renderer is None or self._drawn_episode != self._episodes:
            self._new_drawing()
        setup, t = self.setup, self.stepper.time_s()
        if setup.vehicle == "quarter_bus":
            state = self._drawn_state
            return self._renderer.render(state[qb.ROAD_JOINT], state[qb.WHEEL_JOINT], state[qb.BODY_JOINT], t)
        return self._renderer.render(self._drawn_state, t)

    def _new_drawing(self) -> None:
        """The renderer of this episode's road: made by the first render(), its context kept after."""
        setup = self.setup
        if self._renderer is not None:
            if setup.vehicle == "quarter_bus":
                self._renderer.new_episode(self.plant, self.road, setup.episode_s)
            else:
                self._renderer.new_episode(self.road, setup.episode_s)
        elif setup.vehicle == "quarter_bus":
            from render.live import LiveRenderer

            self._renderer = LiveRenderer(setup.config, self.plant, self.road, setup.episode_s, *self._render_size)
        else:
            from sim.envs.frames import VehicleFrames

            self._renderer = VehicleFrames(setup.config, setup.vehicle, self.road, setup.episode_s,
                                           *self._render_size)
        self._drawn_episode = self._episodes

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close()


QuarterBusEnv = VehicleEnv  # the quarter bus's name, while its callers move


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
