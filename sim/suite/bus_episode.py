"""Bus episodes: decoupled controllers on a half- or full-bus task, through dm_control or a lean loop.

``run_bus_episode`` steps the dm_control ``Environment`` of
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
from dataclasses import dataclass

import mujoco
import numpy as np
from dm_control.rl.control import PhysicsError

import controllers
from controllers import coupled
from controllers.decoupled import CORNER_SENSORS, Decoupled, check_per_corner, runs_per_corner
from models import bus as mb
from sim.analysis import bus_metrics
from sim.analysis import metrics as quarter_metrics
from sim.config import Config, blame_option
from sim.errors import ConfigError, DivergenceError, UserError
from sim.suite.layout import ObservationSource
from sim.suite.tasks import actuate, load, observe
from sim.suite.vehicles import bus_parameters
from sim.suite.trace import Trace, bus_columns
from sim.suite.episode import ControllerError, EpisodeResult, build_controller

# mj_forwardSkip's stage: positions and velocities are current, the accelerations are redone.
_ACCELERATION_STAGE = mujoco.mjtStage.mjSTAGE_VEL


@dataclass
class BusEpisodeResult(EpisodeResult):
    """``sim.suite.episode.EpisodeResult`` of a bus: ``trace`` has the bus's columns; metrics of ``bus_metrics``."""

    vehicle: str = "full_bus"
    cpu_time_s: float = 0.0  # the process's CPU time in the control loop (bench/bench_bus.py)

    @property
    def corners(self) -> tuple[str, ...]:
        return mb.CORNERS[self.vehicle]


def bus_controller_names() -> tuple[str, ...]:
    """The controllers a bus runs: each registered one that runs per corner, then the whole-vehicle ones
    (a lazily registered one is a built-in, per corner, and is not imported to ask)."""
    from controllers.registry import loaded_class

    per_corner = [n for n in controllers.names() if loaded_class(n) is None or runs_per_corner(loaded_class(n))]
    return (*per_corner, *coupled.COUPLED)


def check_bus_controller(name: str) -> None:
    """Refuses (UserError, one line) a controller that is unknown or cannot run per corner."""
    if coupled.is_coupled(name):  # a whole-vehicle controller (controllers/coupled.py)
        return
    if name not in controllers.names():  # the bus's own list, not the quarter bus's
        raise UserError(f"unknown controller {name!r} of the bus; choose one of: {', '.join(bus_controller_names())}")
    check_per_corner(name, controllers.controller_class(name))


def build_bus_controller(config: Config, name: str, vehicle: str | None = None,
                         vectorise: bool | None = None) -> Decoupled | coupled.WholeVehicleController:
    """Controller ``name`` of ``config`` at every corner of ``vehicle`` (``controllers.decoupled``),
    or the whole-vehicle controller ``name`` of ``controllers.coupled`` built for that bus.

    Raises:
        UserError: unknown controller, one that cannot run per corner, or a parameter not allowed.
    """
    vehicle = vehicle or config.run.vehicle
    check_bus_controller(name)
    if coupled.is_coupled(name):
        try:
            return coupled.make_coupled(name, bus_parameters(config, vehicle), config.simulation.control_period_s,
                                        config.controllers.get(name), config.actuator.force_limit_n)
        except ConfigError as error:
            raise blame_option(error, config.overrides, config.source) from None
    return Decoupled(lambda: build_controller(config, name), mb.CORNERS[vehicle], vectorise, name)


def _resolve(config: Config, controller, vehicle: str) -> Decoupled:
    if controller is None or isinstance(controller, str):
        return build_bus_controller(config, controller or config.run.controller, vehicle)
    if not isinstance(controller, (Decoupled, coupled.WholeVehicleController)):
        raise TypeError(f"a bus runs a controllers.decoupled.Decoupled (or a name), got {type(controller).__name__}")
    if controller.corners != mb.CORNERS[vehicle]:
        raise ValueError(f"controller for corners {controller.corners}, the {vehicle} has {mb.CORNERS[vehicle]}")
    return controller


def call_bus_controller(controller: Decoupled, observation) -> np.ndarray:
    """Calls ``controller``; its own exception or a malformed force fails the episode (ControllerError)."""
    try:
        return controller(observation)
    except Exception as error:
        raise ControllerError(f"controller raised {type(error).__name__}: {error}") from error


def _episode_setup(config: Config, controller, road, seed, vehicle):
    vehicle = vehicle or config.run.vehicle
    if vehicle not in mb.CORNERS:
        raise ValueError(f"vehicle {vehicle!r} is not a bus; the quarter bus runs sim.suite.fast_episode")
    road = road or config.run.road
    seed = config.run.seed if seed is None else seed
    controller = _resolve(config, controller, vehicle)
    env = load(vehicle, road, {"config": config, "random": seed, "record": True})
    return vehicle, road, controller, env


def run_bus_episode(config: Config, controller: Decoupled | str | None = None, road: str | None = None,
                    seed: int | None = None, vehicle: str | None = None) -> BusEpisodeResult:
    """Runs ``controller`` at every corner on bus task ``road`` through the dm_control Environment.

    Args:
        config: the resolved configuration.
        controller: a ``Decoupled``, a registered name, or None for ``config.run.controller``.
        road: a bus task name, or None for ``config.run.road``.
        seed: episode seed, or None for ``config.run.seed``.
        vehicle: half_bus or full_bus, or None for ``config.run.vehicle``.

    Returns:
        The result; a diverging run has status "failed" and is never given metrics.
    """
    vehicle, road, controller, env = _episode_setup(config, controller, road, seed, vehicle)
    controller.reset()
    status, message = "ok", ""
    started, cpu_started = time.perf_counter(), time.process_time()
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            timestep = env.reset()
            while not timestep.last():
                timestep = env.step(call_bus_controller(controller, timestep.observation))
    except (PhysicsError, DivergenceError, FloatingPointError, ControllerError) as error:
        status, message = "failed", f"diverged at t={env.physics.data.time:.4f} s: {error}"
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu_started
    result = BusEpisodeResult(controller.name, road, env.task.recorder.trace(), status=status, message=message,
                              wall_time_s=wall, vehicle=vehicle, cpu_time_s=cpu)
    if result.ok:
        attach_bus_metrics(result, config, env.task.road.height_m)
    return result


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
    """Runs one bus episode as ``run_bus_episode`` does, with the same result, faster.

    Args:
        config, controller, road, seed, vehicle: as ``run_bus_episode``.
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


def attach_bus_metrics(result: BusEpisodeResult, config: Config, road_height_m: float, values=None) -> None:
    """Gives a finished bus episode its metrics, or marks it failed if its trace is not finite.
    ``values``: its figures already computed (``sim.batch.metrics.bus_rows``), else computed here."""
    if values is None:
        values = bus_metrics.compute(result.trace, road_height_m, bus_parameters(config, result.vehicle),
                                     tyre_liftoff=config.nonlinear.tyre_liftoff)
        from sim.analysis import seats  # the passengers' ISO 2631-1 figures (docs/ride.md)

        values.update(seats.compute(result.trace, config))
    if not (quarter_metrics.all_finite(values) and bool(np.all(np.isfinite(result.trace.to_array())))):
        result.status, result.message = "failed", "diverged: the trace holds non-finite values"
    else:
        result.metrics = values
        from sim.suite.episode import attach_stop_metrics

        attach_stop_metrics(result, config)
