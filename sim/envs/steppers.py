"""How one environment advances its vehicle by one policy period: one stepper per loop the suite has.

``VehicleEnv`` (``sim.envs.quarter``) asks its stepper for the same four things on every vehicle:
``start`` an episode on a road (the observation's first frame), ``step`` with one force per
station (the next frame and what the reward reads), the state the renderer draws, and the time.

* ``LeanStepper``: the quarter bus through ``sim.suite.fast_episode``'s lean loop (its one station's
  numbers as Python floats: several times cheaper than dm_control's step for so small a model).
* ``SuiteStepper``: any vehicle through the suite's own ``control.Environment.step``
  (``sim.suite.tasks.load``: ``VehicleTask.before_step`` bounds the forces, ``Physics.step`` holds
  them over the period with the road plates driven at every physics step), the episode of
  ``python -m sim.run --vehicle V`` (whose lean loop is that step bit for bit).

A frame is the observation's values in ``Setup.observation_names`` order: every station sensor
at every station (sensor by sensor), then the body's degrees of freedom.
"""

from __future__ import annotations

import mujoco
import numpy as np
from dm_control.rl.control import PhysicsError

from models import quarter_bus as qb
from sim.envs.setup import DIVERGED_LIMIT, Setup, write_plant
from sim.errors import ConfigError, DivergenceError
from sim.suite.fast_episode import EpisodeLoop
from sim.suite.tasks import OBSERVATIONS, load, observation_names

_FAILURES = (PhysicsError, DivergenceError, FloatingPointError)


class LeanStepper:
    """The quarter bus: one suite environment for every episode, stepped by the lean loop."""

    def __init__(self, setup: Setup):
        self.setup = setup
        self._env = load("quarter_bus", "step", {"config": setup.config, "random": 0})
        self._model = self._env.physics.model.ptr
        self._scratch = mujoco.MjData(self._model)
        self._gravity = -float(self._model.opt.gravity[2])
        self.written_plant = setup.base_plant
        self._loop = None

    def start(self, road, plant, random: np.random.RandomState) -> np.ndarray:
        if plant != self.written_plant:  # the model was compiled with the base plant
            write_plant(self._model, "", plant, self._gravity)
            mujoco.mj_setConst(self._model, self._scratch)
            self.written_plant = plant
        task = self._env.task
        task.road = road
        task._random = random  # noqa: SLF001 - the task's episode stream (sensor noise, when configured)
        observation = self._env.reset().observation
        self._loop = EpisodeLoop(self._env, False, self.setup.steps)
        return np.array([float(observation[name]) for name in OBSERVATIONS])

    def step(self, forces: np.ndarray):
        """(diverged, frame, body acceleration, deflection, tyre deflection Y2 - W) after one period."""
        loop = self._loop
        diverged = False
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                loop.step(float(forces[0]))
                observation = loop.observation()
        except _FAILURES:
            diverged = True
        state = np.concatenate([loop.qpos, loop.qvel])
        if diverged or not bool(np.all(np.abs(state) < DIVERGED_LIMIT)):
            return True, None, None, None, None
        frame = np.array([float(observation[name]) for name in OBSERVATIONS])
        tyre = float(loop.qpos[loop.wheel_dof] - loop.qpos[loop.road_dof])
        return False, frame, float(observation["body_acceleration"]), float(observation["suspension_deflection"]), tyre

    @property
    def started(self) -> bool:
        return self._loop is not None

    def time_s(self) -> float:
        return float(self._loop.data.time)

    @property
    def data(self):
        """The episode's ``mujoco.MjData``."""
        return self._env.physics.data.ptr

    def joint_positions(self) -> dict[str, float]:
        """Every joint the renderer sets (road plate, wheel, body), m from rest."""
        loop = self._loop
        return {qb.ROAD_JOINT: float(loop.qpos[loop.road_dof]), qb.WHEEL_JOINT: float(loop.qpos[loop.wheel_dof]),
                qb.BODY_JOINT: float(loop.qpos[loop.body_dof])}


class SuiteStepper:
    """Any vehicle: one suite environment for every episode, stepped by ``control.Environment.step``.

    Raises:
        ConfigError: the road-preview sensor is on (``preview.range_m`` > 0): its scans would be of the
            suite's first road, not of each episode's.
    """

    def __init__(self, setup: Setup):
        self.setup = setup
        self._env = load(setup.vehicle, "step", {"config": setup.config, "random": 0})
        check_no_preview(self._env, setup)
        self._keys = observation_names(setup.vehicle)
        self._joints = None
        self._started = False

    def _frame(self, observation) -> np.ndarray:
        return np.concatenate([np.ravel(observation[key]) for key in self._keys]).astype(np.float64)

    def start(self, road, plant, random: np.random.RandomState) -> np.ndarray:
        task = self._env.task
        task.road = road
        task._random = random  # noqa: SLF001 - the task's episode stream (sensor noise, when configured)
        self._started = True
        return self._frame(self._env.reset().observation)

    def step(self, forces: np.ndarray):
        """(diverged, frame, body accelerations, deflections, tyre deflections Y2 - W), per station."""
        physics = self._env.physics
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                observation = self._env.step(forces).observation
        except _FAILURES:
            return True, None, None, None, None
        data = physics.data
        if not bool(np.all(np.abs(np.concatenate([data.qpos, data.qvel])) < DIVERGED_LIMIT)):
            return True, None, None, None, None
        tyre = np.atleast_1d(physics.wheel_displacement()) - np.atleast_1d(physics.road_height())
        return (False, self._frame(observation), np.ravel(observation["body_acceleration"]),
                np.ravel(observation["suspension_deflection"]), tyre)

    @property
    def started(self) -> bool:
        return self._started

    def time_s(self) -> float:
        return float(self._env.physics.data.time)

    @property
    def data(self):
        """The episode's ``mujoco.MjData``."""
        return self._env.physics.data.ptr

    def joint_positions(self) -> dict[str, float]:
        """Every joint of the compiled vehicle by name (its body dofs, each station's plate and wheel)."""
        model = self._env.physics.model.ptr
        if self._joints is None:
            self._joints = [(model.joint(j).name, int(model.jnt_qposadr[j])) for j in range(model.njnt)]
        qpos = self._env.physics.data.qpos
        return {name: float(qpos[address]) for name, address in self._joints}


def check_no_preview(env, setup: Setup) -> None:
    """Refuses the bus's road-preview sensor (``preview.range_m`` > 0), ConfigError: the suite environment
    ``env`` scans its first road, not each episode's."""
    if env.task.preview is not None:
        raise ConfigError(f"{setup.config.source}: preview.range_m: {setup.config.preview.range_m!r}: the "
                          f"{setup.vehicle}'s environments have no road-preview sensor; set it to 0")


def stepper(setup: Setup):
    """The stepper of ``setup``'s vehicle: the lean loop for the quarter bus, the suite's step otherwise."""
    return LeanStepper(setup) if setup.vehicle == "quarter_bus" else SuiteStepper(setup)
