"""``BatchedQuarterBusEnv``: N quarter buses in one MjModel as a ``gymnasium.vector.VectorEnv``.

The bookkeeping of the copies (seeds, autoreset, rewards) is ``sim.envs.copies.CopiesEnv``'s.
The copies are ``sim.batch.physics``'s (``build_batched_spec``: N attached copies
of models/quarter_bus.xml, no contacts, no constraints, sensors off while
stepping) and are stepped by one ``mj_step``; the road plates are driven over all
copies by ``sim.suite.physics.drive_road_plates``, the function the single bus and
the lean loop call. Each copy has its own episode: its road, its plant (domain
randomisation writes m1 ... c2 into that copy of the compiled model), its start
time and step count, so that copies end and restart independently (autoreset).

Copy i, reset with seed s + i (``reset(seed=s)``) and then autoreset from its own
``np_random``, is ``VehicleEnv`` reset with seed s + i and reset without a seed
after each episode: the same draws of road and plant, the same physics to rounding
(tests/test_envs.py). Two things differ from the single environment, both exact in
the mathematics: each copy's road is tabulated at the physics time steps when its
episode starts (one gather per drive instead of N Python calls), and the two
accelerations of the observation are computed from the state, the force and the
copy's constants (the single bus reads them from its accelerometers after a
forward pass; they agree to about 1e-12).

A MuJoCo warning belongs to the whole model: every copy then terminates as
diverged (never seen with a bounded actuator).
"""

from __future__ import annotations

import mujoco
import numpy as np

from sim.extras import require

require("rl", "gymnasium", "sim.envs")  # first: without the rl extra, one line naming it
from gymnasium.vector import AutoresetMode  # noqa: E402

from models import quarter_bus as qb  # noqa: E402
from sim.batch.physics import COPY_PREFIX, BatchedBuses, build_batched_spec  # noqa: E402
from sim.envs.copies import CopiesEnv, check_batchable, vector_arguments  # noqa: E402
from sim.envs.setup import DIVERGED_LIMIT, REWARD_TERMS, Setup, check_options, write_plant  # noqa: E402
from sim import limits  # noqa: E402
from sim.roads.profiles import SampledRoad  # noqa: E402

_ROAD_BANK_BYTES = 16  # per copy and physics step: the road's height and rate, float64


class _RoadBank:
    """Every copy's road tabulated at its episode's physics time steps: ``at(t)`` gives all copies'
    (W, W') at model time t, each at its own episode time t - t0 (t0 a whole number of steps)."""

    def __init__(self, n: int, columns: int, timestep_s: float):
        self.heights = np.zeros(n * columns)  # row i: copy i's episode, flat for np.take
        self.rates = np.zeros(n * columns)
        self.columns = columns
        self.row_start = np.arange(n, dtype=np.intp) * columns
        self.start_step = np.zeros(n, dtype=np.intp)  # the model step at which each copy's episode began
        self.h = timestep_s
        self.grid = np.arange(columns) * timestep_s
        self._index = np.zeros(n, dtype=np.intp)

    def set(self, i: int, road, t0: float) -> None:
        row = slice(i * self.columns, (i + 1) * self.columns)
        if isinstance(road, SampledRoad):  # ISO and CSV roads: height and rate from one evaluation
            value, slope = road.profile.values_slopes(road.speed_m_s * self.grid + road.start_m)
            self.heights[row], self.rates[row] = value, road.speed_m_s * slope
        else:
            self.heights[row] = road.height(self.grid)
            self.rates[row] = road.rate(self.grid)
        self.start_step[i] = round(t0 / self.h)

    def t0(self) -> np.ndarray:
        return self.start_step * self.h

    def at(self, t: float):
        index = self._index
        np.subtract(round(t / self.h), self.start_step, out=index)
        np.minimum(index, self.columns - 1, out=index)  # a copy left running past its episode holds its end
        index += self.row_start
        return self.heights.take(index), self.rates.take(index)


class BatchedQuarterBusEnv(CopiesEnv):
    """``num_envs`` quarter buses stepped together (module text); options as ``VehicleEnv``.

    Args:
        num_envs: the number of copies N (>= 1).
        task, **options: as ``sim.envs.quarter.VehicleEnv`` (``randomise`` draws each copy's
            plant per episode; the config must ask for an ideal actuator and perfect sensors).
        autoreset_mode: Gymnasium's NEXT_STEP (the default), SAME_STEP or DISABLED.
        max_episode_steps: ignored (``gymnasium.make_vec`` passes the spec's; the episode length
            is ``episode_s``).
    """

    def __init__(self, num_envs: int = 1, task: str = "step", render_mode: str | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, max_episode_steps=None,
                 **options):
        autoreset_mode = vector_arguments(num_envs, render_mode, autoreset_mode)
        check_options(options)
        setup = Setup(task, **options)
        check_batchable(setup)
        n = num_envs
        columns = setup.steps * setup.substeps + 2
        limits.check(f"episode_s: {setup.episode_s!r} s x num_envs {n}: every copy's road at every physics step "
                     f"({n * columns:,} values)", n * columns * _ROAD_BANK_BYTES, 0.0)
        self._init_copies(n, setup, autoreset_mode)

        simulation = setup.config.simulation
        self.gravity_m_s2 = qb.STANDARD_GRAVITY_M_S2
        self.model = model = build_batched_spec([setup.base_plant] * n, simulation.timestep_s,
                                                simulation.integrator, self.gravity_m_s2).compile()
        self._scratch = mujoco.MjData(model)
        self._bank = _RoadBank(n, columns, simulation.timestep_s)
        self.batch = batch = BatchedBuses(model, self._bank)
        self.data = batch.data
        self._dofs = np.arange(model.nv)
        self._body = self._dofs[batch.body_dof]
        self._wheel = self._dofs[batch.wheel_dof]
        self._road = self._dofs[batch.road_dof]
        self._force_ids = np.arange(model.nu)[batch.force_actuator]
        self.wheel_mass = np.array([model.body(COPY_PREFIX.format(i) + "wheel").mass[0] for i in range(n)])

    # -- CopiesEnv's physics --------------------------------------------------------------------
    def _advance(self, forces: np.ndarray):
        """Every copy one policy period on: the forces held, the road plates driven at each physics step."""
        setup, batch, model, data = self.setup, self.batch, self.model, self.data
        force = forces[:, 0]
        batch.ctrl[self._force_ids] = force
        for substep in range(setup.substeps):
            if substep:
                batch.drive_road()
            mujoco.mj_step(model, data)
        batch.drive_road()
        state = np.stack([batch.qpos[self._body], batch.qpos[self._wheel],
                          batch.qvel[self._body], batch.qvel[self._wheel]])
        diverged = ~(np.abs(state) < DIVERGED_LIMIT).all(axis=0)  # NaN fails too
        if batch.new_warnings():
            diverged[:] = True
            batch.warnings_before = int(data.warning.number.sum())
        frame = self._frame(force)
        return diverged, frame, self._terms(frame, force)

    def _times(self) -> np.ndarray:
        return self.data.time - self._bank.t0()

    # -- the copies ---------------------------------------------------------------------------
    def _start_copies(self, index: np.ndarray, draws: list) -> np.ndarray:
        """Copies ``index`` at rest on their drawn roads, with their drawn plants; their first frames."""
        batch, model = self.batch, self.model
        if len(index) == self.num_envs:
            self.data.time = 0.0  # every copy restarts: the model's clock too (no drift over training)
        now = self.data.time
        changed = False
        for i, (road, plant) in zip(index, draws):
            self._bank.set(i, road, now)
            if plant != self.plants[i]:
                self._set_plant(i, plant)
                changed = True
        if changed:
            mujoco.mj_setConst(model, self._scratch)
        for dofs in (self._body, self._wheel, self._road):
            batch.qpos[dofs[index]] = 0.0
            batch.qvel[dofs[index]] = 0.0
        batch.ctrl[self._force_ids[index]] = 0.0
        batch.drive_road()  # idempotent for the copies that go on
        return self._frame(np.zeros(self.num_envs))[index]

    def _set_plant(self, i: int, plant) -> None:
        prefix = COPY_PREFIX.format(i)
        write_plant(self.model, prefix, plant, self.gravity_m_s2)
        batch, model = self.batch, self.model
        suspension, tyre = model.tendon(prefix + qb.SUSPENSION_TENDON).id, model.tendon(prefix + qb.TYRE_TENDON).id
        batch.suspension_stiffness[i] = model.tendon_stiffness[suspension]
        batch.suspension_damping[i] = model.tendon_damping[suspension]
        batch.suspension_spring_length[i] = model.tendon_lengthspring[suspension, 0]
        batch.tyre_stiffness[i] = model.tendon_stiffness[tyre]
        batch.tyre_damping[i] = model.tendon_damping[tyre]
        batch.tyre_spring_length[i] = model.tendon_lengthspring[tyre, 0]
        batch.body_mass[i] = plant.m1
        self.wheel_mass[i] = plant.m2
        self.plants[i] = plant

    def _frame(self, force: np.ndarray) -> np.ndarray:
        """Every copy's observation (OBSERVATIONS order), (n, 6), at the current state with ``force``."""
        batch = self.batch
        qpos, qvel = batch.qpos, batch.qvel
        y1, y2, w = qpos[self._body], qpos[self._wheel], qpos[self._road]
        v1, v2, vw = qvel[self._body], qvel[self._wheel], qvel[self._road]
        suspension = (-batch.suspension_stiffness * ((y1 - y2) - batch.suspension_spring_length)
                      - batch.suspension_damping * (v1 - v2))
        tyre = -batch.tyre_stiffness * ((y2 - w) - batch.tyre_spring_length) - batch.tyre_damping * (v2 - vw)
        body_acc = (suspension + force) / batch.body_mass - batch.gravity
        wheel_acc = (tyre - suspension - force) / self.wheel_mass - batch.gravity
        return np.stack([y1 - y2, v1 - v2, body_acc, v1, wheel_acc, v2], axis=1)

    def _terms(self, frame: np.ndarray, force: np.ndarray) -> np.ndarray:
        batch = self.batch
        tyre = batch.qpos[self._wheel] - batch.qpos[self._road]
        terms = self.setup.reward_terms(frame[:, 2], frame[:, 0], tyre, force)
        return np.stack([terms[t] for t in REWARD_TERMS])
