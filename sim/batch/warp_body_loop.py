"""The episode loop of ``--backend warp`` for the half and the full bus: a chunk of buses on one device.

``compiled_loop._body_episode``'s control step, on the device: per control step
``warp_kernels.corner_control`` (every corner's law, the divergence check, the clip), then the
first physics step as the C loop runs it, the road drive, ``mujoco_warp.forward`` (the
accelerations with the new forces, the C loop's ``mj_forwardSkip``), the trace's sources
(``warp_kernels.record_state``) and the RK4 integration; then the other physics steps, the drive
and ``mujoco_warp.step``. Nothing comes back to the host until the episode ends.

The trace is then the C loop's, from the float64 of the float32 sources: its table
(``compiled_loop.trace_tables``), the plates' W and W' from the float64 road table as the C
loop's plates hold them, and the figures through the C loop's metric code
(``body_copies.traces_and_figures``). A copy that diverged (a force past ``DIVERGED_FORCE_N``,
a state past ``DIVERGED_LIMIT``, a trace or figure not finite) is run again alone through the C
episode loop, whose result is the record.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from sim.batch import compiled_loop
from sim.batch.body_copies import traces_and_figures
from sim.batch.eligibility import ALONE, TAKEN
from sim.batch.loop_kernels import DIVERGED_FORCE_N, DIVERGED_LIMIT
from sim.batch.warp_backend import warp_law
from sim.batch.warp_body import WarpBodies
from sim.batch.warp_loop import WARP, run_steps
from sim.config import Config
from sim.suite.episode import BusEpisodeResult, attach_bus_metrics, build_bus_controller, build_controller

_BLOCK = 64  # copies whose float64 sources are built at once (steps x 64 x the source width)


def road_table(bodies: WarpBodies, h: float, physics_steps: int):
    """(times, heights, rates, the device table (physics steps, groups x stations, 3): W, W' and the
    drive's acceleration, the operations of ``compiled_loop.road_table``, per station)."""
    times, heights, rates, ahead = compiled_loop.road_tables([road.roads for road in bodies.roads_by_group],
                                                             bodies.start_time, h, physics_steps)
    acceleration = 2.0 * (ahead - heights - rates * h) / (h * h)
    table = np.stack([heights, rates, acceleration], axis=-1)[:physics_steps]
    return times, heights, rates, table.reshape(physics_steps, -1, 3)


def run(configs: Sequence[Config], design: Config, controller: str, roads: Sequence[str], seeds: Sequence[int],
        vehicle: str, device: str | None = None) -> list[BusEpisodeResult]:
    """One ``BusEpisodeResult`` per copy, as ``BatchedEpisodes(...).run_batched()`` gives it (module text),
    the controller built from ``design``, on Warp's ``device`` (None: its default)."""
    from sim.batch import warp_kernels as kernels

    code, gains, controller_limit = warp_law(build_controller(design, controller), controller)
    configs = list(configs)
    simulation = configs[0].simulation
    if simulation.integrator != "RK4":
        raise ValueError(f"integrator {simulation.integrator}: the bus's batched loop is RK4")
    force_limit = configs[0].actuator.force_limit_n
    steps = round(simulation.duration_s / simulation.control_period_s)
    bodies = WarpBodies(configs, roads, seeds, vehicle, device)
    wp, mjw, n, sub_steps = bodies.wp, bodies.mjw, bodies.n, bodies.n_sub_steps
    corners, nq = len(bodies.corners), bodies.host.nq
    h = bodies.host.opt.timestep
    times, heights, rates, table_rows = road_table(bodies, h, steps * sub_steps)
    started, cpu_started = time.perf_counter(), time.process_time()
    plate, wheel, force_actuator, road_actuator = bodies.addresses
    with wp.ScopedDevice(device):
        ints = lambda values: wp.array(np.ascontiguousarray(values, dtype=np.int32), dtype=wp.int32)  # noqa: E731
        doubles = lambda values: wp.array(np.ascontiguousarray(values, dtype=float), dtype=wp.float64)  # noqa: E731
        counters = wp.zeros(2, dtype=wp.int32)
        memory = wp.zeros((n, corners), dtype=wp.float64)
        forces = wp.zeros((n, corners), dtype=wp.float64)
        running = wp.ones(n, dtype=wp.int32)
        rows = wp.zeros((steps, n, bodies.row_width()), dtype=float)
        data, model = bodies.data, bodies.model
        bodies.reset()
        control_inputs = [code, doubles(gains), controller_limit, np.nan if force_limit is None else float(force_limit),
                          DIVERGED_FORCE_N, data.qpos, data.qvel, data.ctrl, bodies.heave, bodies.pitch, bodies.roll,
                          doubles(bodies.lever), ints(wheel), ints(force_actuator), memory, forces, running]
        drive_inputs = [doubles(table_rows), counters, data.qpos, data.qvel, data.ctrl, ints(plate), ints(wheel),
                        ints(road_actuator), ints(bodies.road_of_copy), doubles(bodies.tyre), doubles(bodies.road_mass)]
        record_inputs = [data.qpos, data.qvel, data.qacc, forces, counters, rows]

        def control_step():
            wp.launch(kernels.corner_control, dim=n, inputs=control_inputs)
            wp.launch(kernels.drive_road, dim=(n, corners), inputs=drive_inputs)
            mjw.forward(model, data)  # the C loop's acceleration stage with the new forces
            wp.launch(kernels.record_state, dim=n, inputs=record_inputs)
            mjw.rungekutta4(model, data)
            wp.launch(kernels.advance, dim=1, inputs=[counters, 0])
            for _ in range(1, sub_steps):
                wp.launch(kernels.drive_road, dim=(n, corners), inputs=drive_inputs)
                mjw.step(model, data)
                wp.launch(kernels.advance, dim=1, inputs=[counters, 0])
            wp.launch(kernels.advance, dim=1, inputs=[counters, 1])

        run_steps(wp, control_step, steps)  # on a CUDA device one graph, as the quarter bus's loop
        recorded = rows.numpy()  # (steps, n, 3 nq + corners) float32
        still_running = running.numpy().astype(bool)
    with np.errstate(invalid="ignore"):
        states = recorded[:, :, :2 * nq]
        bounded = (np.abs(states) <= DIVERGED_LIMIT).all(axis=(0, 2)) & np.isfinite(recorded).all(axis=(0, 2))
    results = [None] * n
    j = np.arange(steps) * sub_steps  # each control step's physics step
    for lo in range(0, n, _BLOCK):
        part = slice(lo, min(lo + _BLOCK, n))
        sources = _sources(bodies, recorded[:, part], times[j], heights[j], rates[j], bodies.road_of_copy[part], plate)
        traces, figures = traces_and_figures(bodies.layouts[part], configs[part], bodies.envs[part], vehicle, sources)
        for i, trace, figure in zip(range(part.start, part.stop), traces, figures):
            result = BusEpisodeResult(controller, roads[i], trace, vehicle=vehicle)
            attach_bus_metrics(result, configs[i], bodies.envs[i].task.road.height_m, figure)
            results[i] = result
    wall_each, cpu_each = (time.perf_counter() - started) / n, (time.process_time() - cpu_started) / n
    for i, result in enumerate(results):
        if still_running[i] and bounded[i] and result.ok:
            result.wall_time_s, result.cpu_time_s = wall_each, cpu_each
            TAKEN[(controller, WARP)] += 1
        else:  # diverged: the C episode loop's run alone is the record
            results[i] = run_alone(configs[i], design, controller, roads[i], seeds[i], vehicle)
            results[i].wall_time_s += wall_each
            TAKEN[(controller, ALONE)] += 1
    return results


def _sources(bodies: WarpBodies, recorded: np.ndarray, t: np.ndarray, heights: np.ndarray, rates: np.ndarray,
             group: np.ndarray, plate: np.ndarray) -> np.ndarray:
    """Float64 trace sources (steps, copies, ``trace_source_width``) of a block of copies: the recorded
    float32 qpos, qvel, qacc and forces, the time, 0 and 1; the plates' W and W' the road table's."""
    steps, copies, width = recorded.shape
    nq = bodies.host.nq
    sources = np.empty((steps, copies, bodies.layouts[0].trace_source_width))
    sources[:, :, :width] = recorded
    sources[:, :, width] = t[:, None]
    sources[:, :, width + 1:] = (0.0, 1.0)
    for station, dof in enumerate(plate):
        sources[:, :, dof] = heights[:, group, station]
        sources[:, :, nq + dof] = rates[:, group, station]
    return sources


def run_alone(config: Config, design: Config, controller: str, road: str, seed: int, vehicle: str):
    """A copy's result through the C episode loop, the controller designed on ``design``
    (``BatchedEpisodes.run_alone``'s)."""
    from sim.suite.fast_episode import run_fast_bus_episode

    return run_fast_bus_episode(config, build_bus_controller(design, controller, vehicle), road, seed, vehicle)
