"""The batched episode of every vehicle compiled whole: control law, bookkeeping, road drive and MuJoCo.

The Python loops of ``sim.batch.heave_copies`` (the quarter bus) and ``sim.batch.body_copies`` (the
half and full bus) spend as long in numpy calls as in MuJoCo (about 110 us per control step on
256 quarter buses around 380 us of ``mj_step``; about 200 us on 28 full buses around 290 us).
For the laws of ``sim.batch.compiled_laws`` (passive, the PID family, the sky/ground dampers, the
linear state-space laws, the nn, nn_coupled) the whole episode runs here in one numba call, which calls MuJoCo's C
functions (``sim.batch.mujoco_calls``) with the bindings' own model and data pointers.

One road table (``road_tables``: each distinct road's station heights and rates at the times the
steps reach, t += h from the reset, checked against ``data.time`` at the end), one road-plate
drive (``drive_plates``: ``StationLayout.drive_road``'s and ``drive_road_plates``' operations, in
their order) and one law call serve every vehicle; what differs is the step around them, each
that vehicle's Python loop compiled, the same IEEE operations in the same order (bit for bit;
the linear law to rounding, ``sim.batch.linear_law``):

- ``run_heave``, the quarter bus (one station in heave, sensors off): the observation read from
  the state, the force checked for divergence, applied and recorded (``loop_kernels``), then per
  physics step the drive and ``mj_step``; a copy that diverges is frozen at rest, a MuJoCo warning
  stops the loop (``sim.batch.batched`` runs those copies alone). A law that reads the
  accelerometers gets them as the Python loop does (plates at the step's time, then
  ``mj_forward``: MuJoCo's accelerometer on a slide joint is qacc + g, so (qacc + g) - g is its
  reading less gravity, bit for bit); with RK4 the period's first ``mj_step`` then runs as its
  parts (checks, ``mj_forwardSkip`` of the acceleration stage with the new force,
  ``mj_RungeKutta``), the forward pass's position and velocity stages kept.
- ``run_body``, the half and full bus (the lean loop's step, ``sim.suite.fast_episode``): every
  corner's observation gathered (``StationLayout.corner_observations_of``; for a whole-vehicle law,
  ``sim.batch.vehicle_law``, the body's too, as ``StationLayout.observations_of``), the forces bounded,
  the acceleration stage, the trace's sources recorded, the checks, ``mj_RungeKutta``, the other
  physics steps, the drive and ``mj_forward`` for the next observation; a non-finite force or a
  warning returns its code, and the chunk runs alone (``sim.batch.batched``).

A MuJoCo *error* (not a warning) inside a compiled call would have no Python frame to raise into;
these models raise none (no contacts, no constraint solver between copies, a fixed-size stack).
Tests compare each loop with its Python loop column by column and metric by metric.
"""

from __future__ import annotations

import mujoco
import numpy as np

from controllers.numba_cache import cached_njit
from sim.batch import full_mpc_law, loop_kernels, rl_law, vehicle_law
# The laws by this module's name too: sim.batch.warp_* and the sweep's plan read them here.
from sim.batch.compiled_laws import (DAMPERS, FULL_MPC, LINEAR, NN, NN_COUPLED, PASSIVE, PID, RL, RL_COUPLED,  # noqa: F401
                                     SEMI_ACTIVE, VEHICLE,
                                     for_law, law, law_and_reason, law_for, law_of, law_with_body, law_with_body_for,
                                     memory_for, needs_accelerations)
from sim.batch.eligibility import Fallback
from sim.batch.mujoco_calls import (CHECK_ACC, CHECK_POS, CHECK_VEL, FORWARD, FORWARD_SKIP, RUNGE_KUTTA, STEP,
                                     VELOCITY_STAGE, call_model_data, call_model_data_int, call_model_data_int_int)
from sim.batch.mujoco_calls import FUNCTIONS, mj_step_address, mujoco_function, mujoco_functions  # noqa: F401 - public here too
from sim.batch.source_columns import source

# What ``run_body`` returns: the episode ran, or the Python loop's Fallback (a non-finite force, a warning).
DONE, NON_FINITE_FORCE, WARNING = 0, 1, 2
# The observations a bus law reads (rows of sim.suite.layout.OBSERVATIONS): deflection, its rate and the
# two velocities; a law that reads the accelerometers (``needs_accelerations``) all six.
_OBSERVED = np.array([0, 1, 3, 5])
_ALL_OBSERVED = np.arange(6)
_NONE = np.zeros(0, dtype=np.int64)  # no body observation (a station law)


def step_times(time_s: float, h: float, steps: int) -> np.ndarray:
    """``data.time`` at the start of each of ``steps`` physics steps from ``time_s``, then after the
    last: t += h, as ``mj_step`` advances it."""
    times = np.empty(steps + 1)
    t = time_s
    for j in range(steps + 1):
        times[j] = t
        t = t + h
    return times


def road_tables(roads, time_s: float, h: float, physics_steps: int):
    """Times (``physics_steps`` + 1, t += h from ``time_s``) and, at each, every road's station heights,
    rates and heights at t + h, shape (times, roads, stations): what ``drive_plates`` reads. ``roads``:
    one sequence of station roads (each with ``at``) per distinct road. The height at t + h of one time
    is the height at the next, the same float, so each station's road is evaluated once a time."""
    times = step_times(time_s, h, physics_steps)
    instants = times.tolist()
    shape = (physics_steps + 1, len(roads), len(roads[0]))
    heights, rates, ahead = np.empty(shape), np.empty(shape), np.empty(shape)
    for g, stations in enumerate(roads):
        for station, station_road in enumerate(stations):
            heights[:, g, station], rates[:, g, station] = station_road.at_times(times)  # at's floats
            ahead[-1, g, station] = station_road.at(instants[-1] + h)[0]
        ahead[:-1, g] = heights[1:, g]
    return times, heights, rates, ahead


def road_table(road, time_s: float, h: float, sub_steps: int):
    """One road's drive for each of ``sub_steps`` physics steps from ``time_s``, as
    ``sim.suite.physics.drive_road_plates`` computes it: times (one more, ``step_times``), W, W' and
    the drive's constant acceleration 2 (W(t + h) - W - W' h) / h^2 at each step's start (the
    operations of ``drive_plates``, element by element)."""
    times, heights, rates, ahead = road_tables([[road]], time_s, h, sub_steps)
    height, rate, next_height = heights[:-1, 0, 0], rates[:-1, 0, 0], ahead[:-1, 0, 0]
    return times, height, rate, 2.0 * (next_height - height - rate * h) / (h * h)


@cached_njit
def drive_plates(j, heights, rates, ahead, group, road_dof, wheel_dof, actuator, length, k, c, mass, stations, h,
                qpos, qvel, ctrl):  # pragma: no cover - compiled
    """Every copy's road plates at the table's time j: copy i's road is ``group[i]``, its station s's
    plate entry i * stations + s of the address and tyre arrays (``StationLayout.drive_road``)."""
    hh = h * h
    for i in range(group.shape[0]):
        g = group[i]
        for station in range(stations):
            f = i * stations + station
            w, w_dot, w_next = heights[j, g, station], rates[j, g, station], ahead[j, g, station]
            qpos[road_dof[f]] = w
            qvel[road_dof[f]] = w_dot
            tyre_force = -k[f] * ((qpos[wheel_dof[f]] - w) - length[f]) - c[f] * (qvel[wheel_dof[f]] - w_dot)
            ctrl[actuator[f]] = 2.0 * (w_next - w - w_dot * h) / hh + tyre_force / mass[f]


@cached_njit
def _heave_episode(mj, model_ptr, data_ptr, code, gains, memory, controller_limit, force_limit, diverged_force,
                   diverged_limit, steps, sub_steps, h, heights, rates, ahead, group, plates, tyre, mass, qpos, qvel,
                   qacc, gravity, accelerations, split, ctrl, warning_counts, warnings_before, addresses, force,
                   running, force_rows, Y1_rows, Y1_dot_rows, Y2_rows, Y2_dot_rows):  # pragma: no cover - compiled
    """The loop of ``sim.batch.heave_copies._python_loop``; returns (rows run, whether every copy runs).
    ``mj``: the addresses of ``FUNCTIONS``. ``accelerations``: the law reads the accelerometers (a
    forward pass per control step); ``split``: then the period's first ``mj_step`` (RK4) is run as its
    parts, the forward pass's position and velocity stages kept (module text)."""
    body_adr, wheel_adr, force_adr = addresses[0], addresses[1], addresses[2]
    road_dof, road_actuator = plates[0], plates[1]
    n = force.shape[0]
    j = 0  # physics steps done
    all_running = True
    observed = np.zeros((6, n))  # as sim.batch.heave_copies.BatchedBuses.observe reads them
    for k in range(steps):
        if accelerations:  # BatchedBuses.observe: the plates at this step's time, then mj_forward
            drive_plates(j, heights, rates, ahead, group, road_dof, wheel_adr, road_actuator, tyre[0], tyre[1],
                        tyre[2], mass, 1, h, qpos, qvel, ctrl)
            call_model_data(mj[FORWARD], model_ptr, data_ptr)
        for i in range(n):
            b, w = body_adr[i], wheel_adr[i]
            observed[0, i] = qpos[b] - qpos[w]
            observed[1, i] = qvel[b] - qvel[w]
            observed[3, i] = qvel[b]
            observed[5, i] = qvel[w]
            if accelerations:  # the accelerometer's reading, qacc + g, less gravity (module text)
                observed[2, i] = (qacc[b] + gravity) - gravity
                observed[4, i] = (qacc[w] + gravity) - gravity
        law(code, gains, memory, controller_limit, observed, force)
        all_running = loop_kernels.apply_and_record(
            force, running, all_running, force_limit, diverged_force, ctrl, force_adr, k, qpos, qvel,
            body_adr, wheel_adr, force_rows, Y1_rows, Y1_dot_rows, Y2_rows, Y2_dot_rows)
        for sub in range(sub_steps):  # sim.suite.physics.drive_road_plates, then mj_step
            drive_plates(j, heights, rates, ahead, group, road_dof, wheel_adr, road_actuator, tyre[0], tyre[1],
                        tyre[2], mass, 1, h, qpos, qvel, ctrl)
            if split and sub == 0:  # mj_step's own calls, its forward pass from the acceleration stage
                call_model_data(mj[CHECK_POS], model_ptr, data_ptr)
                call_model_data(mj[CHECK_VEL], model_ptr, data_ptr)
                call_model_data_int_int(mj[FORWARD_SKIP], model_ptr, data_ptr, VELOCITY_STAGE, 1)
                call_model_data(mj[CHECK_ACC], model_ptr, data_ptr)
                call_model_data_int(mj[RUNGE_KUTTA], model_ptr, data_ptr, 4)
            else:
                call_model_data(mj[STEP], model_ptr, data_ptr)
            j += 1
        if warning_counts.sum() > warnings_before:  # the model's: every live copy is run alone
            for i in range(n):
                running[i] = False
            return k + 1, False
        if not (all_running and loop_kernels.bounded(qpos, qvel, diverged_limit)):
            all_running = loop_kernels.freeze_diverged(qpos, qvel, body_adr, wheel_adr, running, all_running,
                                                       diverged_limit)
    return steps, all_running


def run_heave(batch, controller_law: tuple[int, np.ndarray], controller_limit, force_limit, diverged_force: float,
              diverged_limit: float, steps: int, sub_steps: int, force: np.ndarray, running: np.ndarray,
              t_column: np.ndarray, w_column: np.ndarray, w_rate_column: np.ndarray, force_rows, Y1_rows,
              Y1_dot_rows, Y2_rows, Y2_dot_rows, memory: np.ndarray | None = None) -> int:
    """Runs the episode of ``batch`` (a reset ``sim.batch.heave_copies.BatchedBuses``) with ``controller_law``
    (``law_of``), filling the columns and rows as its Python loop does; returns the number of rows run.
    ``memory``: the law's state (``memory_for``, which the law then leaves as it ends), or None for a fresh one.

    Raises:
        Fallback: ``data.time`` did not advance as the road table assumed (the rows are then
            not the Python loop's; nothing here has happened if MuJoCo keeps its t += h).
    """
    model, data = batch.model, batch.data
    h = model.opt.timestep
    physics_steps = steps * sub_steps
    times, heights, rates, ahead = road_tables([[batch.road]], data.time, h, physics_steps)
    code, gains = controller_law
    n = batch.n
    addresses = np.stack([np.arange(size)[where] for size, where in (
        (model.nq, batch.body_dof), (model.nq, batch.wheel_dof), (model.nu, batch.force_actuator))]).astype(np.int64)
    plates = np.stack([np.arange(size)[where] for size, where in (
        (model.nq, batch.road_dof), (model.nu, batch.road_actuator))]).astype(np.int64)
    assert addresses.shape == (3, n) and plates.shape == (2, n)
    tyre = np.stack([batch.tyre_spring_length, batch.tyre_stiffness, batch.tyre_damping])
    accelerations = needs_accelerations(controller_law)
    split = accelerations and model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    rows, _ = for_law(_heave_episode, code)(  # the kernel with the law's family alone compiled in
        mujoco_functions(), model._address, data._address, code, gains,  # noqa: SLF001
        memory_for(controller_law, n) if memory is None else memory,
        np.nan if controller_limit is None else float(controller_limit),
        np.nan if force_limit is None else float(force_limit), diverged_force, diverged_limit, steps, sub_steps, h,
        heights, rates, ahead, np.zeros(n, dtype=np.int64), plates, tyre, np.full(n, float(batch.road_mass)),
        batch.qpos, batch.qvel, data.qacc, float(batch.gravity), accelerations, split, batch.ctrl,
        data.warning.number, batch.warnings_before, addresses, force, running,
        force_rows, Y1_rows, Y1_dot_rows, Y2_rows, Y2_dot_rows)
    if rows == steps and data.time != times[-1]:
        raise Fallback(f"data.time {data.time!r} after {physics_steps} steps, the road table has {times[-1]!r}")
    t_column[:rows] = times[:rows * sub_steps:sub_steps]
    w_column[:rows] = heights[:rows * sub_steps:sub_steps, 0, 0]
    w_rate_column[:rows] = rates[:rows * sub_steps:sub_steps, 0, 0]
    return rows


@cached_njit
def _observe(observed, kinds, corners, q, s, qpos, qvel, qacc, sensordata, a, b, x, c, y):  # pragma: no cover
    """``BodyCopies._corner_observation``'s a - x b + y c for the observations ``kinds``
    (into their rows of ``observed``)."""
    n = x.shape[0]
    for kind in kinds:
        for i in range(n):
            for corner in range(corners):
                e = kind * corners + corner
                value = (source(i, a[e], q, s, qpos, qvel, qacc, sensordata)
                         - x[i, e] * source(i, b[e], q, s, qpos, qvel, qacc, sensordata))
                observed[kind, i * corners + corner] = value + y[i, e] * source(i, c[e], q, s, qpos, qvel, qacc,
                                                                                 sensordata)


@cached_njit
def _observe_body(body, rows, first, q, s, qpos, qvel, qacc, sensordata, a, b, x, c, y):  # pragma: no cover
    """The body observations ``rows`` (entries first + row of the gather, as ``_observe``'s) of every copy."""
    for row in rows:
        e = first + row
        for i in range(x.shape[0]):
            value = (source(i, a[e], q, s, qpos, qvel, qacc, sensordata)
                     - x[i, e] * source(i, b[e], q, s, qpos, qvel, qacc, sensordata))
            body[row, i] = value + y[i, e] * source(i, c[e], q, s, qpos, qvel, qacc, sensordata)


@cached_njit
def _body_episode(mj, model_ptr, data_ptr, code, gains, memory, controller_limit, force_limit, steps, sub_steps, h,
                  times, heights, rates, ahead, group, road_dof, wheel_dof, actuator, length, k, c, mass,
                  force_actuator, qpos, qvel, qacc, sensordata, ctrl, warning_counts, warnings_before, q, s,
                  a, b, x, cc, y, sources, kinds, corners, body, body_rows):  # pragma: no cover - compiled
    """The loop of ``BodyCopies._python_loop``; returns (DONE, steps) or (why, step) for a Fallback.
    Each step's trace sources (qpos, qvel, qacc, forces, time) of copy i go to sources[r, i] with r = min(step,
    last row): the step's own row when recording (a row per step), else the last row (fewer rows than steps,
    overwritten each step): written
    in step order, where the trace's own layout (a column per line) measured 1.7 times slower. The
    gather (a, b, x, cc, y) is the station observations', then the body's (``body_rows`` of them are
    read into ``body``, for a ``VEHICLE`` law)."""
    n = sources.shape[1]
    total = n * corners
    observed = np.zeros((6, total))
    forces = np.empty(total)
    j = 0  # physics steps done
    for step in range(steps):
        _observe(observed, kinds, corners, q, s, qpos, qvel, qacc, sensordata, a, b, x, cc, y)
        _observe_body(body, body_rows, 6 * corners, q, s, qpos, qvel, qacc, sensordata, a, b, x, cc, y)
        law_with_body(code, gains, memory, controller_limit, observed, body, forces)
        for f in range(total):
            if not np.isfinite(forces[f]):
                return NON_FINITE_FORCE, step
        for f in range(total):
            value = loop_kernels.clip(forces[f], force_limit)  # np.clip(forces, -limit, limit): finite
            forces[f] = value
            ctrl[force_actuator[f]] = value
        call_model_data_int_int(mj[FORWARD_SKIP], model_ptr, data_ptr, VELOCITY_STAGE, 1)  # sensors skipped
        r = min(step, sources.shape[0] - 1)  # fewer rows than steps (one episode not recorded): the last step's
        for i in range(n):
            for col in range(q):
                sources[r, i, col] = qpos[i * q + col]
                sources[r, i, q + col] = qvel[i * q + col]
                sources[r, i, 2 * q + col] = qacc[i * q + col]
            for corner in range(corners):
                sources[r, i, 3 * q + corner] = forces[i * corners + corner]
            sources[r, i, 3 * q + corners] = times[j]
        call_model_data(mj[CHECK_POS], model_ptr, data_ptr)
        call_model_data(mj[CHECK_VEL], model_ptr, data_ptr)
        call_model_data(mj[CHECK_ACC], model_ptr, data_ptr)
        if warning_counts.sum() != warnings_before:
            return WARNING, step
        call_model_data_int(mj[RUNGE_KUTTA], model_ptr, data_ptr, 4)
        j += 1
        for _ in range(1, sub_steps):
            drive_plates(j, heights, rates, ahead, group, road_dof, wheel_dof, actuator, length, k, c, mass,
                        corners, h, qpos, qvel, ctrl)
            call_model_data(mj[STEP], model_ptr, data_ptr)
            j += 1
        drive_plates(j, heights, rates, ahead, group, road_dof, wheel_dof, actuator, length, k, c, mass, corners, h,
                    qpos, qvel, ctrl)
        call_model_data(mj[FORWARD], model_ptr, data_ptr)
        if warning_counts.sum() != warnings_before:
            return WARNING, step
    return DONE, steps


def run_body(episodes, controller_law, controller_limit, mj: np.ndarray, force_actuator: np.ndarray,
             sources: np.ndarray, warnings_before: int, memory: np.ndarray | None = None) -> int:
    """Runs the loop of ``episodes`` (a ``sim.batch.body_copies.BodyCopies`` reset and forwarded,
    its plates and gather set) with ``controller_law`` (``law_of``), filling ``sources`` (steps, copies,
    ``trace_source_width``: the last two columns 0 and 1 already; fewer rows than steps: the last row takes
    every later step's, as one episode that does not record asks); returns DONE, NON_FINITE_FORCE or WARNING.
    ``memory``: as ``run_heave``'s.

    Raises:
        Fallback: ``data.time`` did not advance as the road table assumed.
    """
    model, data = episodes.model, episodes.data
    h = model.opt.timestep
    physics_steps = episodes.steps * episodes.n_sub_steps
    times, heights, rates, ahead = road_tables([road.roads for road in episodes.roads_by_group], data.time, h,
                                               physics_steps)
    road_dof, wheel_dof, actuator, length, k, c, mass = episodes.plate_arrays
    a, b, x, cc, y = episodes.observation_gather
    code, gains = controller_law
    corners = len(episodes.layouts[0].corners)
    body_names = len(a) - 6 * corners
    if code == VEHICLE:
        kinds, body_rows = vehicle_law.used_inputs(gains, corners, body_names)
    elif code == RL_COUPLED:
        kinds, body_rows = rl_law.used_inputs(gains, corners)
    elif code == FULL_MPC:  # every station observation; the body's rates (and phi) the design reads
        kinds, body_rows = _ALL_OBSERVED, full_mpc_law.body_rows(gains, False)
    else:
        kinds, body_rows = _ALL_OBSERVED if needs_accelerations(controller_law) else _OBSERVED, _NONE
    status, _ = for_law(_body_episode, code)(  # the kernel with the law's family alone compiled in
        mj, model._address, data._address, code, gains,  # noqa: SLF001
        memory_for(controller_law, episodes.n_copies, corners) if memory is None else memory,
        np.nan if controller_limit is None else float(controller_limit),
        np.nan if episodes.force_limit is None else float(episodes.force_limit), episodes.steps,
        episodes.n_sub_steps, h, times, heights, rates, ahead, episodes.road_of_copy.astype(np.int64),
        *(np.ascontiguousarray(v, dtype=np.int64) for v in (road_dof, wheel_dof, actuator)),
        *(np.ascontiguousarray(v, dtype=float) for v in (length, k, c, mass)),
        force_actuator.astype(np.int64), data.qpos, data.qvel, data.qacc, data.sensordata, data.ctrl,
        data.warning.number, warnings_before, episodes.nq, episodes.ns,
        *(np.ascontiguousarray(v) for v in (a.astype(np.int64), b.astype(np.int64), x, cc.astype(np.int64), y)),
        sources, kinds, corners, np.zeros((body_names, episodes.n_copies)), body_rows)
    if status == DONE and data.time != times[-1]:
        raise Fallback(f"data.time {data.time!r} after {physics_steps} steps, the road table has {times[-1]!r}")
    return status


_TABLE_BLOCK = 64  # rows of one copy's sources (64 x 40 floats, 20 kB) per pass of _evaluate_tables


@cached_njit
def _evaluate_tables(sources, a, b, x, c, y):  # pragma: no cover - compiled
    """``StationLayout.trace_rows`` of every copy: out[e, i, r] = sources[r, i, a[e]] - x[i, e] sources[r, i, b[e]]
    + y[i, e] sources[r, i, c[e]], element by element the same operations."""
    rows, n, entries = sources.shape[0], sources.shape[1], a.shape[0]
    out = np.empty((entries, n, rows))
    for i in range(n):  # in blocks of rows whose sources stay in cache: each entry's writes run contiguous
        for first in range(0, rows, _TABLE_BLOCK):  # (0.035 s, not 0.060, for 28 full buses x 5,000 rows)
            last = min(first + _TABLE_BLOCK, rows)
            for e in range(entries):
                ae, be, ce, xe, ye = a[e], b[e], c[e], x[i, e], y[i, e]
                for r in range(first, last):
                    out[e, i, r] = (sources[r, i, ae] - xe * sources[r, i, be]) + ye * sources[r, i, ce]
    return out


def trace_tables(layouts, sources: np.ndarray) -> np.ndarray:
    """Every copy's ``layout.trace_rows(sources[:, i])`` at once, as one array (columns, copies, rows):
    copy i's trace table is ``out[:, i, :].T``, and one column of every copy ``out[k]``, contiguous
    (what ``sim.batch.metrics.bus_rows`` reads). A test holds it to ``trace_rows``.

    Raises:
        Fallback: the copies' gathers differ in more than their lever arms.
    """
    gathers = [layout._row_gather for layout in layouts]  # noqa: SLF001
    a, b, _, c, _ = gathers[0]
    if any(not (np.array_equal(g[0], a) and np.array_equal(g[1], b) and np.array_equal(g[3], c)) for g in gathers):
        raise Fallback("the copies' trace addresses differ")
    x, y = np.stack([g[2] for g in gathers]), np.stack([g[4] for g in gathers])
    return _evaluate_tables(sources, a.astype(np.int64), b.astype(np.int64), x, c.astype(np.int64), y)
