"""``BatchedQuarterBusEnv``: N quarter buses in one MjModel as a ``gymnasium.vector.VectorEnv``.

The copies are ``sim.batch.physics``'s (``build_batched_spec``: N attached copies
of models/quarter_bus.xml, no contacts, no constraints, sensors off while
stepping) and are stepped by one ``mj_step``; the road plates are driven over all
copies by ``sim.suite.physics.drive_road_plates``, the function the single bus and
the lean loop call. Each copy has its own episode: its road, its plant (domain
randomisation writes m1 ... c2 into that copy of the compiled model), its start
time and step count, so that copies end and restart independently (autoreset).

Copy i, reset with seed s + i (``reset(seed=s)``) and then autoreset from its own
``np_random``, is ``QuarterBusEnv`` reset with seed s + i and reset without a seed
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

import dataclasses

import mujoco
import numpy as np

from sim.extras import require

require("rl", "gymnasium", "sim.envs")  # first: without the rl extra, one line naming it
from gymnasium.utils import seeding  # noqa: E402
from gymnasium.vector import AutoresetMode, VectorEnv  # noqa: E402
from gymnasium.vector.utils import batch_space  # noqa: E402

from models import quarter_bus as qb  # noqa: E402
from sim.batch.physics import COPY_PREFIX, BatchedBuses, build_batched_spec  # noqa: E402
from sim.envs.quarter import INFO_KEYS, action_space, check_action, observation_space  # noqa: E402
from sim.envs.setup import DIVERGED_LIMIT, REWARD_TERMS, Setup, check_options, write_plant  # noqa: E402
from sim import limits  # noqa: E402
from sim.errors import ConfigError, UserError  # noqa: E402
from sim.roads.profiles import SampledRoad  # noqa: E402
from sim.suite.realism import Realism  # noqa: E402
from sim.suite.tasks import OBSERVATIONS  # noqa: E402

_MAX_COPIES = 65536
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


class BatchedQuarterBusEnv(VectorEnv):
    """``num_envs`` quarter buses stepped together (module text); options as ``QuarterBusEnv``.

    Args:
        num_envs: the number of copies N (>= 1).
        task, **options: as ``sim.envs.quarter.QuarterBusEnv`` (``randomise`` draws each copy's
            plant per episode; the config must ask for an ideal actuator and perfect sensors).
        autoreset_mode: Gymnasium's NEXT_STEP (the default), SAME_STEP or DISABLED.
        max_episode_steps: ignored (``gymnasium.make_vec`` passes the spec's; the episode length
            is ``episode_s``).
    """

    def __init__(self, num_envs: int = 1, task: str = "step", render_mode: str | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, max_episode_steps=None,
                 **options):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or not 1 <= num_envs <= _MAX_COPIES:
            raise UserError(f"num_envs: {num_envs!r} must be an integer in 1..{_MAX_COPIES}")
        if render_mode is not None:
            raise UserError(f"render_mode {render_mode!r}: the batched environment does not render; allowed: None "
                            "(gymnasium.make_vec(..., vectorization_mode='sync', render_mode='rgb_array') renders "
                            "each copy)")
        try:
            autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise UserError(f"autoreset_mode {autoreset_mode!r}: choose one of "
                            f"{', '.join(m.value for m in AutoresetMode)}") from None
        check_options(options)
        self.setup = setup = Setup(task, **options)
        if Realism.from_config(setup.config) is not None:
            raise ConfigError(f"{setup.config.source}: the batched environment runs an ideal actuator and perfect "
                              "sensors (actuator.bandwidth_hz, rate_limit_n_s null, sensors.* 0); "
                              "use vectorization_mode='sync' for sim.suite.realism")
        if setup.nonlinear:
            raise ConfigError(f"{setup.config.source}: nonlinear.{setup.nonlinear[0]} is on: the batched environment "
                              "runs the linear plant, as sim.batch does; use vectorization_mode='sync'")
        n = self.num_envs = num_envs
        columns = setup.steps * setup.substeps + 2
        limits.check(f"episode_s: {setup.episode_s!r} s x num_envs {n}: every copy's road at every physics step "
                     f"({n * columns:,} values)", n * columns * _ROAD_BANK_BYTES, 0.0)
        self.single_observation_space = observation_space(setup)
        self.single_action_space = action_space()
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self.metadata = {"autoreset_mode": autoreset_mode}
        self.render_mode = None
        self.autoreset_mode = autoreset_mode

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
        self.plants = [setup.base_plant] * n
        self._np_randoms: list[np.random.Generator | None] = [None] * n
        self._frames = np.zeros((n, setup.history, len(OBSERVATIONS)))
        self._force = np.zeros(n)
        self._steps = np.zeros(n, dtype=np.int64)
        self._autoreset = np.zeros(n, dtype=bool)
        self._started = False

    # -- Gymnasium API --------------------------------------------------------------------------
    def reset(self, *, seed=None, options=None):
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if options:
            raise UserError(f"reset options {sorted(options)!r}: only reset_mask is taken")
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise UserError(f"seed: {len(seeds)} seeds for {n} environments")
        if mask is None:
            index = np.arange(n)
        else:
            mask = np.asarray(mask, dtype=bool)
            if mask.shape != (n,):
                raise UserError(f"reset_mask must have shape ({n},), got {mask.shape}")
            if not self._started and not mask.all():
                raise UserError("the first reset must reset every environment (reset_mask all true)")
            index = np.flatnonzero(mask)
        for i in index:
            if seeds[i] is not None:
                self._np_randoms[i], _ = seeding.np_random(seeds[i])
        episode_seeds = self._reset_copies(index, [seeds[i] for i in index])
        self._started = True
        self._autoreset[index] = False
        info = self._info(np.zeros(n), np.zeros((len(REWARD_TERMS) + 1, n)))
        info["seed"] = np.zeros(n, dtype=np.int64)
        info["seed"][index] = episode_seeds
        return self._observation(), info

    def step(self, actions):
        if not self._started:
            raise UserError("call reset() before step()")
        setup, batch, n = self.setup, self.batch, self.num_envs
        force = check_action(actions, (n, 1))[:, 0] * setup.force_scale_n
        resetting = self._autoreset.copy()  # NEXT_STEP: these copies restart now, their actions ignored
        force[resetting] = 0.0
        self._force = force
        model, data = self.model, self.data
        batch.ctrl[self._force_ids] = force
        with np.errstate(over="ignore", invalid="ignore"):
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
            self._steps += 1
            frame = self._frame(force)
            terms = self._terms(frame, force)
        diverged &= ~resetting
        reward = terms.sum(axis=0)
        reward[diverged] = -setup.reward.divergence_penalty
        terms[:, diverged] = 0.0
        penalty = np.where(diverged, reward, 0.0)
        frame[diverged] = 0.0
        self._frames = np.roll(self._frames, -1, axis=1)
        self._frames[:, -1] = frame
        self._frames[diverged] = 0.0
        terminated = diverged
        truncated = ~diverged & (self._steps >= setup.steps) & ~resetting
        done = terminated | truncated
        info = self._info(force, np.concatenate([terms, penalty[None]]))
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            if resetting.any():
                index = np.flatnonzero(resetting)
                self._reset_copies(index, [None] * len(index))
                reward[resetting] = 0.0
                for key in INFO_KEYS:
                    info[key][resetting] = 0.0
            self._autoreset = done
        elif self.autoreset_mode == AutoresetMode.SAME_STEP and done.any():
            observation = self._observation()
            final_obs, final_info = np.full(n, None, dtype=object), np.full(n, None, dtype=object)
            for i in np.flatnonzero(done):
                final_obs[i] = observation[i]
                final_info[i] = {key: info[key][i] for key in INFO_KEYS}
            info["final_obs"], info["_final_obs"] = final_obs, done.copy()
            info["final_info"] = final_info
            info["_final_info"] = done.copy()
            index = np.flatnonzero(done)
            self._reset_copies(index, [None] * len(index))
        elif self.autoreset_mode == AutoresetMode.DISABLED:
            self._autoreset = done  # stepping them again is the caller's error (reset with reset_mask)
        return self._observation(), reward, terminated, truncated, info

    # -- the copies ---------------------------------------------------------------------------
    def _reset_copies(self, index: np.ndarray, seeds: list) -> list[int]:
        """Starts a new episode in each copy of ``index``: its draws, its plant, at rest on its road."""
        setup, batch, model = self.setup, self.batch, self.model
        if len(index) == self.num_envs:
            self.data.time = 0.0  # every copy restarts: the model's clock too (no drift over training)
        now = self.data.time
        changed = False
        episode_seeds = []
        for i, seed in zip(index, seeds):
            if seed is None:
                if self._np_randoms[i] is None:
                    self._np_randoms[i], _ = seeding.np_random()
                seed = int(self._np_randoms[i].integers(2**32))
            episode_seeds.append(seed)
            random = np.random.RandomState(seed)
            road, plant = setup.draw(random)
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
        self._force[index] = 0.0
        self._steps[index] = 0
        batch.drive_road()  # idempotent for the copies that go on
        force = np.zeros(self.num_envs)
        frame = self._frame(force)
        self._frames[index] = frame[index][:, None, :]
        return episode_seeds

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

    def _observation(self) -> np.ndarray:
        return self._frames.reshape(self.num_envs, -1).astype(np.float32)

    def _info(self, force: np.ndarray, terms: np.ndarray) -> dict:
        info = {f"reward_{t}": terms[j].copy() for j, t in enumerate(REWARD_TERMS)}
        info["reward_divergence"] = terms[len(REWARD_TERMS)].copy()
        info["force_n"] = np.array(force, dtype=float)
        info["time_s"] = self.data.time - self._bank.t0()
        for key in INFO_KEYS:
            info[f"_{key}"] = np.ones(self.num_envs, dtype=bool)
        return info

    def close_extras(self, **kwargs):
        pass
