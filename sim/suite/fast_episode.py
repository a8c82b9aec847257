"""The lean episode loop of every vehicle: the same episode as ``sim.suite.episode.run_episode``, faster.

``run_episode`` steps the dm_control ``Environment`` of ``sim.suite.tasks.load``, which costs
tens of microseconds per control step around a few-microsecond physics step: the reward and
``TimeStep`` of every step, and the dict and checks around them. ``EpisodeLoop`` builds the same
environment, resets it the same way, and then does exactly what ``Environment.step`` ->
``VehicleTask.before_step`` -> ``Physics.step`` do, in the same order, on the raw MuJoCo
arrays, through the same functions (``sim.suite.tasks.actuate`` and ``observe``,
``StationLayout.drive_road`` and its reads), without the reward and the ``TimeStep``:

- a ``Decoupled`` controller reads only the corner sensors, so only those are built for it
  (``StationLayout.corner_observations_of``);
- a trace row's source (``StationLayout.trace_arrays``, the forces, the time) is copied in each
  step through memoryviews, and the rows are computed once at the end (``trace_rows``, the same
  operations on the whole table);
- one MuJoCo call is saved: ``mj_step`` begins with a full ``mj_forward``, but the state was
  synced by the last step's ``mj_forward`` (or the reset's) and only the active forces changed
  since, so under RK4 the loop recomputes the acceleration stage alone (``mj_forwardSkip``) and
  calls the rest of ``mj_step`` itself (its checks and ``mj_RungeKutta``): the same
  floating-point operations on the same inputs.

Tests check that the traces are bit for bit those of ``run_episode`` (tests/test_fast_episode.py,
tests/test_bus_suite.py); a change to the task's step must be mirrored here, and in its compiled
form: a run the compiled batched loop would take (its eligibility and its laws) runs this step in
one numba call (``sim.batch.compiled_episode``: the same trace and metrics, the linear state-space
laws to rounding, docs/batch.md; the result's ``loop`` says which ran, and why not the compiled one). ``sim.run`` runs
this loop for every vehicle::

    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_bus_episode, run_fast_episode

    result = run_fast_episode(load_config(), "pid", "step")
    config = load_config(None, ["run.vehicle=full_bus"])
    result = run_fast_bus_episode(config, "pid", "pothole", seed=0)
    result.trace["Y1_fl"], result.metrics["peak_roll_rad"]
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
from sim.suite.layout import ObservationSource
from sim.suite.episode import (BusEpisodeResult, ControllerError, EpisodeResult, attach_bus_metrics,
                               attach_controller_metrics, attach_metrics, attach_stop_metrics,
                               call_bus_controller, call_controller,
                               resolve_bus_controller, resolve_controller)
from sim.suite.tasks import actuate, load, observe
from sim.suite.trace import Trace, bus_columns

# EpisodeResult.loop: which loop ran the episode (sim.batch.compiled_episode's names, without importing it).
LOOP_COMPILED, LOOP_PYTHON = "compiled episode loop", "episode loop"
# mj_forwardSkip's stage: positions and velocities are current, the accelerations are redone.
_ACCELERATION_STAGE = mujoco.mjtStage.mjSTAGE_VEL


class EpisodeLoop:
    """Raw-array views of one environment's physics (any vehicle), and the step of ``Environment.step``.

    ``qpos``, ``qvel``, ``data`` are MuJoCo's; ``road_dof``, ``wheel_dof``, ``body_dof`` the station
    addresses of the layout (ints on a body in heave alone), for the Gymnasium environment's reads.
    """

    def __init__(self, env, record: bool, steps: int):
        physics = env.physics
        self.model = model = physics.model.ptr
        self.layout = layout = physics.layout.with_tyres_of(model)  # the plant may have been rewritten
        self.data = data = physics.data.ptr
        self.n_sub_steps = env._n_sub_steps  # noqa: SLF001 - the Environment's own count
        task = env.task
        self.corners, self.force_limit, self.realism, self.random = (task.corners, task.force_limit_n,
                                                                     task.realism, task.random)
        self.road = task.road
        self.preview = task.preview  # sim.suite.preview, None when off
        self.semi_active = task.semi_active  # every station's semi-active damper, None for the actuators
        self.qpos, self.qvel, self.ctrl, self.sensordata = data.qpos, data.qvel, data.ctrl, data.sensordata
        self.road_dof, self.wheel_dof, self.body_dof = layout.road_dof, layout.wheel_dof, layout.heave_dof
        if layout.direct:
            self.road_dof, self.wheel_dof = int(layout.road_dof.start), int(layout.wheel_dof.start)
        self.timestep = model.opt.timestep
        self.views = layout.memoryviews(data)  # for drive_road, valid while env lives
        self.read = layout.reader(data)
        self._source = None if layout.direct else ObservationSource(data)  # corner_observation's
        self.rk4 = model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
        # A body in heave alone records its accelerometer: the acceleration stage then redoes the sensors.
        self.skip_sensors = 0 if layout.direct and record else 1
        self.width = layout.trace_source_width
        self.sources = None
        if record:
            self._use_sources(self._new_sources(max(steps, 1)))
        self._state_views = tuple(memoryview(a) for a in layout.trace_arrays(data))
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

    def adopt_sources(self, sources: np.ndarray, rows: int) -> None:
        """Takes the first ``rows`` trace sources of ``sources`` (C-contiguous, ``trace_source_width``
        columns, the last two 0 and 1) as its own: the compiled episode's (``sim.batch.compiled_episode``)."""
        self._use_sources(sources)
        self.rows = rows

    def _record(self, forces) -> None:
        """A trace row's source (``StationLayout.trace_rows``): its arrays, the forces and the time,
        copied in through memoryviews."""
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
        """``VehicleTask.get_observation``: the same entries, in the same order."""
        return observe(self.read(), self.realism, self.random, self.preview, self.data.time)

    def corner_observation(self) -> dict:
        """``observation``'s corner sensors alone (the same numbers and noise draws): what a
        ``Decoupled`` controller reads of it (``Decoupled.corner_forces``)."""
        observation = self.layout.corner_observations_of(self._source.refresh())
        return observe(observation, self.realism, self.random) if self.realism else observation

    def run(self, controller, observation, steps: int, call=call_bus_controller) -> None:
        """``steps`` control steps from ``observation`` (the reset's): ``call(controller, observation)``,
        then ``step``.

        A ``Decoupled`` controller reads the corner sensors alone, so that is all that is
        built for it (unless a subclass has its own ``__call__``); any other controller gets
        the whole observation.
        """
        if isinstance(controller, Decoupled) and type(controller).__call__ is Decoupled.__call__ \
                and self.preview is None:  # with a preview sensor, the whole observation (its draws in order)
            call, controller, observe_next = call_bus_controller, controller.corner_forces, self.corner_observation
            observation = {key: observation[key] for key in CORNER_SENSORS}
        elif not self.realism and self.preview is None:  # observe would return the reading as it is
            observe_next = self.read
        else:
            observe_next = self.observation
        step = self.step
        for _ in range(steps):
            step(call(controller, observation))
            observation = observe_next()

    def step(self, action) -> None:
        """``VehicleTask.before_step`` then ``Physics.step(n_sub_steps)``."""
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
            mujoco.mj_forwardSkip(model, data, _ACCELERATION_STAGE, self.skip_sensors)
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

    def finite(self) -> bool:
        return bool(np.isfinite(self.qpos).all() and np.isfinite(self.qvel).all())


def _run(config: Config, vehicle: str, name: str, controller, call, road: str, seed: int, record: bool,
         road_profile, compiled: bool = True, why: str = "") -> EpisodeResult:
    """The episode of ``controller`` on ``vehicle``, its result as ``run_episode`` gives it: in one compiled
    call where the run qualifies (``sim.batch.compiled_episode``, the same result), else ``EpisodeLoop.run``
    (``compiled`` False: always; ``why``: the reason said in the result's ``loop``)."""
    env = load(vehicle, road, {"config": config, "random": seed, "record": True})
    if road_profile is not None:
        if vehicle != "quarter_bus" and tuple(road_profile.corners) != mb.CORNERS[vehicle]:
            raise ValueError(f"road for corners {road_profile.corners}, the {vehicle} has {mb.CORNERS[vehicle]}")
        if env.task.preview is not None:  # its scans are of the configured road
            raise ValueError("a road_profile replaces the task's road, but the road-preview sensor scans the "
                             "configured one; run it with preview.range_m 0")
        env.task.road = road_profile
    steps = round(config.simulation.duration_s / config.simulation.control_period_s)
    controller.reset()
    status, message = "ok", ""
    started, cpu_started = time.perf_counter(), time.process_time()
    observation = env.reset().observation
    loop = EpisodeLoop(env, record, steps)
    plan = None
    if compiled:
        from sim.batch.eligibility import plant_reason  # before numba's import, which a refused run spares

        why = plant_reason(config) or ""
    if compiled and not why:
        from sim.batch import compiled_episode

        plan, why = compiled_episode.plan(config, name, controller, loop)
    if plan is not None:
        stopped = compiled_episode.run(loop, plan, steps, record)
        if stopped is not None:  # the Python loop's result is the one of record (its failure, its message)
            tried, tried_cpu = time.perf_counter() - started, time.process_time() - cpu_started
            result = _run(config, vehicle, name, controller, call, road, seed, record, road_profile, False,
                          f"the compiled loop stopped: {stopped}")
            result.wall_time_s += tried  # the times of both tries: what the episode cost
            if vehicle != "quarter_bus":
                result.cpu_time_s += tried_cpu
            return result
    else:
        try:
            loop.run(controller, observation, steps, call)
        except (PhysicsError, DivergenceError, FloatingPointError, ControllerError) as error:
            status, message = "failed", f"diverged at t={env.physics.data.time:.4f} s: {error}"
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu_started
    names = bus_columns(env.task.corners)
    trace = loop.trace() if record else Trace.from_table(names, np.zeros((0, len(names))))
    if vehicle == "quarter_bus":
        result = EpisodeResult(name, road, trace, status=status, message=message, wall_time_s=wall)
    else:
        result = BusEpisodeResult(name, road, trace, status=status, message=message, wall_time_s=wall,
                                  vehicle=vehicle, cpu_time_s=cpu)
    result.loop = LOOP_COMPILED if plan is not None else f"{LOOP_PYTHON} ({why})" if why else LOOP_PYTHON
    if result.ok and record and vehicle == "quarter_bus":
        attach_metrics(result, config.plant, env.task.road.height_m, config.nonlinear.tyre_liftoff)
        attach_stop_metrics(result, config)
    elif result.ok and record:
        attach_bus_metrics(result, config, env.task.road.height_m)
    elif result.ok and not loop.finite():
        result.status, result.message = "failed", "diverged: the state holds non-finite values"
    attach_controller_metrics(result, controller, metrics=record)
    return result


def run_fast_episode(config: Config, controller=None, road: str | None = None, seed: int | None = None,
                     road_profile=None, record: bool = True, vehicle: str | None = None,
                     compiled: bool = True) -> EpisodeResult:
    """Runs one episode as ``sim.suite.episode.run_episode`` does, with the same result, faster.

    Args:
        config, controller, road, seed: as ``run_episode``.
        road_profile: a road that replaces the task's configured one (training uses random roads; the
            bus: a ``sim.roads.tracks.VehicleRoad``).
        record: keep the trace and compute the metrics; False runs the loop alone
            (the result then has an empty trace and no metrics).
        vehicle: quarter_bus, half_bus or full_bus; None: the quarter bus (the callers of its own loop).
        compiled: the episode in one compiled call where the run qualifies (``sim.batch.compiled_episode``:
            the same result, the linear state-space laws to rounding); False: the Python loop always.

    Returns:
        The episode's result (a ``BusEpisodeResult`` on the bus), with the same trace, metrics and
        status as ``run_episode``.
    """
    if vehicle not in (None, "quarter_bus"):
        return run_fast_bus_episode(config, controller, road, seed, vehicle, record, road_profile, compiled)
    name, controller = resolve_controller(config, controller)
    return _run(config, "quarter_bus", name, controller, call_controller, road or config.run.road,
                config.run.seed if seed is None else seed, record, road_profile, compiled)


def run_fast_bus_episode(config: Config, controller=None, road: str | None = None, seed: int | None = None,
                         vehicle: str | None = None, record: bool = True, road_profile=None,
                         compiled: bool = True) -> BusEpisodeResult:
    """``run_fast_episode`` of a bus (``vehicle``: half_bus or full_bus, default ``run.vehicle``).

    Args:
        compiled: as ``run_fast_episode``'s.
        controller: a ``Decoupled`` or whole-vehicle controller, a registered name, or None.
        road_profile: a ``sim.roads.tracks.VehicleRoad`` that replaces the task's road.
    """
    vehicle = vehicle or config.run.vehicle
    if vehicle not in mb.CORNERS:
        raise ValueError(f"vehicle {vehicle!r} is not a bus; the quarter bus runs run_fast_episode")
    controller = resolve_bus_controller(config, controller, vehicle)
    return _run(config, vehicle, controller.name, controller, call_bus_controller, road or config.run.road,
                config.run.seed if seed is None else seed, record, road_profile, compiled)
