"""The batched bus episode (``sim.batch.bus_batched``) compiled whole, for the laws of ``sim.batch.compiled_loop``.

Per control step ``BatchedBusEpisodes.run_batched`` gathers every corner's
sensors, calls the controller on all N x corners, bounds and applies the forces,
runs the acceleration stage, records the trace's sources, checks, integrates
(``mj_RungeKutta``), drives the road plates and runs ``mj_forward`` for the next
observation: around 290 us of MuJoCo for 28 full buses, and about 200 us of
numpy calls. Here that loop runs in one numba call that calls MuJoCo's C
functions (``compiled_loop.mujoco_function``) in the same order. The same IEEE
operations in the same order as the numpy code give the same bits (tests compare
the two loops); the road is read from a table of each distinct road's values at
the times the steps reach (t += h), checked against ``data.time`` at the end.
"""

from __future__ import annotations

import mujoco
import numpy as np

from controllers.numba_cache import cached_njit
from sim.batch import compiled_loop, loop_kernels
from sim.batch.compiled_loop import call_model_data, call_model_data_int, call_model_data_int_int
from sim.batch.eligibility import Fallback

# What the kernel returns: the episode ran, or the Python loop's Fallback (a non-finite force, a warning).
DONE, NON_FINITE_FORCE, WARNING = 0, 1, 2
_FUNCTIONS = ("mj_forwardSkip", "mj_checkPos", "mj_checkVel", "mj_checkAcc", "mj_RungeKutta", "mj_step", "mj_forward")
# The observations a law reads (rows of sim.suite.layout.OBSERVATIONS): deflection, its rate and the two
# velocities; a law that reads the accelerometers (``compiled_loop.needs_accelerations``) all six.
_OBSERVED = np.array([0, 1, 3, 5])
_ALL_OBSERVED = np.arange(6)


def functions() -> np.ndarray | None:
    """The addresses of ``_FUNCTIONS``, or None when the compiled loop cannot call MuJoCo."""
    addresses = [compiled_loop.mujoco_function(name) for name in _FUNCTIONS]
    return None if None in addresses else np.array(addresses, dtype=np.int64)


def road_tables(roads, time_s: float, h: float, physics_steps: int):
    """Times (``physics_steps`` + 1, t += h from ``time_s``) and, at each, every road's corner heights,
    rates and heights at t + h, shape (times, roads, corners): what ``_drive_road`` evaluates
    (``road.values``: each corner's ``at``). The height at t + h of one time is the height at the
    next, the same float, so each corner's road is evaluated once a time."""
    times = compiled_loop.step_times(time_s, h, physics_steps)
    instants = times.tolist()
    shape = (physics_steps + 1, len(roads), len(roads[0].roads))
    heights, rates, ahead = np.empty(shape), np.empty(shape), np.empty(shape)
    for g, road in enumerate(roads):
        for corner, corner_road in enumerate(road.roads):
            at = corner_road.at
            values = np.array([at(t) for t in instants], dtype=float)
            heights[:, g, corner], rates[:, g, corner] = values[:, 0], values[:, 1]
        ahead[:-1, g] = heights[1:, g]
        ahead[-1, g] = road.values(instants[-1] + h)[0]
    return times, heights, rates, ahead


@cached_njit
def _source(i, column, q, s, qpos, qvel, qacc, sensordata):  # pragma: no cover - compiled
    """Column ``column`` of copy i's (qpos, qvel, qacc, sensordata, 0, 1) row."""
    if column < q:
        return qpos[i * q + column]
    if column < 2 * q:
        return qvel[i * q + column - q]
    if column < 3 * q:
        return qacc[i * q + column - 2 * q]
    if column < 3 * q + s:
        return sensordata[i * s + column - 3 * q]
    return 0.0 if column == 3 * q + s else 1.0


@cached_njit
def _observe(observed, kinds, corners, q, s, qpos, qvel, qacc, sensordata, a, b, x, c, y):  # pragma: no cover
    """``BatchedBusEpisodes._corner_observation``'s a - x b + y c for the observations ``kinds``
    (into their rows of ``observed``)."""
    n = x.shape[0]
    for kind in kinds:
        for i in range(n):
            for corner in range(corners):
                e = kind * corners + corner
                value = (_source(i, a[e], q, s, qpos, qvel, qacc, sensordata)
                         - x[i, e] * _source(i, b[e], q, s, qpos, qvel, qacc, sensordata))
                observed[kind, i * corners + corner] = value + y[i, e] * _source(i, c[e], q, s, qpos, qvel, qacc,
                                                                                 sensordata)


@cached_njit
def _drive_road(j, heights, rates, ahead, group, road_dof, wheel_dof, actuator, length, k, c, mass, corners, h,
                qpos, qvel, ctrl):  # pragma: no cover - compiled
    """``BatchedBusEpisodes._drive_road`` at the table's time j."""
    hh = h * h
    for i in range(group.shape[0]):
        g = group[i]
        for corner in range(corners):
            f = i * corners + corner
            w, w_dot, w_next = heights[j, g, corner], rates[j, g, corner], ahead[j, g, corner]
            qpos[road_dof[f]] = w
            qvel[road_dof[f]] = w_dot
            tyre_force = -k[f] * ((qpos[wheel_dof[f]] - w) - length[f]) - c[f] * (qvel[wheel_dof[f]] - w_dot)
            ctrl[actuator[f]] = 2.0 * (w_next - w - w_dot * h) / hh + tyre_force / mass[f]


@cached_njit
def _episode(mj, model_ptr, data_ptr, code, gains, memory, controller_limit, force_limit, steps, sub_steps, h,
             times, heights, rates, ahead, group, road_dof, wheel_dof, actuator, length, k, c, mass,
             force_actuator, qpos, qvel, qacc, sensordata, ctrl, warning_counts, warnings_before, q, s,
             a, b, x, cc, y, sources, skip_stage, kinds):  # pragma: no cover - compiled
    """The loop of ``BatchedBusEpisodes.run_batched``; returns (DONE, steps) or (why, step) for a Fallback.
    Each step's trace sources (qpos, qvel, qacc, forces, time) of copy i go to sources[step, i]: written
    in step order, where the trace's own layout (a column per line) measured 1.7 times slower."""
    n = sources.shape[1]
    corners = x.shape[1] // 6
    total = n * corners
    observed = np.zeros((6, total))
    forces = np.empty(total)
    j = 0  # physics steps done
    for step in range(steps):
        _observe(observed, kinds, corners, q, s, qpos, qvel, qacc, sensordata, a, b, x, cc, y)
        compiled_loop.law(code, gains, memory, controller_limit, observed, forces)
        for f in range(total):
            if not np.isfinite(forces[f]):
                return NON_FINITE_FORCE, step
        for f in range(total):
            value = loop_kernels.clip(forces[f], force_limit)  # np.clip(forces, -limit, limit): finite
            forces[f] = value
            ctrl[force_actuator[f]] = value
        call_model_data_int_int(mj[0], model_ptr, data_ptr, skip_stage, 1)  # mj_forwardSkip, sensors skipped
        for i in range(n):
            for col in range(q):
                sources[step, i, col] = qpos[i * q + col]
                sources[step, i, q + col] = qvel[i * q + col]
                sources[step, i, 2 * q + col] = qacc[i * q + col]
            for corner in range(corners):
                sources[step, i, 3 * q + corner] = forces[i * corners + corner]
            sources[step, i, 3 * q + corners] = times[j]
        call_model_data(mj[1], model_ptr, data_ptr)
        call_model_data(mj[2], model_ptr, data_ptr)
        call_model_data(mj[3], model_ptr, data_ptr)
        if warning_counts.sum() != warnings_before:
            return WARNING, step
        call_model_data_int(mj[4], model_ptr, data_ptr, 4)
        j += 1
        for _ in range(1, sub_steps):
            _drive_road(j, heights, rates, ahead, group, road_dof, wheel_dof, actuator, length, k, c, mass,
                        corners, h, qpos, qvel, ctrl)
            call_model_data(mj[5], model_ptr, data_ptr)
            j += 1
        _drive_road(j, heights, rates, ahead, group, road_dof, wheel_dof, actuator, length, k, c, mass, corners, h,
                    qpos, qvel, ctrl)
        call_model_data(mj[6], model_ptr, data_ptr)
        if warning_counts.sum() != warnings_before:
            return WARNING, step
    return DONE, steps


@cached_njit
def _evaluate_tables(sources, a, b, x, c, y):  # pragma: no cover - compiled
    """``StationLayout.trace_rows`` of every copy: out[e, i, r] = sources[r, i, a[e]] - x[i, e] sources[r, i, b[e]]
    + y[i, e] sources[r, i, c[e]], element by element the same operations."""
    rows, n, entries = sources.shape[0], sources.shape[1], a.shape[0]
    out = np.empty((entries, n, rows))
    for i in range(n):  # this order reads each source row once and keeps the written lines in cache
        for r in range(rows):
            for e in range(entries):
                out[e, i, r] = (sources[r, i, a[e]] - x[i, e] * sources[r, i, b[e]]) + y[i, e] * sources[r, i, c[e]]
    return out


def trace_tables(layouts, sources: np.ndarray) -> np.ndarray:
    """Every copy's ``layout.trace_rows(sources[:, i])`` at once, as one array (columns, copies, rows):
    copy i's trace table is ``out[:, i, :].T``, and one column of every copy ``out[k]``, contiguous
    (what ``sim.batch.metrics.bus_rows`` reads). A test holds it to ``trace_rows``.

    Raises:
        Fallback: the copies' gathers differ in more than their lever arms.
    """
    return _evaluate_tables(sources, *row_gather(layouts))


def row_gather(layouts):
    """The copies' trace gathers as the kernels take them: a, b, c shared (int64), x and y per copy.

    Raises:
        Fallback: the copies' gathers differ in more than their lever arms.
    """
    gathers = [layout._row_gather for layout in layouts]  # noqa: SLF001
    a, b, _, c, _ = gathers[0]
    if any(not (np.array_equal(g[0], a) and np.array_equal(g[1], b) and np.array_equal(g[3], c)) for g in gathers):
        raise Fallback("the copies' trace addresses differ")
    x, y = np.stack([g[2] for g in gathers]), np.stack([g[4] for g in gathers])
    return a.astype(np.int64), b.astype(np.int64), x, c.astype(np.int64), y


def run(episodes, controller_law, controller_limit, mj: np.ndarray, force_actuator: np.ndarray,
        sources: np.ndarray, warnings_before: int) -> int:
    """Runs the loop of ``episodes`` (a ``BatchedBusEpisodes`` reset and forwarded, its plates and
    gather set) with ``controller_law`` (``compiled_loop.law_of``), filling ``sources`` (steps,
    copies, ``trace_source_width``: the last two columns 0 and 1 already); returns DONE,
    NON_FINITE_FORCE or WARNING.

    Raises:
        Fallback: ``data.time`` did not advance as the road table assumed.
    """
    model, data = episodes.model, episodes.data
    h = model.opt.timestep
    physics_steps = episodes.steps * episodes.n_sub_steps
    times, heights, rates, ahead = road_tables(episodes._roads, data.time, h, physics_steps)  # noqa: SLF001
    road_dof, wheel_dof, actuator, length, k, c, mass = episodes._plate_arrays  # noqa: SLF001
    a, b, x, cc, y = episodes._gather  # noqa: SLF001
    code, gains = controller_law
    corners = len(episodes.layouts[0].corners)
    memory = compiled_loop.memory_for(controller_law, episodes.n_copies * corners)
    force_limit = np.nan if episodes.force_limit is None else float(episodes.force_limit)
    status, _ = _episode(
        mj, model._address, data._address, code, gains, memory,  # noqa: SLF001
        np.nan if controller_limit is None else float(controller_limit), force_limit, episodes.steps,
        episodes.n_sub_steps, h, times, heights, rates, ahead, episodes._road_of_copy.astype(np.int64),  # noqa: SLF001
        *(np.ascontiguousarray(v, dtype=np.int64) for v in (road_dof, wheel_dof, actuator)),
        *(np.ascontiguousarray(v, dtype=float) for v in (length, k, c, mass)),
        force_actuator.astype(np.int64), data.qpos, data.qvel, data.qacc, data.sensordata, data.ctrl,
        data.warning.number, warnings_before, episodes.nq, episodes.ns,
        *(np.ascontiguousarray(v) for v in (a.astype(np.int64), b.astype(np.int64), x, cc.astype(np.int64), y)),
        sources, int(mujoco.mjtStage.mjSTAGE_VEL),
        _ALL_OBSERVED if compiled_loop.needs_accelerations(controller_law) else _OBSERVED)
    if status == DONE and data.time != times[-1]:
        raise Fallback(f"data.time {data.time!r} after {physics_steps} steps, the road table has {times[-1]!r}")
    return status

