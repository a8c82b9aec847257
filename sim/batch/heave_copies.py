"""The quarter bus's copies of the batched episode (``sim.batch.batched``): one station in heave, N plants.

A Python loop around one bus costs tens of microseconds per control step
around a 6 us physics step. Here N copies of the mechanism
(``models/quarter_bus.xml``, attached N times to one ``mujoco.MjSpec`` with
the prefixes ``bus0/``, ``bus1/``, ...) share one ``mj_step``, the road
plates are driven with numpy over all copies exactly as
``Physics.drive_road`` drives one, sensors and states are read through
strided views, and one vectorised controller (``Controller.vectorised``)
computes all N forces at once. For passive, the PID family and the skyhook
family the whole loop, ``mj_step`` included, is one compiled call instead
(``sim.batch.compiled_loop.run_heave``), bit for bit this one (``_python_loop``); for the
linear state-space controllers (``sim.batch.linear_law``: lqr, hinf, h2, and the
whole-vehicle modal_skyhook, roll_skyhook and full_lqr, which run batched only so)
too, to rounding; for the nn (``sim.batch.nn_law``) bit for bit, its learnt networks handed back to
the controller as this loop leaves them.

The copies (``sim.batch.copies``: ``build_batched_spec``, ``batched_model``)
do not interact, and leave out what is only drawn.

A copy that diverges (a force beyond ``DIVERGED_FORCE_N`` or a state beyond
``DIVERGED_LIMIT``, non-finite ones included) is frozen at rest so that it cannot poison the others
(MuJoCo resets the whole model when one value blows up); its result is then None, and
``sim.batch.batched`` runs it again alone through ``sim.suite.fast_episode``, whose result (status,
message, trace) is the one of record. A MuJoCo warning belongs to the whole model:
every copy still running is then run alone the same way.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping, Sequence

import mujoco
import numpy as np

from models import quarter_bus as qb
from sim.analysis import metrics as metrics_module
from sim.batch import compiled_loop, loop_kernels, nn_coupled_law, nn_law
from sim.batch.eligibility import BATCHED, COMPILED, Fallback, dofs_reason
from sim.batch import metrics as batch_metrics
from sim.batch.copies import COPY_PREFIX, batched_model
from sim.batch.loop_kernels import DIVERGED_FORCE_N, DIVERGED_LIMIT
from sim.config import Config, PlantConfig
from sim.suite.episode import EpisodeResult, build_controller
from sim.suite.physics import drive_road_plates
from sim.suite.tasks import OBSERVATIONS
from sim.suite.tasks import load_task as load
from sim.suite.trace import Trace

_POST_BLOCK = 16  # copies per block of the trace's body_acc and the metrics after the loop
def _index(addresses: Sequence[int]):
    """A slice when the addresses are evenly spaced (a strided view, no copies), else an array."""
    addresses = np.asarray(addresses, dtype=int)
    steps = np.diff(addresses)
    if addresses.size == 1 or (steps.size and np.all(steps == steps[0]) and steps[0] > 0):
        stride = int(steps[0]) if steps.size else 1
        return slice(int(addresses[0]), int(addresses[-1]) + 1, stride)
    return addresses


class _Observation(Mapping):
    """The task's observation for every copy, each an array of shape (n,).

    Displacements and velocities are read from the state; the accelerations
    need a forward pass, which is run only if the controller asks for one.
    """

    def __init__(self, batch: "BatchedBuses"):
        self._batch = batch
        self._values: dict[str, np.ndarray] = {}

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._values:
            self._values[name] = self._batch.observe(name)
        return self._values[name]

    def __iter__(self):
        return iter(OBSERVATIONS)

    def __len__(self) -> int:
        return len(OBSERVATIONS)


class BatchedBuses:
    """Raw-array views of N copies in one model, and the steps of ``sim.suite.fast_episode.EpisodeLoop``."""

    def __init__(self, model: mujoco.MjModel, road):
        self.model, self.data = model, mujoco.MjData(model)
        self.road = road
        n = self.n = sum(1 for i in range(model.nbody) if model.body(i).name.endswith("/bus_body"))

        def each(kind: str, name: str, address) -> list[int]:
            return [int(address(getattr(model, kind)(COPY_PREFIX.format(i) + name))) for i in range(n)]

        dof = lambda element: model.jnt_dofadr[element.id]  # noqa: E731
        self.road_dof = _index(each("joint", qb.ROAD_JOINT, dof))
        self.wheel_dof = _index(each("joint", qb.WHEEL_JOINT, dof))
        self.body_dof = _index(each("joint", qb.BODY_JOINT, dof))
        if not np.array_equal(model.jnt_qposadr, model.jnt_dofadr):
            raise ValueError("every joint must have equal qpos and qvel addresses")
        self.force_actuator = _index(each("actuator", qb.ACTIVE_FORCE, lambda a: a.id))
        self.road_actuator = _index(each("actuator", qb.ROAD_DRIVE, lambda a: a.id))
        sensor = lambda offset: lambda s: model.sensor_adr[s.id] + offset  # noqa: E731
        self.body_acc_adr = _index(each("sensor", "body_accelerometer", sensor(2)))
        self.wheel_acc_adr = _index(each("sensor", "wheel_accelerometer", sensor(2)))
        # The suspension's constants per copy: the trace's body acceleration is computed from them.
        suspension = np.array(each("tendon", qb.SUSPENSION_TENDON, lambda t: t.id))
        self.suspension_stiffness = model.tendon_stiffness[suspension].copy()
        self.suspension_damping = model.tendon_damping[suspension].copy()
        self.suspension_spring_length = model.tendon_lengthspring[suspension, 0].copy()
        self.body_mass = np.array([model.body(COPY_PREFIX.format(i) + "bus_body").mass[0] for i in range(n)])
        # Sensors are off while stepping (they cost a sixth of mj_step here) and on only for a
        # forward pass that a controller reading an accelerometer asks for (``observe``).
        sensor_bit = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        self._sensors_off = int(model.opt.disableflags) | sensor_bit
        self._sensors_on = int(model.opt.disableflags) & ~sensor_bit
        model.opt.disableflags = self._sensors_off
        tyre = np.array(each("tendon", qb.TYRE_TENDON, lambda t: t.id))
        self.tyre_spring_length = model.tendon_lengthspring[tyre, 0].copy()
        self.tyre_stiffness = model.tendon_stiffness[tyre].copy()
        self.tyre_damping = model.tendon_damping[tyre].copy()
        self.road_mass = float(model.actuator(COPY_PREFIX.format(0) + qb.ROAD_DRIVE).gear[0])
        self.gravity = -float(model.opt.gravity[2])
        self.timestep = model.opt.timestep
        data = self.data
        self.qpos, self.qvel, self.ctrl, self.sensordata = data.qpos, data.qvel, data.ctrl, data.sensordata
        self.warnings_before = 0
        self._warning_counts = data.warning.number  # a live view: one read per step

    # -- the steps of the single-bus loop, over all copies ---------------------------------
    def drive_road(self) -> None:
        """``Physics.drive_road`` for every plate at once (``sim.suite.physics.drive_road_plates``)."""
        drive_road_plates(self.road, self.data.time, self.timestep, self.qpos, self.qvel, self.ctrl,
                          self.road_dof, self.wheel_dof, self.road_actuator, self.tyre_spring_length,
                          self.tyre_stiffness, self.tyre_damping, self.road_mass)

    def reset(self) -> None:
        """At rest on the road with no force, as ``QuarterBusTask.initialize_episode``."""
        mujoco.mj_resetData(self.model, self.data)
        self.drive_road()
        self.forward_with_sensors()
        self.warnings_before = int(self._warning_counts.sum())

    def observe(self, name: str) -> np.ndarray:
        qpos, qvel = self.qpos, self.qvel
        if name == "suspension_deflection":  # the tendon's length is exactly Y1 - Y2
            return qpos[self.body_dof] - qpos[self.wheel_dof]
        if name == "suspension_velocity":
            return qvel[self.body_dof] - qvel[self.wheel_dof]
        if name == "body_velocity":
            return qvel[self.body_dof].copy()
        if name == "wheel_velocity":
            return qvel[self.wheel_dof].copy()
        if name in ("body_acceleration", "wheel_acceleration"):
            if not self._forward_done:  # as the single loop: road on its profile, then forward
                self.drive_road()
                self.forward_with_sensors()
            adr = self.body_acc_adr if name == "body_acceleration" else self.wheel_acc_adr
            return self.sensordata[adr] - self.gravity
        raise KeyError(name)

    def forward_with_sensors(self) -> None:
        """``mj_forward`` with the sensors computed (they are off while stepping)."""
        model = self.model
        model.opt.disableflags = self._sensors_on
        try:
            mujoco.mj_forward(model, self.data)
        finally:
            model.opt.disableflags = self._sensors_off
        self._forward_done = True

    def body_acceleration(self, force: np.ndarray, Y1=None, Y1_dot=None, Y2=None, Y2_dot=None,
                          copies: slice = slice(None)) -> np.ndarray:
        """Y1'' of every copy at the current state (or the given one: arrays of shape (copies, steps)
        of the copies ``copies``) with ``force`` applied, m/s^2.

        The body's slide joint has the mass matrix entry m1 alone, so MuJoCo's
        forward dynamics give (f + F)/m1 - g with f the suspension tendon's force
        -k1 (L - L0) - c1 L', L = Y1 - Y2 (the preload L0 carries the weight). The
        single-bus path reads the same quantity from the accelerometer; they agree
        to rounding (tests: 1e-9 of the column's largest value).
        """
        if Y1 is None:
            qpos, qvel = self.qpos, self.qvel
            body, wheel = self.body_dof, self.wheel_dof
            Y1, Y1_dot, Y2, Y2_dot = qpos[body], qvel[body], qpos[wheel], qvel[wheel]
        length = Y1 - Y2
        rate = Y1_dot - Y2_dot
        per_copy = (-1,) + (1,) * (np.ndim(length) - 1)  # rows of (copies, steps) arrays are copies
        stiffness, damping, spring_length, mass = (value.reshape(per_copy) for value in (
            self.suspension_stiffness[copies], self.suspension_damping[copies], self.suspension_spring_length[copies],
            self.body_mass[copies]))
        tendon_force = -stiffness * (length - spring_length) - damping * rate
        return (tendon_force + force) / mass - self.gravity

    def new_warnings(self) -> bool:
        return int(self._warning_counts.sum()) > self.warnings_before


@dataclasses.dataclass
class _Columns:
    """Per-copy rows of the trace, each (copies, steps)."""

    Y1: np.ndarray
    Y1_dot: np.ndarray
    Y2: np.ndarray
    Y2_dot: np.ndarray
    F: np.ndarray
    body_acc: np.ndarray


def run_heave_copies(config: Config, plants: Sequence, controller: str, road: str, seed: int,
                     compiled: bool = True, networks: list | None = None) -> tuple[list, str, float]:
    """Runs ``controller`` on ``road`` once per plant, all in one model; see the module text.

    Args:
        config: the common configuration (its plant is replaced by each of ``plants``), the
            controller's design.
        plants: one ``PlantParameters`` per episode.
        controller: a registered controller whose class is ``vectorised``.
        road, seed: the task and episode seed, as ``run_episode``.
        compiled: run the loop compiled whole when the controller's law is one of
            ``sim.batch.compiled_loop``'s (the same results, bit for bit); False: the Python loop.
        networks: a list that receives nn_coupled's learnt network of each copy, in order (a
            ``CoupledRTRLKernel`` each, as ``BodyCopies.learnt_networks``); None: they are not kept.

    Returns:
        (one result per plant, in order, with the trace and metrics ``run_episode`` gives, to
        rounding (the copies are different models, see docs/batch.md), or None for a copy that
        only its run alone can give; the loop taken, ``BATCHED`` or ``COMPILED``; each copy's share
        of the batch's wall time, s, which is each result's).
    """
    simulation = config.simulation
    env = load(road, {"config": config, "random": seed})  # the task's road and force limit
    if env.task.preview is not None:  # no copy has the sensor: preview_lqr's scan would be missing (as the bus's)
        raise ValueError("a road preview cannot run batched")
    force_limit = env.task.force_limit_n
    steps = round(simulation.duration_s / simulation.control_period_s)
    n_sub_steps = env._n_sub_steps  # noqa: SLF001 - the Environment's own count
    ctrl = build_controller(config, controller)
    model = batched_model(plants, simulation.timestep_s, simulation.integrator)
    reason = dofs_reason(model)
    if reason is not None:
        raise Fallback(reason)
    batch = BatchedBuses(model, env.task.road)
    n = batch.n
    # One row per copy (copies, steps), written a column per step: each copy's trace is then a
    # contiguous row, as batch_metrics wants it, with no transpose after the loop (a transpose of
    # the whole table costs more than the strided writes).
    recorded = _Columns(*(np.empty((n, steps)) for _ in dataclasses.fields(_Columns)))
    Y1_rows, Y1_dot_rows, Y2_rows, Y2_dot_rows, force_rows = (recorded.Y1, recorded.Y1_dot, recorded.Y2,
                                                              recorded.Y2_dot, recorded.F)
    force = np.empty(n)
    t_column, w_column, w_rate_column = np.empty(steps), np.empty(steps), np.empty(steps)
    running = np.ones(n, dtype=bool)  # False once a copy diverged (it is then run alone)
    ctrl.reset()
    started = time.perf_counter()
    batch.reset()
    law = compiled_loop.law_of(ctrl) if compiled else None
    if getattr(ctrl, "coupled", None) is not None and (law is None or law[0] not in (compiled_loop.NN_COUPLED,
                                                                                     compiled_loop.RL)):
        law = _per_copy_law(config, plants, controller, law)  # not vectorised, designed on each copy's own plant
    loop_arguments = (force_limit, steps, n_sub_steps, force, running, t_column, w_column, w_rate_column,
                      force_rows, Y1_rows, Y1_dot_rows, Y2_rows, Y2_dot_rows)
    if law is not None:  # the whole loop in one compiled call (sim.batch.compiled_loop)
        memory = compiled_loop.memory_for(law, n)
        rows = compiled_loop.run_heave(batch, law, ctrl.force_limit_n, force_limit, DIVERGED_FORCE_N,
                                       DIVERGED_LIMIT, *loop_arguments[1:], memory)
        if law[0] == compiled_loop.NN:  # the networks as the Python loop leaves them in the controller
            nn_law.hand_back(ctrl, law[1], memory)
        elif law[0] == compiled_loop.NN_COUPLED:  # nn_coupled's one station: a network per copy, learnt
            learnt = nn_coupled_law.hand_back(ctrl, law[1], memory)
            if networks is not None:
                networks.extend(learnt)
    else:
        rows = _python_loop(batch, ctrl, *loop_arguments)
    t_column, w_column, w_rate_column = t_column[:rows], w_column[:rows], w_rate_column[:rows]
    columns = _Columns(*(getattr(recorded, f.name)[:, :rows] for f in dataclasses.fields(_Columns)))
    values = []
    # A few copies at a time: whole-chunk temporaries (10 MB each at 256 x 5,000) are fresh memory
    # every time, and their page faults cost more than the arithmetic.
    with np.errstate(over="ignore", invalid="ignore"):  # a frozen or diverged copy's rows are not used
        for lo in range(0, n, _POST_BLOCK):
            block = slice(lo, min(lo + _POST_BLOCK, n))
            rows_of = [getattr(columns, f.name)[block] for f in dataclasses.fields(_Columns)]
            rows_of[-1][:] = batch.body_acceleration(*rows_of[4:5], *rows_of[:4], copies=block)  # Y1'' at each row
            values += batch_metrics.compute_rows(
                t_column, w_column, w_rate_column, *rows_of, env.task.road.height_m,
                [p.k2 for p in plants[block]], [p.c2 for p in plants[block]],
                [metrics_module.static_tyre_load_n(p) for p in plants[block]])
        finite = np.isfinite(np.concatenate([t_column, w_column, w_rate_column])).all() & np.logical_and.reduce(
            [np.isfinite(getattr(columns, f.name)).all(axis=1) for f in dataclasses.fields(_Columns)])
    wall_each = (time.perf_counter() - started) / n
    results = []
    # The columns every copy shares, one read-only copy for all (three copies per copy cost 15-45 ms a
    # 250-copy chunk, most of its results' time); each copy's own columns are its rows of the table.
    shared = [column.copy() for column in (t_column, w_column, w_rate_column)]
    for column in shared:
        column.flags.writeable = False
    for i in range(n):
        result = None
        if running[i] and finite[i] and metrics_module.all_finite(values[i]):
            trace = Trace(*shared, *(getattr(columns, f.name)[i] for f in dataclasses.fields(_Columns)))
            result = EpisodeResult(controller, road, trace, metrics=values[i], wall_time_s=wall_each)
        results.append(result)
    return results, BATCHED if law is None else COMPILED, wall_each


def _per_copy_law(config: Config, plants: Sequence, controller: str, law):
    """The compiled law of a whole-vehicle controller built for each copy's plant, as each run alone
    builds it (``full_lqr``'s design model is the plant; ``linear_law.per_copy``).

    Raises:
        Fallback: its law is not compiled (the Python batched loop does not take it).
    """
    from sim.batch import linear_law

    laws = [law] if law is None else [compiled_loop.law_of(build_controller(
        config.replace(plant=PlantConfig(**dataclasses.asdict(plant))), controller)) for plant in plants]
    if any(each is None or each[0] != compiled_loop.LINEAR for each in laws):
        raise Fallback(f"{controller}: a whole-vehicle controller runs batched only in the compiled loop "
                       "as a linear state-space law")
    return compiled_loop.LINEAR, linear_law.per_copy([gains for _, gains in laws])


def _python_loop(batch: BatchedBuses, ctrl, force_limit, steps: int, n_sub_steps: int, force, running,
                 t_column, w_column, w_rate_column, force_rows, Y1_rows, Y1_dot_rows, Y2_rows, Y2_dot_rows) -> int:
    """The episode of a reset ``batch`` with any vectorised controller; fills the columns and rows
    and returns how many rows were run (fewer after a MuJoCo warning)."""
    model, data, qpos, qvel = batch.model, batch.data, batch.qpos, batch.qvel
    observation = _Observation(batch)
    rows = steps
    all_running = True
    road_at, actuator_ctrl = batch.road.at, batch.ctrl
    force_adr, body_adr, wheel_adr = (np.arange(size)[where] for size, where in (
        (model.nu, batch.force_actuator), (model.nq, batch.body_dof), (model.nq, batch.wheel_dof)))
    limit = math.nan if force_limit is None else float(force_limit)
    with np.errstate(over="ignore", invalid="ignore"):  # a diverging copy is handled below
        for k in range(steps):
            try:
                force[:] = ctrl(observation)  # a scalar is broadcast to every copy
            except Exception as error:  # noqa: BLE001 - the runs alone give each copy's own failure
                raise Fallback(f"the controller failed on the batch: {error}") from error
            # Stop copies whose force diverged (NaN too), zero the stopped ones' forces, clip as the
            # single loop does (min(max(F, -limit), limit)), apply, and record column k.
            all_running = loop_kernels.apply_and_record(
                force, running, all_running, limit, DIVERGED_FORCE_N, actuator_ctrl, force_adr, k, qpos, qvel,
                body_adr, wheel_adr, force_rows, Y1_rows, Y1_dot_rows, Y2_rows, Y2_dot_rows)
            t = data.time
            t_column[k] = t
            w_column[k], w_rate_column[k] = road_at(t)
            for sub in range(n_sub_steps):
                batch.drive_road()
                mujoco.mj_step(model, data)
            batch._forward_done = False
            if batch.new_warnings():  # the model's, not one copy's: run every live copy alone
                running[:] = False
                rows = k + 1
                break
            if not (all_running and loop_kernels.bounded(qpos, qvel, DIVERGED_LIMIT)):
                all_running = loop_kernels.freeze_diverged(qpos, qvel, body_adr, wheel_adr, running, all_running,
                                                           DIVERGED_LIMIT)
            observation = _Observation(batch)
    return rows
