"""The episode loop of ``--backend warp`` (``sim.batch.warp_backend``): a chunk of quarter buses on one device.

Per control step: ``warp_kernels.control`` (law, divergence check, clip, row k of the
trace), then per physics step ``warp_kernels.drive_road`` and ``mujoco_warp.step``, the
counters advanced on the device. Nothing comes back to the host until the episode ends.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from sim.analysis import metrics as metrics_module
from sim.batch import compiled_loop
from sim.batch.eligibility import ALONE, TAKEN
from sim.batch.loop_kernels import DIVERGED_FORCE_N, DIVERGED_LIMIT
from sim.batch.warp_backend import WarpBuses, copy_config, metrics_of, warp_law
from sim.config import Config
from sim.suite.episode import EpisodeResult, build_controller
from sim.suite.tasks import load_task
from sim.suite.trace import Trace

WARP = "warp batched loop"  # the loop's name in the sweep's plan and in TAKEN


def run_steps(wp, control_step, steps: int) -> None:
    """``control_step()`` ``steps`` times on the current device, then waits for it: on a CUDA device its
    launches are captured once as a graph and replayed, not re-issued."""
    graph = None
    if wp.get_device().is_cuda:
        with wp.ScopedCapture() as capture:
            control_step()
        graph = capture.graph
    for _ in range(steps):
        if graph is None:
            control_step()
        else:
            wp.capture_launch(graph)
    wp.synchronize()


def run(config: Config, plants: Sequence, controller: str, road: str, seed: int,
        device: str | None = None) -> list[EpisodeResult]:
    """One ``EpisodeResult`` per plant, as ``run_batched_episodes`` (module text), on Warp's ``device``
    (None: its default, a GPU when there is one)."""
    from sim.batch import warp_kernels as kernels
    from sim.suite.fast_episode import run_fast_episode

    simulation = config.simulation
    env = load_task(road, {"config": config, "random": seed})
    force_limit = env.task.force_limit_n
    steps = round(simulation.duration_s / simulation.control_period_s)
    sub_steps = env._n_sub_steps  # noqa: SLF001 - the Environment's own count
    ctrl = build_controller(config, controller)
    code, gains, controller_limit = warp_law(ctrl, controller)
    plants = list(plants)
    buses = WarpBuses(plants, simulation.timestep_s, simulation.integrator, device)
    wp, mjw, n = buses.wp, buses.mjw, buses.n
    h = buses.host.opt.timestep
    times, height, rate, acceleration = compiled_loop.road_table(env.task.road, 0.0, h, steps * sub_steps)
    started = time.perf_counter()
    with wp.ScopedDevice(device):
        table = wp.array(np.stack([height, rate, acceleration], axis=1)[:, None, :], dtype=wp.float64)
        tyre = wp.array(buses.tyre[:, None, :], dtype=wp.float64)
        station = lambda *values: wp.array(np.array(values), dtype=wp.int32)  # noqa: E731 - the one station's
        counters = wp.zeros(2, dtype=wp.int32)
        memory = wp.zeros(n, dtype=wp.float64)
        running = wp.ones(n, dtype=wp.int32)
        rows = wp.zeros((steps, 5, n), dtype=float)
        gains_array = wp.array(np.asarray(gains, dtype=float), dtype=wp.float64)
        data, model = buses.data, buses.model
        buses.reset()
        control_inputs = [code, gains_array, controller_limit, np.nan if force_limit is None else float(force_limit),
                          DIVERGED_FORCE_N, data.qpos, data.qvel, data.ctrl, buses.body, buses.wheel,
                          buses.force_actuator, memory, running, counters, rows]
        drive_inputs = [table, counters, data.qpos, data.qvel, data.ctrl, station(buses.road), station(buses.wheel),
                        station(buses.road_actuator), wp.zeros(n, dtype=wp.int32), tyre,
                        wp.array([buses.road_mass], dtype=wp.float64)]

        def control_step():
            wp.launch(kernels.control, dim=n, inputs=control_inputs)
            for _ in range(sub_steps):
                wp.launch(kernels.drive_road, dim=(n, 1), inputs=drive_inputs)
                mjw.step(model, data)
                wp.launch(kernels.advance, dim=1, inputs=[counters, 0])
            wp.launch(kernels.advance, dim=1, inputs=[counters, 1])

        run_steps(wp, control_step, steps)
        recorded = rows.numpy()  # (steps, 5, n) float32; each column below becomes (n, steps) float64
        still_running = running.numpy().astype(bool)
    F, Y1, Y1_dot, Y2, Y2_dot = (recorded[:, c, :].T.astype(np.float64, order="C") for c in range(5))
    del recorded
    t_column = times[:steps * sub_steps:sub_steps].copy()
    w_column, w_rate_column = height[::sub_steps][:steps].copy(), rate[::sub_steps][:steps].copy()
    body_acc, values = metrics_of(buses, plants, t_column, w_column, w_rate_column, F, Y1, Y1_dot, Y2, Y2_dot,
                                  env.task.road.height_m)
    with np.errstate(invalid="ignore"):
        states = np.stack([Y1, Y1_dot, Y2, Y2_dot])
        bounded = (np.abs(states) <= DIVERGED_LIMIT).all(axis=(0, 2)) & np.isfinite(body_acc).all(axis=1) \
            & np.isfinite(F).all(axis=1)
    wall_each = (time.perf_counter() - started) / n
    results = []
    for i, plant in enumerate(plants):
        if still_running[i] and bounded[i] and metrics_module.all_finite(values[i]):
            trace = Trace(t_column.copy(), w_column.copy(), w_rate_column.copy(), Y1[i], Y1_dot[i], Y2[i],
                          Y2_dot[i], F[i], body_acc[i])
            results.append(EpisodeResult(controller, road, trace, metrics=values[i], wall_time_s=wall_each))
            TAKEN[(controller, WARP)] += 1
        else:  # diverged: the C episode loop's run alone is the record
            result = run_fast_episode(copy_config(config, plant), controller, road, seed)
            result.wall_time_s += wall_each
            TAKEN[(controller, ALONE)] += 1
            results.append(result)
    return results
