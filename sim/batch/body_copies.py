"""The half and full bus's copies of the batched episode (``sim.batch.batched``): N buses in one MjModel.

Each copy is the bus of its own (perturbed) config, ``models.bus.build_spec`` as
``sim.suite.vehicles.compile_bus`` calls it (so each copy's preloads and rest
state are its own plant's), attached to one ``mujoco.MjSpec`` under the prefix
``bus<i>/``. The attached copies keep their element order, so copy i's qpos,
qvel, qacc, ctrl and sensordata are the i-th equal block of the batched
model's (checked against the copy's own compiled model when built). Each copy's
episode starts from its own environment (``sim.suite.tasks.load``, reset as
``run_fast_bus_episode`` resets it: the same road, the same rest state), then all
copies run the lean loop's step (``sim.suite.fast_episode.EpisodeLoop.step``) at
once: the road plates driven with ``StationLayout.drive_road``'s operations on
arrays over every copy and corner, one call of one vectorised controller over
all N x corners, the forces bounded as ``actuate`` bounds them, the trace's
sources copied each step and turned into each copy's ``BusTrace`` by its own
``StationLayout.trace_rows``, the metrics by ``attach_bus_metrics``. Elementwise IEEE
operations in the same order give the same bits (tests/test_bus_batched.py). For the
laws of ``sim.batch.compiled_loop`` the loop is one compiled call
(``sim.batch.compiled_loop.run_body``), and the traces and metrics of every copy are computed
at once (``trace_tables``, ``sim.batch.metrics.bus_rows``): the same numbers.

Only what the lean loop does with plain arrays runs here: a decoupled
vectorised controller (``Controller.vectorised``; the nn too, one network per
corner of every copy in its batched kernel) or, in the compiled loop only, a
whole-vehicle one whose law is linear (``sim.batch.vehicle_law``: modal_skyhook,
roll_skyhook, full_lqr, built once on ``design``) or nn_coupled (``sim.batch.nn_coupled_law``, a network
per copy, each copy's learnt network in ``learnt_networks`` after ``run``), no realism (noise draws),
no road preview, and the linear bus (a bump stop or tyre lift-off adds
constraints, whose solver would couple the copies' iterations).
``sim.batch.eligibility.can_batch`` says whether a run qualifies; ``sim.batch.execute``
runs the rest one by one.
A copy that fails gives None, and ``sim.batch.batched`` runs it again alone
(``run_fast_bus_episode``, whose result is the one of record); a non-finite force or any
MuJoCo warning (it belongs to the whole model) stops the loop (``Fallback``): every copy
is then run alone.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import mujoco
import numpy as np

from controllers.coupled import is_coupled
from controllers.decoupled import Decoupled
from sim.batch import compiled_loop, nn_coupled_law, nn_law
from sim.batch import metrics as batch_metrics
from sim.batch.copies import build_batched_model, check_blocks
from sim.batch.eligibility import BATCHED, COMPILED, Fallback, dofs_reason
from sim.config import Config
from sim.suite import tasks as bus_tasks
from sim.suite.episode import BusEpisodeResult, attach_bus_metrics
from sim.suite.layout import drive_road_plates
from sim.suite.trace import BusTrace, Trace, bus_columns
from sim.suite.episode import build_bus_controller, build_controller

_ACCELERATION_STAGE = mujoco.mjtStage.mjSTAGE_VEL


class _PlateRoads:
    """Every plate's road of a batch as one road of ``drive_road_plates``: ``at(t)`` is each (copy, corner)
    plate's height and rate, copy i's those of its road group ``group[i]``, each distinct road evaluated once."""

    def __init__(self, roads, group: np.ndarray):
        self.roads, self.group = roads, group

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        values = [road.values(t) for road in self.roads]
        return (np.array([v[0] for v in values], dtype=float)[self.group].ravel(),
                np.array([v[1] for v in values], dtype=float)[self.group].ravel())


def road_groups(configs: Sequence[Config], envs: Sequence, roads: Sequence[str], seeds: Sequence[int]):
    """(one road object per group, each copy's group): copies whose road is built from the same inputs
    (vehicle_road reads the roads and simulation sections, the wheelbase and track, and the seed's
    stream) share one road object's values."""
    keys, roads_by_group, group = {}, [], []
    for config, env, road, seed in zip(configs, envs, roads, seeds):
        key = (road, seed, repr(config.roads), repr(config.simulation), config.bus.wheelbase_m, config.bus.track_m)
        if key not in keys:
            keys[key] = len(roads_by_group)
            roads_by_group.append(env.task.road)
        group.append(keys[key])
    return roads_by_group, np.array(group)


def traces_and_figures(layouts: Sequence, configs: Sequence[Config], envs: Sequence, vehicle: str,
                       sources: np.ndarray) -> tuple[list, list]:
    """(each copy's ``BusTrace``, its figures or None where ``attach_bus_metrics`` computes them) from the
    trace sources of every copy (steps, copies, ``trace_source_width``): one table
    (``compiled_loop.trace_tables``) and the figures at once (``sim.batch.metrics.bus_rows``)."""
    names = bus_columns(layouts[0].corners)
    tables = compiled_loop.trace_tables(layouts, sources)
    traces = [Trace.from_columns(names, tables[:, i, :]) for i in range(len(layouts))]  # its rows, not copies
    figures = [None] * len(layouts)
    heights = {env.task.road.height_m for env in envs}
    if len(heights) == 1 and not configs[0].nonlinear.tyre_liftoff:
        index = {name: i for i, name in enumerate(traces[0].columns)}  # the table's rows
        try:
            with np.errstate(over="ignore", invalid="ignore"):  # a non-finite trace fails its copy
                figures = batch_metrics.bus_rows(traces, configs, vehicle, heights.pop(),
                                                 lambda column: tables[index[column]])
        except ValueError:  # the copies' seats differ: each copy's own figures (attach_bus_metrics)
            pass
    return traces, figures


class BodyCopies:
    """N bus episodes of one vehicle and one controller configuration, run at once (module text).

    Args:
        configs: each copy's config (its plant), as the run's ``config``; ``sim.batch.batched``
            has checked that they share their timing and force limit and can batch.
        design: the config the controller is built from (the sweep's design, one for all copies).
        controller: a vectorised decoupled controller's name, or a whole-vehicle one with a linear law
            (compiled only: ``run`` raises Fallback where its law is not compiled).
        roads, seeds: each copy's road task and seed.
        vehicle: half_bus or full_bus.
    """

    def __init__(self, configs: Sequence[Config], design: Config, controller: str, roads: Sequence[str],
                 seeds: Sequence[int], vehicle: str):
        self.configs, self.design, self.controller_name = list(configs), design, controller
        self.roads, self.seeds, self.vehicle = list(roads), list(seeds), vehicle
        self.n_copies = n_copies = len(self.configs)
        simulation = self.configs[0].simulation
        self.steps = round(simulation.duration_s / simulation.control_period_s)
        self.force_limit = self.configs[0].actuator.force_limit_n
        # Each copy's own environment, reset as the lean loop resets it: its road and its rest state.
        self.envs = [bus_tasks.load(vehicle, road, {"config": config, "random": seed, "record": False})
                     for config, road, seed in zip(self.configs, self.roads, self.seeds)]
        for env in self.envs:
            if env.task.preview is not None:
                raise ValueError("a road preview cannot run batched")
        self.model = model = build_batched_model(self.configs, vehicle)
        single = self.envs[0].physics.model.ptr
        self.nq, self.nu, self.ns = single.nq, single.nu, single.nsensordata
        if model.nq != n_copies * self.nq or model.nu != n_copies * self.nu or model.nsensordata != n_copies * self.ns:
            raise ValueError("the batched model is not N copies of the bus")
        for i, env in enumerate(self.envs):
            check_blocks(model, env.physics.model.ptr, i)
        self.layouts = [env.physics.layout for env in self.envs]
        self.roads_by_group, self.road_of_copy = road_groups(self.configs, self.envs, self.roads, self.seeds)
        self.n_sub_steps = self.envs[0]._n_sub_steps  # noqa: SLF001 - the Environment's own count
        self.data = mujoco.MjData(model)
        self.learnt_networks = None  # nn_coupled's network of each copy after run (nn_coupled_law.hand_back)

    def _plates(self):
        """Per (copy, corner) arrays of drive_road's addresses (flat) and tyre constants."""
        layouts = self.layouts
        rows = np.array([[plate for plate in layout._plates] for layout in layouts])  # noqa: SLF001
        offsets = np.arange(self.n_copies)[:, None]
        road = (rows[:, :, 0].astype(int) + offsets * self.nq)
        wheel = (rows[:, :, 1].astype(int) + offsets * self.nq)
        actuator = (rows[:, :, 2].astype(int) + offsets * self.nu)
        return road.ravel(), wheel.ravel(), actuator.ravel(), *(rows[:, :, k].ravel() for k in range(3, 7))

    def _drive_road(self, t: float) -> None:
        """``drive_road_plates`` on every plate of every copy at once (the quarter bus's batch calls it too):
        ``StationLayout.drive_road``'s operations, in its order, on arrays."""
        drive_road_plates(self._plate_roads, t, self.timestep, self.data.qpos, self.data.qvel, self.data.ctrl,
                          *self.plate_arrays)

    def _corner_observation(self) -> dict:
        """Every copy's ``StationLayout.corner_observations_of``, flattened copy by copy."""
        data, n = self.data, self.n_copies
        source = self._source
        q, s = self.nq, self.ns
        source[:, :q] = data.qpos.reshape(n, q)
        source[:, q:2 * q] = data.qvel.reshape(n, q)
        source[:, 2 * q:3 * q] = data.qacc.reshape(n, q)
        source[:, 3 * q:3 * q + s] = data.sensordata.reshape(n, s)
        a, b, x, c, y = self.gather
        values = source[:, a] - x * source[:, b] + y * source[:, c]  # (copies, 6 x corners)
        corners = len(self.layouts[0].corners)
        values = values.reshape(n, 6, corners).transpose(1, 0, 2).reshape(6, n * corners)
        return dict(zip(bus_tasks.OBSERVATIONS, values))

    def run(self, compiled: bool = True) -> tuple[list, str, float]:
        """(every copy's result from the batched model, None for one that only its run alone can give;
        the loop taken, ``BATCHED`` or ``COMPILED``; each copy's share of the wall time, s); Fallback
        where only the runs alone can say. ``compiled``: the loop in one compiled call
        (``sim.batch.compiled_loop.run_body``) when the controller's law is one of
        ``sim.batch.compiled_loop``'s, the same results bit for bit; False: ``_python_loop``."""
        model, data, n = self.model, self.data, self.n_copies
        self.learnt_networks = None  # this run's (nn_coupled in the compiled loop), or none
        reason = dofs_reason(model)
        if reason is not None:
            raise Fallback(reason)
        corners = self.layouts[0].corners
        self.timestep = model.opt.timestep
        self.plate_arrays = self._plates()
        self._plate_roads = _PlateRoads(self.roads_by_group, self.road_of_copy)
        # Every observation's gather (the corners', then the body's: what run_body reads), and the corners' alone.
        gathers = [layout._obs_gather for layout in self.layouts]  # noqa: SLF001
        for g in gathers[1:]:
            if any(not np.array_equal(g[k], gathers[0][k]) for k in (0, 1, 3)):
                raise Fallback("the copies' observation addresses differ")
        self.observation_gather = (gathers[0][0], gathers[0][1], np.stack([g[2] for g in gathers]), gathers[0][3],
                                   np.stack([g[4] for g in gathers]))
        station_entries = 6 * len(corners)
        self.gather = tuple(g[..., :station_entries] for g in self.observation_gather)
        self._source = np.empty((n, 3 * self.nq + self.ns + 2))
        self._source[:, -2:] = (0.0, 1.0)
        if is_coupled(self.controller_name):  # one controller of the design bus, its law compiled for every copy
            controller = inner = build_bus_controller(self.design, self.controller_name, self.vehicle)
            law = compiled_loop.law_of(inner) if compiled else None
            if law is None or law[0] not in (compiled_loop.VEHICLE, compiled_loop.NN_COUPLED,
                                             compiled_loop.RL_COUPLED):
                raise Fallback(f"{self.controller_name}: a whole-vehicle controller runs batched only in the "
                               "compiled loop, as a linear state-space law, nn_coupled's network or rl_coupled's policy")
        else:
            controller = Decoupled(lambda: build_controller(self.design, self.controller_name),
                                   tuple(f"{i}.{c}" for i in range(n) for c in corners), True, self.controller_name)
            inner = controller.controllers[0]
            law = compiled_loop.law_of(inner) if compiled else None
        controller.reset()
        started, cpu_started = time.perf_counter(), time.process_time()
        mujoco.mj_resetData(model, data)
        for i, env in enumerate(self.envs):  # each copy's reset state (dm_control's reset of its own env)
            env.reset()
            single = env.physics.data
            data.qpos[i * self.nq:(i + 1) * self.nq] = single.qpos
            data.qvel[i * self.nq:(i + 1) * self.nq] = single.qvel
            data.ctrl[i * self.nu:(i + 1) * self.nu] = single.ctrl
        mujoco.mj_forward(model, data)
        force_actuator = np.concatenate([np.arange(self.nu)[layout.force_actuator] + i * self.nu
                                         for i, layout in enumerate(self.layouts)])
        before = int(sum(data.warning.number.tolist()))
        mj = compiled_loop.mujoco_functions() if law is not None else None
        if mj is None and is_coupled(self.controller_name):
            raise Fallback("MuJoCo's C functions of the bus's step not found in the bindings' library")
        sources = np.empty((self.steps, n, self.layouts[0].trace_source_width))  # each step's trace sources
        sources[:, :, -2:] = (0.0, 1.0)
        if mj is not None:
            memory = compiled_loop.memory_for(law, n, len(corners))
            if compiled_loop.run_body(self, law, inner.force_limit_n, mj, force_actuator, sources,
                                      before, memory) != compiled_loop.DONE:
                raise Fallback
            if law[0] == compiled_loop.NN:  # every corner's network, as the Python loop leaves them
                nn_law.hand_back(inner, law[1], memory)
            elif law[0] == compiled_loop.NN_COUPLED:  # each copy's network, as its episode leaves it
                self.learnt_networks = nn_coupled_law.hand_back(inner, law[1], memory)
        else:
            self._python_loop(controller, force_actuator, sources, before)
        wall, cpu = time.perf_counter() - started, time.process_time() - cpu_started
        if mj is None:
            traces = [BusTrace(corners, layout.trace_rows(sources[:, i])) for i, layout in enumerate(self.layouts)]
            figures = [None] * n
        else:  # every copy's trace in one table, and their figures at once: the same numbers
            traces, figures = traces_and_figures(self.layouts, self.configs, self.envs, self.vehicle, sources)
        results = []
        for i, (config, env, trace) in enumerate(zip(self.configs, self.envs, traces)):
            result = BusEpisodeResult(self.controller_name, self.roads[i], trace, wall_time_s=wall / n,
                                      vehicle=self.vehicle, cpu_time_s=cpu / n)
            attach_bus_metrics(result, config, env.task.road.height_m, figures[i])
            results.append(result if result.ok else None)
        return results, BATCHED if mj is None else COMPILED, wall / n


    def _python_loop(self, controller: Decoupled, force_actuator: np.ndarray, sources: np.ndarray,
                     before: int) -> None:
        """The episode of the reset and forwarded copies with any vectorised decoupled controller, filling
        ``sources`` (``compiled_loop.run_body`` is this loop compiled for some laws); Fallback where
        only the runs alone can say."""
        model, data, n, q = self.model, self.data, self.n_copies, self.nq
        m = len(self.layouts[0].corners)
        warnings = data.warning.number
        limit = None if self.force_limit is None else float(self.force_limit)
        with np.errstate(over="ignore", invalid="ignore"):
            observation = self._corner_observation()
            for step in range(self.steps):
                try:
                    forces = controller.corner_forces(observation)
                except Exception as error:  # noqa: BLE001 - the runs alone give each copy's own failure
                    raise Fallback from error
                if not np.isfinite(forces).all():
                    raise Fallback
                if limit is not None:
                    forces = np.clip(forces, -limit, limit)
                data.ctrl[force_actuator] = forces
                mujoco.mj_forwardSkip(model, data, _ACCELERATION_STAGE, 1)
                row = sources[step]
                row[:, :q] = data.qpos.reshape(n, q)
                row[:, q:2 * q] = data.qvel.reshape(n, q)
                row[:, 2 * q:3 * q] = data.qacc.reshape(n, q)
                row[:, 3 * q:3 * q + m] = forces.reshape(n, m)
                row[:, 3 * q + m] = data.time
                mujoco.mj_checkPos(model, data)
                mujoco.mj_checkVel(model, data)
                mujoco.mj_checkAcc(model, data)
                if int(sum(warnings.tolist())) != before:
                    raise Fallback
                mujoco.mj_RungeKutta(model, data, 4)
                for _ in range(1, self.n_sub_steps):
                    self._drive_road(data.time)
                    mujoco.mj_step(model, data)
                self._drive_road(data.time)
                mujoco.mj_forward(model, data)
                if int(sum(warnings.tolist())) != before:
                    raise Fallback
                observation = self._corner_observation()
