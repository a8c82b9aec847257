"""A lean episode loop: the same Physics and Task as ``sim.suite.episode.run_episode``, without the overhead.

``run_episode`` steps a dm_control ``Environment``, which costs about 40 us
per control step around a 6.5 us physics step: the reward and ``TimeStep`` of
every step, and the dict and checks around them.
This loop builds the same environment (``sim.suite.tasks.load``), resets it the
same way, and then does exactly what ``Environment.step`` ->
``QuarterBusTask.before_step`` -> ``Physics.step`` do, in the same order and
with the same floating-point operations, on the raw MuJoCo arrays: the road
plate is driven by ``sim.suite.physics.drive_road_plates``, the function
``Physics.drive_road`` calls, and observations and trace rows read the same
sensor and state entries as the accessors. The reward is not computed:
nothing depends on it. A test checks that the traces are bit for bit those of
``run_episode``; a change to the task's step must be mirrored here.
"""

from __future__ import annotations

import collections
import time

import mujoco
import numpy as np
from dm_control.rl.control import PhysicsError

from controllers.base import Controller
from models import quarter_bus as qb
from sim.config import Config
from sim.suite.episode import (ControllerError, EpisodeResult, attach_metrics, attach_stop_metrics,
                               call_controller, resolve_controller)
from sim.errors import DivergenceError
from sim.suite.physics import drive_road_plates
from sim.roads.base import Road
from sim.suite.tasks import OBSERVATIONS
from sim.suite.tasks import load_task as load
from sim.suite.trace import COLUMNS, Trace


class _Loop:
    """Raw-array views of one environment's physics, and the step of ``Environment.step``."""

    def __init__(self, env, record: bool, steps: int):
        physics = env.physics
        self.model = model = physics.model.ptr
        self.data = data = physics.data.ptr
        self.n_sub_steps = env._n_sub_steps  # noqa: SLF001 - the Environment's own count
        self.force_limit = env.task.force_limit_n
        realism = env.task.realism  # one sim.suite.realism.Realism per station, None when ideal
        self.realism, self.random = (realism[0] if realism else None), env.task.random
        self.preview = env.task.preview  # sim.suite.preview, None when off
        self.semi_active = env.task.semi_active  # the semi-active damper, None for the actuator
        self.qpos, self.qvel, self.ctrl, self.sensordata = data.qpos, data.qvel, data.ctrl, data.sensordata
        joint = lambda name: int(model.jnt_dofadr[model.joint(name).id])  # noqa: E731
        self.road_dof, self.wheel_dof, self.body_dof = joint(qb.ROAD_JOINT), joint(qb.WHEEL_JOINT), joint(qb.BODY_JOINT)
        tyre = model.tendon(qb.TYRE_TENDON).id
        self.tyre_spring_length = model.tendon_lengthspring[tyre, 0]
        self.tyre_stiffness = model.tendon_stiffness[tyre]
        self.tyre_damping = model.tendon_damping[tyre]
        road_actuator = model.actuator(qb.ROAD_DRIVE)
        self.road_actuator = road_actuator.id
        self.road_mass = float(road_actuator.gear[0])
        self.force_actuator = model.actuator(qb.ACTIVE_FORCE).id
        sensor = lambda name: int(model.sensor_adr[model.sensor(name).id])  # noqa: E731
        self.deflection_adr = sensor("suspension_deflection")
        self.deflection_rate_adr = sensor("suspension_velocity")
        self.body_acc_adr = sensor("body_accelerometer") + 2
        self.wheel_acc_adr = sensor("wheel_accelerometer") + 2
        self.gravity = -float(model.opt.gravity[2])
        self.timestep = model.opt.timestep
        self.road = env.task.road
        self.table = np.full((steps, len(COLUMNS)), np.nan) if record else None
        self.rows = 0
        self.warnings = data.warning
        self._warning_counts = data.warning.number  # a live view of MuJoCo's counters
        self.warnings_before = sum(self._warning_counts.tolist())

    def drive_road(self) -> None:
        """``Physics.drive_road`` on the raw arrays (``sim.suite.physics.drive_road_plates``)."""
        drive_road_plates(self.road, self.data.time, self.timestep, self.qpos, self.qvel, self.ctrl,
                          self.road_dof, self.wheel_dof, self.road_actuator, self.tyre_spring_length,
                          self.tyre_stiffness, self.tyre_damping, self.road_mass)

    def observation(self) -> collections.OrderedDict:
        """``QuarterBusTask.get_observation``: the same entries, in the same order."""
        s, qvel, g = self.sensordata, self.qvel, self.gravity
        values = (s[self.deflection_adr], s[self.deflection_rate_adr], s[self.body_acc_adr] - g,
                  qvel[self.body_dof], s[self.wheel_acc_adr] - g, qvel[self.wheel_dof])
        observation = collections.OrderedDict(
            (name, np.array(float(v), dtype=np.float64)) for name, v in zip(OBSERVATIONS, values))
        if self.realism is not None:
            self.realism.observe(observation, self.random)
        if self.preview is not None:
            self.preview.observe(observation, self.data.time, self.random)
        return observation

    def step(self, action) -> None:
        """``QuarterBusTask.before_step`` then ``Physics.step(n_sub_steps)``."""
        model, data = self.model, self.data
        force = float(np.asarray(action, dtype=float).reshape(-1)[0])
        if not np.isfinite(force):
            raise DivergenceError(f"controller returned a non-finite force {force!r} at t={data.time:.4f} s")
        if self.realism is not None:
            force = self.realism.actuate(force)
        elif self.force_limit is not None:
            force = min(max(force, -self.force_limit), self.force_limit)
        if self.semi_active is not None:
            force = self.semi_active.coefficient(force, self.sensordata[self.deflection_rate_adr])
        self.ctrl[self.force_actuator] = force
        # The road is already on its profile at this time (the last step ended with
        # drive_road, as did the reset), and drive_road is idempotent: Physics.step's
        # calls at the same time and state are skipped, with the same result.
        if self.table is not None:
            mujoco.mj_forward(model, data)
            self._check_warnings()
            self._record(force if self.semi_active is None else float(data.actuator_force[self.force_actuator]))
        for substep in range(self.n_sub_steps):
            if substep:
                self.drive_road()
            mujoco.mj_step(model, data)
        self.drive_road()
        mujoco.mj_forward(model, data)
        self._check_warnings()

    def _record(self, force: float) -> None:
        qpos, qvel = self.qpos, self.qvel
        if self.rows == len(self.table):
            self.table = np.vstack([self.table, np.full_like(self.table, np.nan)])
        self.table[self.rows] = (
            self.data.time, qpos[self.road_dof], qvel[self.road_dof], qpos[self.body_dof], qvel[self.body_dof],
            qpos[self.wheel_dof], qvel[self.wheel_dof], force, self.sensordata[self.body_acc_adr] - self.gravity,
        )
        self.rows += 1

    def _check_warnings(self) -> None:
        """As ``Physics.check_invalid_state``: any new MuJoCo warning is a PhysicsError."""
        if sum(self._warning_counts.tolist()) > self.warnings_before:  # 4x cheaper than ndarray.sum
            names = [name for name, stat in zip(mujoco.mjtWarning.__members__, self.warnings) if stat.number]
            raise PhysicsError(f"Physics state is invalid. Warning(s) raised: {', '.join(names)}")

    def trace(self) -> Trace:
        return Trace.from_table(COLUMNS, self.table[: self.rows])


def run_fast_episode(config: Config, controller: Controller | str | None = None, road: str | None = None,
                     seed: int | None = None, road_profile: Road | None = None,
                     record: bool = True, vehicle: str | None = None) -> EpisodeResult:
    """Runs one episode as ``sim.suite.episode.run_episode`` does, with the same result, faster.

    Args:
        config, controller, road, seed: as ``run_episode``.
        road_profile: a road that replaces the task's configured one (training uses random roads).
        record: keep the trace and compute the metrics; False runs the loop alone
            (the result then has an empty trace and no metrics).
        vehicle: quarter_bus (this module's loop), or half_bus / full_bus (the bus's loop,
            ``sim.suite.bus_episode``); None: the quarter bus (the callers of its own loop).

    Returns:
        The episode's result, with the same trace, metrics and status as ``run_episode``.
    """
    if vehicle not in (None, "quarter_bus"):
        from sim.suite.bus_episode import run_fast_bus_episode

        return run_fast_bus_episode(config, controller, road, seed, vehicle, record, road_profile)
    road = road or config.run.road
    seed = config.run.seed if seed is None else seed
    name, controller = resolve_controller(config, controller)
    env = load(road, {"config": config, "random": seed, "record": True})
    if road_profile is not None:
        if env.task.preview is not None:  # its scans are of the configured road
            raise ValueError("a road_profile replaces the task's road, but the road-preview sensor scans the "
                             "configured one; run it with preview.range_m 0")
        env.task.road = road_profile
    steps = round(config.simulation.duration_s / config.simulation.control_period_s)
    controller.reset()
    status, message = "ok", ""
    started = time.perf_counter()
    observation = env.reset().observation
    loop = _Loop(env, record, steps)
    try:
        for _ in range(steps):
            loop.step(call_controller(controller, observation))
            observation = loop.observation()
    except (PhysicsError, DivergenceError, FloatingPointError, ControllerError) as error:
        status = "failed"
        message = f"diverged at t={env.physics.data.time:.4f} s: {error}"
    wall = time.perf_counter() - started
    trace = loop.trace() if record else Trace(*(np.zeros(0) for _ in COLUMNS))
    result = EpisodeResult(name, road, trace, status=status, message=message, wall_time_s=wall)
    if result.ok and record:
        attach_metrics(result, config.plant, env.task.road.height_m, config.nonlinear.tyre_liftoff)
        attach_stop_metrics(result, config)
    elif result.ok and not (np.isfinite(loop.qpos).all() and np.isfinite(loop.qvel).all()):
        result.status, result.message = "failed", "diverged: the state holds non-finite values"
    return result
