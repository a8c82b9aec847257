"""``BatchedBusEnv``: N half or full buses in one MjModel as a ``gymnasium.vector.VectorEnv``.

The copies are ``sim.batch.bus_batched``'s (``build_batched_model``: N attached copies of the
bus's spec, copy i's qpos, qvel, qacc, ctrl and sensordata the i-th equal block of the model's),
stepped together by one ``mj_step``. Each copy is read and driven through views of its blocks
with the single bus's own functions (``StationLayout.drive_road`` and ``observations`` of the
suite's compiled bus), and keeps its own clock (the episode time, advanced by the time step as
MuJoCo advances its own), so that its physics is the single environment's step
(``sim.envs.steppers.SuiteStepper``: the road plates driven before every physics step and
after the last, then ``mj_forward``): the same operations on the same numbers.

Copy i after ``reset(seed=s)`` is ``VehicleEnv`` after ``reset(seed=s + i)``, and its autoresets
are that environment's ``reset()`` (``sim.envs.copies``). The config's bus is every copy's: the
bus takes no ``randomise`` or ``plant`` option. A MuJoCo warning belongs to the whole model:
every copy then terminates as diverged.
"""

from __future__ import annotations

import mujoco
import numpy as np

from sim.extras import require

require("rl", "gymnasium", "sim.envs")  # first: without the rl extra, one line naming it
from gymnasium.vector import AutoresetMode  # noqa: E402

from sim.batch.bus_batched import COPY_PREFIX, build_batched_model  # noqa: E402
from sim.envs.copies import CopiesEnv, check_batchable, vector_arguments  # noqa: E402
from sim.envs.setup import DIVERGED_LIMIT, REWARD_TERMS, Setup, check_options  # noqa: E402
from sim.errors import ConfigError  # noqa: E402
from sim.suite.tasks import load, observation_names  # noqa: E402


class BatchedBusEnv(CopiesEnv):
    """``num_envs`` buses of ``vehicle`` stepped together (module text); options as ``VehicleEnv``.

    Args:
        num_envs: the number of copies N (>= 1).
        task, vehicle, **options: as ``sim.envs.quarter.VehicleEnv`` (the config must ask for an ideal
            actuator, perfect sensors, the linear bus and no road preview).
        autoreset_mode: Gymnasium's NEXT_STEP (the default), SAME_STEP or DISABLED.
        max_episode_steps: ignored (``gymnasium.make_vec`` passes the spec's; the episode length is ``episode_s``).
    """

    def __init__(self, num_envs: int = 1, task: str = "step", vehicle: str = "full_bus",
                 render_mode: str | None = None, autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 max_episode_steps=None, **options):
        autoreset_mode = vector_arguments(num_envs, render_mode, autoreset_mode)
        check_options(options)
        setup = Setup(task, vehicle=vehicle, **options)
        check_batchable(setup)
        single = load(setup.vehicle, "step", {"config": setup.config, "random": 0})
        if single.task.preview is not None:
            raise ConfigError(f"{setup.config.source}: preview.range_m: {setup.config.preview.range_m!r}: the "
                              f"{setup.vehicle}'s environments have no road-preview sensor; set it to 0")
        self._init_copies(num_envs, setup, autoreset_mode)
        n = num_envs
        self.model = model = build_batched_model([setup.config] * n, setup.vehicle)
        self.data = data = mujoco.MjData(model)
        one = single.physics.model.ptr
        self.layout = layout = single.physics.layout
        nq, nu, ns = one.nq, one.nu, one.nsensordata
        if (model.nq, model.nu, model.nsensordata) != (n * nq, n * nu, n * ns):
            raise ValueError("the batched model is not N copies of the bus")
        for i in range(n):  # copy i's block holds its joints at the single bus's own addresses
            for j in range(one.njnt):
                if model.joint(COPY_PREFIX.format(i) + one.joint(j).name).qposadr[0] != i * nq + one.jnt_qposadr[j]:
                    raise ValueError(f"copy {i}: joint {one.joint(j).name} is not in its block")
        rest = one.key("rest")
        self._rest = (rest.qpos.copy(), rest.qvel.copy(), rest.act.copy())
        blocks = lambda array, size: [array[i * size:(i + 1) * size] for i in range(n)]  # noqa: E731
        self._qpos, self._qvel, self._qacc = blocks(data.qpos, nq), blocks(data.qvel, nq), blocks(data.qacc, nq)
        self._ctrl, self._sensors = blocks(data.ctrl, nu), blocks(data.sensordata, ns)
        self._act = blocks(data.act, one.na)
        # drive_road reads and writes single numbers: through memoryviews, several times cheaper (StationLayout)
        self._views = [tuple(memoryview(block[i]) for block in (self._qpos, self._qvel, self._ctrl)) for i in range(n)]
        self._keys = observation_names(setup.vehicle)
        self._roads = [None] * n
        self._time = np.zeros(n)  # each copy's episode time, s
        self._h = float(model.opt.timestep)
        self._warnings_before = 0

    # -- CopiesEnv's physics --------------------------------------------------------------------
    def _drive(self) -> None:
        layout, h = self.layout, self._h
        times = self._time.tolist()
        for road, t, views in zip(self._roads, times, self._views):
            layout.drive_road(road, t, h, *views)

    def _advance(self, forces: np.ndarray):
        """Every copy one policy period on: ``Physics.step(substeps)`` of each, in one model."""
        model, data, layout = self.model, self.data, self.layout
        for i in range(self.num_envs):
            self._ctrl[i][layout.force_actuator] = forces[i]
        for _ in range(self.setup.substeps):
            self._drive()
            mujoco.mj_step(model, data)
            self._time += self._h
        self._drive()
        mujoco.mj_forward(model, data)
        state = np.concatenate([data.qpos.reshape(self.num_envs, -1), data.qvel.reshape(self.num_envs, -1)], axis=1)
        diverged = ~(np.abs(state) < DIVERGED_LIMIT).all(axis=1)  # NaN fails too
        warnings = int(data.warning.number.sum())
        if warnings > self._warnings_before:
            diverged[:] = True
            self._warnings_before = warnings
        frames, terms = self._frames_now(forces)
        return diverged, frames, terms

    def _frames_now(self, forces: np.ndarray):
        """Every copy's frame (``Setup.observation_names`` order) and reward terms (mean over the stations)."""
        layout, setup = self.layout, self.setup
        frames = np.zeros((self.num_envs, len(setup.observation_names)))
        terms = np.zeros((len(REWARD_TERMS), self.num_envs))
        for i in range(self.num_envs):
            observation = layout.observations(self._qpos[i], self._qvel[i], self._qacc[i], self._sensors[i])
            frames[i] = np.concatenate([np.ravel(observation[key]) for key in self._keys])
            tyre = self._qpos[i][layout.wheel_dof] - self._qpos[i][layout.road_dof]
            values = setup.reward_terms(observation["body_acceleration"], observation["suspension_deflection"],
                                        tyre, forces[i])
            terms[:, i] = [np.mean(values[t]) for t in REWARD_TERMS]
        return frames, terms

    def _start_copies(self, index: np.ndarray, draws: list) -> np.ndarray:
        """Copies ``index`` at rest on their drawn roads (``VehicleTask.initialize_episode``), synced."""
        qpos, qvel, act = self._rest
        for i, (road, _) in zip(index, draws):
            self._roads[i] = road
            self._qpos[i][:], self._qvel[i][:], self._ctrl[i][:], self._act[i][:] = qpos, qvel, 0.0, act
            self._time[i] = 0.0
        self._drive()  # idempotent for the copies that go on
        mujoco.mj_forward(self.model, self.data)
        frames, _ = self._frames_now(np.zeros((self.num_envs, self._stations)))
        return frames[index]

    def _times(self) -> np.ndarray:
        return self._time.copy()

