"""The bus's lean episode loop: the same episode as ``sim.suite.episode.run_episode``, without the overhead.

``sim.suite.episode.run_episode`` steps the dm_control ``Environment`` of
``sim.suite.tasks.load``. ``run_fast_bus_episode`` builds the same
environment, resets it the same way, and then does exactly what
``Environment.step`` -> ``BusTask.before_step`` -> ``Physics.step`` do, in
the same order, on the raw MuJoCo arrays, through the same functions
(``sim.suite.tasks.actuate`` and ``observe``, ``StationLayout.drive_road``,
``observations`` and ``trace_row``), without the reward and the ``TimeStep``
of every step. A ``Decoupled`` controller reads only the corner sensors, so only
those are built for it (``StationLayout.corner_observations_of``); the trace rows are
computed once at the end from the state copied each step (``StationLayout.trace_rows``,
the same operations on the whole table); MuJoCo's arrays are read and written through
memoryviews where single numbers are (docs/bus.md, "Speed"). One MuJoCo call is saved
too: ``mj_step`` begins with a full
``mj_forward``, but the state was synced by the last step's ``mj_forward``
(or the reset's) and only the active forces changed since, so the loop
recomputes the acceleration stage alone (``mj_forwardSkip``) and calls the
rest of ``mj_step`` itself (its checks and ``mj_RungeKutta``): the same
floating-point operations on the same inputs. A test checks that the two give the
same trace bit for bit (tests/test_bus_suite.py); a change to the task's step
must be mirrored here. ``sim.run --vehicle half_bus|full_bus`` runs the lean loop.

    from sim.config import load_config
    from sim.suite.bus_episode import run_fast_bus_episode

    config = load_config(None, ["run.vehicle=full_bus"])
    result = run_fast_bus_episode(config, "pid", "pothole", seed=0)
    result.trace.Z, result.trace["Y1_fl"], result.metrics["peak_roll_rad"]
"""

from __future__ import annotations

import time

import mujoco
import numpy as np
from dm_control.rl.control import PhysicsError

from controllers.decoupled import CORNER_SENSORS, Decoupled
from models import bus as mb
from sim.config import Config
from sim.errors import DivergenceError
# The bus's controllers and results are sim.suite.episode's (one episode layer); their callers
# that import them from here keep working while they move.
from sim.suite.episode import (BusEpisodeResult, ControllerError, attach_bus_metrics, build_bus_controller,  # noqa: F401
                               bus_controller_names, call_bus_controller, check_bus_controller,
                               resolve_bus_controller)
from sim.suite.layout import ObservationSource
from sim.suite.tasks import actuate, load, observe
from sim.suite.trace import Trace, bus_columns

# mj_forwardSkip's stage: positions and velocities are current, the accelerations are redone.
_ACCELERATION_STAGE = mujoco.mjtStage.mjSTAGE_VEL


def _episode_setup(config: Config, controller, road, seed, vehicle):
    vehicle = vehicle or config.run.vehicle
    if vehicle not in mb.CORNERS:
        raise ValueError(f"vehicle {vehicle!r} is not a bus; the quarter bus runs sim.suite.fast_episode")
    road = road or config.run.road
    seed = config.run.seed if seed is None else seed
    controller = resolve_bus_controller(config, controller, vehicle)
    env = load(vehicle, road, {"config": config, "random": seed, "record": True})
    return vehicle, road, controller, env


class _BusLoop:
    """Raw-array views of one bus environment's physics, and the step of ``Environment.step``."""

    def __init__(self, env, record: bool, steps: int):
        physics = env.physics
        self.layout = physics.layout
        self.model = model = physics.model.ptr
        self.data = data = physics.data.ptr
        self.n_sub_steps = env._n_sub_steps  # noqa: SLF001 - the Environment's own count
        task = env.task
        self.corners, self.force_limit, self.realism, self.random = (task.corners, task.force_limit_n,
                                                                     task.realism, task.random)
        self.road = task.road
        self.preview = task.preview  # sim.suite.preview, None when off
        self.semi_active = task.semi_active  # every corner's semi-active damper, None for the actuators
        self.qpos, self.qvel, self.qacc, self.ctrl, self.sensordata = (data.qpos, data.qvel, data.qacc, data.ctrl,
                                                                       data.sensordata)
        self.timestep = model.opt.timestep
        self.views = self.layout.memoryviews(data)  # for drive_road, valid while env lives
        self.source = ObservationSource(data)
        self.rk4 = model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
        # What each trace row is computed from (StationLayout.trace_rows, once at the end): the state
        # copied in one call a step, rather than the row's few numpy operations every step.
        self.width = self.layout.trace_source_width
        self.sources = None
        if record:
            self._use_sources(self._new_sources(max(steps, 1)))
        self._state_views = (memoryview(data.qpos), memoryview(data.qvel), memoryview(data.qacc))
        self.rows = 0
        self.warnings = data.warning
        self._warning_counts = data.warning.number  # a live view of MuJoCo's counters
        self.warnings_before = sum(self._warning_counts.tolist())

    def _new_sources(self, rows: int) -> np.ndarray:
        sources = np.full((rows, self.width), np.nan)
        sources[:, -2:] = (0.0, 1.0)  # the constants of StationLayout.trace_row's concatenation
        return sources

    def _use_sources(self, sources: np.ndarray) -> None:
        self.sources, self._flat = sources, memoryview(sources.reshape(-1))

    def _record(self, forces) -> None:
        """The row of ``StationLayout.trace_row(time, qpos, qvel, qacc, forces)``, its source kept:
        (qpos, qvel, qacc, forces, time) copied in through memoryviews."""
        if self.rows == len(self.sources):
            self._use_sources(np.vstack([self.sources, self._new_sources(len(self.sources))]))
        flat, start = self._flat, self.rows * self.width
        for view in self._state_views:
            end = start + len(view)
            flat[start:end] = view
            start = end
        for force in forces:
            flat[start] = force
            start += 1
        flat[start] = self.data.time
        self.rows += 1

    def drive_road(self) -> None:
        """``Physics.drive_road``: ``StationLayout.drive_road`` on the raw arrays."""
        self.layout.drive_road(self.road, self.data.time, self.timestep, *self.views)

    def observation(self):
        """``BusTask.get_observation``: the same entries, in the same order."""
        observation = self.layout.observations_of(self.source.refresh())
        return observe(observation, self.realism, self.random, self.preview, self.data.time)

    def corner_observation(self) -> dict:
        """``observation``'s corner sensors alone (the same numbers and noise draws): what a
        ``Decoupled`` controller reads of it (``Decoupled.corner_forces``)."""
        observation = self.layout.corner_observations_of(self.source.refresh())
        return observe(observation, self.realism, self.random) if self.realism else observation

    def run(self, controller, observation, steps: int) -> None:
        """``steps`` control steps from ``observation`` (the reset's): the controller, then ``step``.

        A ``Decoupled`` controller reads the corner sensors alone, so that is all that is
        built for it (unless a subclass has its own ``__call__``); any other controller gets
        the whole observation.
        """
        if isinstance(controller, Decoupled) and type(controller).__call__ is Decoupled.__call__ \
                and self.preview is None:  # with a preview sensor, the whole observation (its draws in order)
            call, observe_next = controller.corner_forces, self.corner_observation
            observation = {key: observation[key] for key in CORNER_SENSORS}
        else:
            call, observe_next = controller, self.observation
        step = self.step
        for _ in range(steps):
            step(call_bus_controller(call, observation))
            observation = observe_next()

    def step(self, action) -> None:
        """``BusTask.before_step`` then ``Physics.step(n_sub_steps)``."""
        model, data, layout, counts = self.model, self.data, self.layout, self._warning_counts
        forces = actuate(action, self.corners, self.force_limit, self.realism, data.time)
        if self.semi_active is not None:
            forces = self.semi_active.coefficient(forces, self.sensordata[layout.deflection_rate_adr])
        self.ctrl[layout.force_actuator] = forces
        # The roads are already on their profiles at this time (the last step ended with
        # drive_road, as did the reset), and drive_road is idempotent: the task's and
        # Physics.step's calls at the same time and state are skipped, with the same result.
        # mj_step = checks, mj_forward, mj_checkAcc, mj_RungeKutta. The positions and velocities
        # are those of the last mj_forward, so only the accelerations are redone, unless a check
        # reset the state (a diverged run), which then gets the full mj_forward, as in mj_step.
        # (The warning counts are compared inline: a call each costs as much as the comparison.)
        if self.rk4:
            mujoco.mj_forwardSkip(model, data, _ACCELERATION_STAGE, 1)
            if self.sources is not None:
                if sum(counts.tolist()) > self.warnings_before:
                    self._check_warnings()
                self._record(self._recorded(forces))
            mujoco.mj_checkPos(model, data)
            mujoco.mj_checkVel(model, data)
            if sum(counts.tolist()) != self.warnings_before:
                mujoco.mj_forward(model, data)  # a check reset the state (any earlier warning has raised)
            mujoco.mj_checkAcc(model, data)
            mujoco.mj_RungeKutta(model, data, 4)
        else:  # the other integrators: mj_step itself
            if self.sources is not None:
                mujoco.mj_forward(model, data)
                self._check_warnings()
                self._record(self._recorded(forces))
            mujoco.mj_step(model, data)
        for substep in range(1, self.n_sub_steps):
            self.drive_road()
            mujoco.mj_step(model, data)
        layout.drive_road(self.road, data.time, self.timestep, *self.views)
        mujoco.mj_forward(model, data)
        if sum(counts.tolist()) > self.warnings_before:
            self._check_warnings()

    def _recorded(self, forces):
        """The forces of the trace row: the commands, or the semi-active dampers' forces -c s' now."""
        return forces if self.semi_active is None else self.data.actuator_force[self.layout.force_actuator].copy()

    def _check_warnings(self) -> None:
        """As ``Physics.check_invalid_state``: any new MuJoCo warning is a PhysicsError."""
        if sum(self._warning_counts.tolist()) > self.warnings_before:
            names = [name for name, stat in zip(mujoco.mjtWarning.__members__, self.warnings) if stat.number]
            raise PhysicsError(f"Physics state is invalid. Warning(s) raised: {', '.join(names)}")

    def trace(self) -> Trace:
        return Trace.from_table(bus_columns(self.corners), self.layout.trace_rows(self.sources[: self.rows]))


def run_fast_bus_episode(config: Config, controller: Decoupled | str | None = None, road: str | None = None,
                         seed: int | None = None, vehicle: str | None = None, record: bool = True,
                         road_profile=None) -> BusEpisodeResult:
    """Runs one bus episode as ``sim.suite.episode.run_episode`` does, with the same result, faster.

    Args:
        config, controller, road, seed, vehicle: as ``sim.suite.episode.run_episode``.
        record: keep the trace and compute the metrics; False runs the loop alone.
        road_profile: a ``sim.roads.tracks.VehicleRoad`` that replaces the task's road.
    """
    vehicle, road, controller, env = _episode_setup(config, controller, road, seed, vehicle)
    if road_profile is not None:
        if tuple(road_profile.corners) != mb.CORNERS[vehicle]:
            raise ValueError(f"road for corners {road_profile.corners}, the {vehicle} has {mb.CORNERS[vehicle]}")
        if env.task.preview is not None:  # its scans are of the configured road
            raise ValueError("a road_profile replaces the task's road, but the road-preview sensors scan the "
                             "configured one; run it with preview.range_m 0")
        env.task.road = road_profile
    steps = round(config.simulation.duration_s / config.simulation.control_period_s)
    controller.reset()
    status, message = "ok", ""
    started, cpu_started = time.perf_counter(), time.process_time()
    observation = env.reset().observation
    loop = _BusLoop(env, record, steps)
    try:
        loop.run(controller, observation, steps)
    except (PhysicsError, DivergenceError, FloatingPointError, ControllerError) as error:
        status, message = "failed", f"diverged at t={env.physics.data.time:.4f} s: {error}"
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu_started
    names = bus_columns(mb.CORNERS[vehicle])
    trace = loop.trace() if record else Trace.from_table(names, np.zeros((0, len(names))))
    result = BusEpisodeResult(controller.name, road, trace, status=status, message=message, wall_time_s=wall,
                              vehicle=vehicle, cpu_time_s=cpu)
    if result.ok and record:
        attach_bus_metrics(result, config, env.task.road.height_m)
    elif result.ok and not (np.isfinite(loop.qpos).all() and np.isfinite(loop.qvel).all()):
        result.status, result.message = "failed", "diverged: the state holds non-finite values"
    return result
