"""``BatchedVehicleEnv``: N copies of one vehicle (quarter, half or full bus) in one MjModel as a
``gymnasium.vector.VectorEnv``, the vector entry point of every id (``quarter_bus/*-v0``, ``half_bus/*-v0``,
``full_bus/*-v0``).

The bookkeeping of the copies (seeds, autoreset, rewards) is ``sim.envs.copies.CopiesEnv``'s. The
copies are ``sim.batch.copies``'s (the quarter bus's ``build_batched_spec``, the bus's
``build_batched_model``): copy i's qpos, qvel, qacc, ctrl and sensordata are the i-th equal block of
the model's (``check_blocks``), so that every read and write is one numpy operation on (copies,
block) views at the single vehicle's own addresses (``sim.suite.layout.StationLayout``), whatever
the number of stations. One policy period is the single environment's step: the road plates driven
before every physics step and after the last (``sim.suite.layout.drive_road_plates``'s operations,
on every plate at once), one ``mj_step`` of all copies per physics step (sensors off: they feed
nothing back; the first of a period skips the position and velocity stages that the last observation's
forward computed at the same state, ``_step_forwarded``), then ``mj_forward`` with the sensors on, and the
observation read from
(qpos, qvel, qacc, sensordata) through the layout's gather (``StationLayout.observation_table``):
the single environment's reads, the same operations. Where compiled code can call MuJoCo
(``sim.envs.compiled_period.mujoco_functions``), the whole env step runs as two compiled calls around
that ``mj_forward`` (``sim.envs.compiled_step``): the action's check, clip and forces with the period's
physics (forces, drives, physics steps, clocks: ``compiled_period.period``), then the frames' gather with the
divergence bound, the reward's terms and the step's bookkeeping (reward, penalty, history, termination,
truncation, info, the float32 observation); ``compiled_period = False`` on an instance runs the numpy step
(``CopiesEnv._core_python``) and period, the same numbers bit for bit: tests/test_envs_compiled.py.

Each copy has its own episode: its road (``sim.envs.road_bank``: tabulated at its physics steps
when its episode starts), its plant (the quarter bus's domain randomisation writes m1 ... c2 into
that copy of the compiled model; the bus takes its plant from the config), its clock and step
count, so that copies end and restart independently (autoreset). Copy i after ``reset(seed=s)``
is ``VehicleEnv`` after ``reset(seed=s + i)``, and its autoresets are that environment's
``reset()``: the same draws of road and plant, the same physics to rounding (the road's values at
k h against its scalar ``at`` at the accumulated clock: a few ulps; tests/test_envs_vector.py).

A MuJoCo warning belongs to the whole model: every copy then terminates as diverged (never seen
with a bounded actuator).
"""

from __future__ import annotations

import mujoco
import numpy as np

from sim.extras import require

require("rl", "gymnasium", "sim.envs")  # first: without the rl extra, one line naming it
from gymnasium.vector import AutoresetMode  # noqa: E402

from models import quarter_bus as qb  # noqa: E402
from models.builder import element_name  # noqa: E402
from sim import limits  # noqa: E402
from sim.batch.copies import COPY_PREFIX, build_batched_model, build_batched_spec, check_blocks  # noqa: E402
from sim.envs import compiled_period, compiled_step  # noqa: E402
from sim.envs.copies import CopiesEnv, check_batchable, vector_arguments  # noqa: E402
from sim.envs.quarter import INFO_KEYS, check_action  # noqa: E402
from sim.envs.road_bank import BYTES_PER_VALUE, RoadBank  # noqa: E402
from sim.envs.setup import DIVERGED_LIMIT, REWARD_TERMS, Setup, check_options, write_plant  # noqa: E402
from sim.envs.steppers import check_no_preview  # noqa: E402
from sim.suite.tasks import load  # noqa: E402

_SENSOR_BIT = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
_VELOCITY_STAGE = int(mujoco.mjtStage.mjSTAGE_VEL)


def _batched_model(setup: Setup, n: int) -> mujoco.MjModel:
    """N copies of ``setup``'s vehicle in one compiled model (``sim.batch.copies``); the quarter bus's copies
    are compiled from its plant, so that domain randomisation writes each copy's own into it."""
    simulation = setup.config.simulation
    if setup.vehicle == "quarter_bus":
        return build_batched_spec([setup.base_plant] * n, simulation.timestep_s, simulation.integrator,
                                  qb.STANDARD_GRAVITY_M_S2).compile()
    return build_batched_model([setup.config] * n, setup.vehicle)


def _step_forwarded(model: mujoco.MjModel, data: mujoco.MjData, warnings: np.ndarray) -> None:
    """``mj_step`` (RK4) of a state whose positions and velocities are already forwarded: the observation's
    ``mj_forward`` of the last env step (or of a copy's start) ran at this qpos and qvel, and the drive since
    rewrote them with the same numbers, so only the new forces' stages are left (``mj_forwardSkip`` from
    mjSTAGE_VEL). ``mj_step``'s own sequence otherwise (checks, forward, check, integrator): the same
    numbers, without its position and velocity stages a second time (2 % of an env step). RK4 only (the
    config's integrator; another steps with mj_step)."""
    before = int(warnings.sum())
    mujoco.mj_checkPos(model, data)
    mujoco.mj_checkVel(model, data)
    if int(warnings.sum()) == before:
        mujoco.mj_forwardSkip(model, data, _VELOCITY_STAGE, 1)  # sensors off, as mj_step's forward with them off
    else:  # a bad state was reset (a warning: every copy ends as diverged): forwarded from scratch, as mj_step
        mujoco.mj_forward(model, data)
    mujoco.mj_checkAcc(model, data)
    mujoco.mj_RungeKutta(model, data, 4)


# The compiled step holds the MjModel's and MjData's addresses (and views of their memory) from the build: a
# copy or an unpickled env would step the original's memory, or freed memory once the original is gone.
_NO_COPY = ("a batched vector env cannot be copied or pickled (its compiled step holds MuJoCo's memory "
            "addresses); make another with gymnasium.make_vec(id, num_envs=N, vectorization_mode='vector_entry_point')")


class BatchedVehicleEnv(CopiesEnv):
    """``num_envs`` copies of ``vehicle`` stepped together (module text); options as ``VehicleEnv``.

    Args:
        num_envs: the number of copies N (>= 1).
        task, vehicle, **options: as ``sim.envs.quarter.VehicleEnv`` (the config must ask for an ideal
            actuator, perfect sensors and the linear plant; the bus's also for no road preview).
        autoreset_mode: Gymnasium's NEXT_STEP (the default), SAME_STEP or DISABLED.
        max_episode_steps: ignored (``gymnasium.make_vec`` passes the spec's; the episode length is ``episode_s``).
    """

    def __init__(self, num_envs: int = 1, task: str = "step", vehicle: str = "quarter_bus",
                 render_mode: str | None = None, autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 max_episode_steps=None, **options):
        autoreset_mode = vector_arguments(num_envs, render_mode, autoreset_mode)
        check_options(options)
        setup = Setup(task, vehicle=vehicle, **options)
        check_batchable(setup)
        single = load(setup.vehicle, "step", {"config": setup.config, "random": 0})
        self.layout = layout = single.physics.layout
        if not layout.direct:  # as the single environment (sim.envs.steppers)
            check_no_preview(single, setup)
        n, stations = num_envs, layout.n
        columns = setup.steps * setup.substeps + 2  # every physics step of an episode and the one ahead
        limits.check(f"episode_s: {setup.episode_s!r} s x num_envs {n}: every copy's road at every physics step "
                     f"({n * columns * stations:,} values)", n * columns * stations * BYTES_PER_VALUE, 0.0)
        self._init_copies(n, setup, autoreset_mode)
        self.model = model = _batched_model(setup, n)
        one = single.physics.model.ptr
        compiled_period.check_dofs(one)
        for i in range(n):
            check_blocks(model, one, i)
        model.opt.disableflags = int(model.opt.disableflags) | _SENSOR_BIT  # on only for the observation's forward
        self.data = data = mujoco.MjData(model)
        self._scratch = None  # an MjData for mj_setConst, made when a plant is first written
        nq = one.nq
        self._qpos, self._qvel, self._qacc = (a.reshape(n, nq) for a in (data.qpos, data.qvel, data.qacc))
        self._ctrl, self._act = data.ctrl.reshape(n, one.nu), data.act.reshape(n, one.na)
        self._sensordata = data.sensordata.reshape(n, one.nsensordata)
        rest = one.key("rest")
        self._rest = (rest.qpos.copy(), rest.qvel.copy(), rest.act.copy())
        # The observation's source, each copy's (qpos, qvel, qacc, sensordata, 0, 1) (StationLayout._gather).
        self._sources = np.empty((n, 3 * nq + one.nsensordata + 2))
        self._sources[:, -2:] = (0.0, 1.0)
        self._blocks = [(self._sources[:, k * nq:(k + 1) * nq], a) for k, a in enumerate(
            (self._qpos, self._qvel, self._qacc))] + [(self._sources[:, 3 * nq:-2], self._sensordata)]
        # Each copy's tyres (their constants change with a written plant) and road plates' masses.
        self._tyres = np.array([[model.tendon(COPY_PREFIX.format(i) + element_name(s, qb.TYRE_TENDON)).id
                                 for s in layout.stations] for i in range(n)])
        self._tyre_length, self._minus_tyre_stiffness, self._tyre_damping = (np.zeros(self._tyres.shape)
                                                                             for _ in range(3))
        self._read_tyres(np.arange(n))
        self._road_mass = np.tile(layout.road_mass, (n, 1))
        self._drive_buffers = np.empty((2, n, stations))  # _drive's tyre force and damping
        self._terms_buffer = np.empty((len(REWARD_TERMS), n, stations))  # _terms' stations' terms
        plates = ((self._qpos, layout.road_dof), (self._qvel, layout.road_dof), (self._qpos, layout.wheel_dof),
                  (self._qvel, layout.wheel_dof), (self._ctrl, layout.road_actuator))
        # (copies, stations) views of each plate's and wheel's qpos, qvel and its drive's ctrl (evenly spaced
        # addresses, every vehicle's: sim.suite.layout._index's slices); None: _drive indexes each time.
        self._plate_views = (tuple(array[:, index] for array, index in plates)
                             if all(isinstance(index, slice) for _, index in plates) else None)
        self.gravity_m_s2 = -float(model.opt.gravity[2])
        self._bank = RoadBank(n, columns, stations, float(model.opt.timestep))
        self._h = float(model.opt.timestep)
        self._time = np.zeros(n)  # each copy's episode time, s, advanced as MuJoCo advances its own
        s = stations
        self._body_acc, self._deflection = slice(2 * s, 3 * s), slice(0, s)  # the frame's columns (OBSERVATIONS)
        self._warnings = data.warning.number  # a live view
        self._rk4 = int(model.opt.integrator) == int(mujoco.mjtIntegrator.mjINT_RK4)  # _step_forwarded's
        self._warnings_seen = np.zeros(1, dtype=np.int64)  # the warnings counted so far (every copy diverged)
        # The compiled period's arguments (sim.envs.compiled_period); compiled_period False: the Python period.
        self._mj = compiled_period.mujoco_functions()
        self._disable_flags = compiled_step.disable_flags(model)  # for the observation's forward, compiled
        self.compiled_period = self._mj is not None and self._disable_flags is not None
        if self.compiled_period:
            self._period_addresses = tuple(compiled_period.copy_addresses(np.arange(size)[index], n, size) for
                                           index, size in ((layout.force_actuator, one.nu), (layout.road_dof, nq),
                                                           (layout.wheel_dof, nq), (layout.road_actuator, one.nu)))
            a, b, x, c, y = layout._obs_gather  # noqa: SLF001 - observation_table's, as sim.batch.body_copies
            self._frame_gather = (*(np.ascontiguousarray(v, dtype=np.int64) for v in (a, b)), np.asarray(x, float),
                                  np.ascontiguousarray(c, dtype=np.int64), np.asarray(y, float))
            reward = setup.reward  # each term's weight and reference, REWARD_TERMS' order (Setup.reward_terms)
            self._reward_scales = (np.array([getattr(reward, t) for t in REWARD_TERMS], dtype=float), np.array(
                [reward.acc_ref_m_s2, reward.travel_ref_m, reward.tyre_ref_m, reward.force_ref_n], dtype=float))
            self._period_tyres = tuple(a.reshape(-1) for a in (self._tyre_length, self._minus_tyre_stiffness,
                                                               self._tyre_damping, self._road_mass))
            self._step_arguments(len(a))

    def __deepcopy__(self, memo):
        raise TypeError(_NO_COPY)

    def __reduce_ex__(self, protocol):
        raise TypeError(_NO_COPY)

    def _step_arguments(self, entries: int) -> None:
        """``_core``'s compiled calls' arguments that stay (arrays written in place), built once."""
        setup, n, bank, data, one_q = self.setup, self.num_envs, self._bank, self.data, self._qpos.shape[1]
        force_actuator, road_dof, wheel_dof, road_actuator = self._period_addresses
        # the force, frame, diverged copies and (one station) reward terms of a step, rewritten every step
        self._force_now, frame, diverged = np.zeros((n, self._stations)), np.empty((n, entries)), np.empty(n, bool)
        self._terms_now = np.empty((len(REWARD_TERMS), n))
        self._advance_arguments = (
            setup.force_scale_n, not setup.actions.body, self._force_now, self._mj, self.model._address,  # noqa: SLF001
            data._address, force_actuator, setup.substeps, self._rk4, self._h, self._time, bank.heights,  # noqa: SLF001
            bank.rates, bank.drives, bank.stride, bank.last_entries(), road_dof, wheel_dof, road_actuator,
            *self._period_tyres, data.qpos, data.qvel, data.ctrl, self._warnings, self._disable_flags, _SENSOR_BIT)
        self._observe_arguments = (
            frame, *self._frame_gather, one_q, self._sensordata.shape[1], data.qpos, data.qvel, data.qacc,
            data.sensordata, DIVERGED_LIMIT, diverged, self._warnings, self._warnings_seen, self._terms_buffer,
            self._body_acc.start, self._deflection.start, wheel_dof, road_dof, self._force_now, *self._reward_scales,
            self._terms_now)
        self._settle_arguments = (setup.reward.divergence_penalty, self._steps, setup.steps, self._frames)
        # compiled_step.whole's: advance's, then observe's and settle's not among them
        self._whole_arguments = (*self._advance_arguments, frame, *self._frame_gather, one_q, self._sensordata.shape[1],
                                 data.qacc, data.sensordata, DIVERGED_LIMIT, diverged, self._warnings_seen,
                                 self._terms_buffer, self._body_acc.start, self._deflection.start,
                                 *self._reward_scales, self._terms_now, *self._settle_arguments)
        self._info_rows = (*(f"reward_{t}" for t in REWARD_TERMS), "reward_divergence")
        self._present_keys = tuple(f"_{key}" for key in INFO_KEYS)

    # -- CopiesEnv's physics --------------------------------------------------------------------
    def _advance(self, forces: np.ndarray):
        """Every copy one policy period on: the forces held, the road plates driven at each physics step (the
        Python period, ``compiled_period = False``; else ``_core_compiled`` runs the whole step)."""
        limit, data = DIVERGED_LIMIT, self.data
        self._period_python(forces)
        self._forward()
        if np.abs(data.qpos).max() < limit and np.abs(data.qvel).max() < limit:  # a NaN fails it
            diverged = np.zeros(self.num_envs, dtype=bool)
        else:  # then per copy
            diverged = ~((np.abs(self._qpos) < limit).all(axis=1) & (np.abs(self._qvel) < limit).all(axis=1))
        warnings = int(self._warnings.sum())
        if warnings > self._warnings_seen[0]:
            diverged[:] = True
            self._warnings_seen[0] = warnings
        frames = self._read_frames()
        return diverged, frames, self._terms(frames, forces)

    def _period_python(self, forces: np.ndarray) -> None:
        """The period's physics, up to the plates driven for the observation (``sim.envs.compiled_period``)."""
        model, data = self.model, self.data
        self._ctrl[:, self.layout.force_actuator] = forces
        for step in range(self.setup.substeps):
            self._drive()
            if step or not self._rk4:
                mujoco.mj_step(model, data)
            else:
                _step_forwarded(model, data, self._warnings)
            self._time += self._h
            self._bank.advance()
        self._drive()

    def _core(self, actions, resetting: np.ndarray):
        """``CopiesEnv._core`` in compiled calls around the observation's ``mj_forward`` (``sim.envs.compiled_step``),
        where compiled code can call MuJoCo; else in numpy (the same numbers)."""
        if not self.compiled_period:
            return self._core_python(actions, resetting)
        setup, n = self.setup, self.num_envs
        values, shape = np.asarray(actions, dtype=np.float64), (n, setup.actions.size)
        if values.size != n * setup.actions.size:
            check_action(actions, shape)  # its error
        values = values.reshape(shape)
        if setup.actions.body:  # the body's forces to the corners (sim.envs.actions), in numpy
            values = setup.actions.forces(check_action(actions, shape))
        # info: the reward's terms, the divergence's, the time, then the reward; flags: terminated, truncated,
        # done, then the info's presence (True)
        info_block, flags = np.empty((len(REWARD_TERMS) + 3, n)), np.ones((3 + len(INFO_KEYS), n), dtype=bool)
        force_n = np.empty((n, self._stations))
        observation = np.empty((n, setup.observation_size), dtype=np.float32)
        next_step = self.autoreset_mode == AutoresetMode.NEXT_STEP
        if self._stations == 1:  # one call
            code = compiled_step.whole(values, resetting, self._bank.entries(), next_step, info_block, force_n, flags,
                                       observation, *self._whole_arguments)
            if code < 0:
                check_action(actions, shape)  # its error: a value is not finite (nothing was written)
            any_resetting = code > 0
            self._bank.moved(setup.substeps)
        else:  # the stations' mean between two calls, numpy's (its summation order and zeros' signs)
            if not compiled_step.advance(values, resetting, self._bank.entries(), *self._advance_arguments):
                check_action(actions, shape)
            self._bank.moved(setup.substeps)
            compiled_step.observe(*self._observe_arguments)
            with np.errstate(over="ignore", invalid="ignore"):
                terms = self._terms_buffer.mean(axis=2)
            any_resetting = compiled_step.settle(
                terms, self._observe_arguments[13], resetting, next_step, *self._settle_arguments,
                self._observe_arguments[0], self._force_now, self._time, info_block, force_n, flags, observation)
        self._force = self._force_now
        info = dict(zip(self._info_rows, info_block))
        info["force_n"] = force_n.reshape(n) if self._stations == 1 else force_n
        info["time_s"] = info_block[-2]
        info.update(zip(self._present_keys, flags[3:]))
        return observation, info_block[-1], flags[0], flags[1], flags[2], info, any_resetting

    def _times(self) -> np.ndarray:
        return self._time.copy()

    # -- the copies ---------------------------------------------------------------------------
    def _start_copies(self, index: np.ndarray, draws: list) -> np.ndarray:
        """Copies ``index`` at rest on their drawn roads, with their drawn plants; their first frames."""
        changed = []
        self._bank.set_many(index, [road for road, _ in draws])
        for i, (_, plant) in zip(index, draws):
            if plant != self.plants[i]:  # the quarter bus's randomised plant (the bus's is the config's)
                write_plant(self.model, COPY_PREFIX.format(i), plant, self.gravity_m_s2)
                self.plants[i] = plant
                changed.append(i)
        if changed:
            if self._scratch is None:
                self._scratch = mujoco.MjData(self.model)
            mujoco.mj_setConst(self.model, self._scratch)
            self._read_tyres(np.array(changed))
        qpos, qvel, act = self._rest
        self._qpos[index], self._qvel[index], self._act[index] = qpos, qvel, act
        self._ctrl[index] = 0.0
        self._time[index] = 0.0
        self._drive()  # idempotent for the copies that go on
        self._forward()
        return self._read_frames()[index]

    def _read_tyres(self, copies: np.ndarray) -> None:
        """The tyre tendons' constants of ``copies`` from the model (each (n, stations) row)."""
        model, tyres = self.model, self._tyres[copies]
        self._tyre_length[copies] = model.tendon_lengthspring[tyres, 0]
        self._minus_tyre_stiffness[copies] = -model.tendon_stiffness[tyres]  # -k2 x stretch, as drive_road_plates
        self._tyre_damping[copies] = model.tendon_damping[tyres]

    def _drive(self) -> None:
        """``drive_road_plates`` of every plate of every copy: W, W' at the copy's step, and the drive that
        reaches the next step's W while cancelling the tyre's reaction (its operations, in its order; a
        product's and a sum's operands may be swapped, which IEEE arithmetic gives the same)."""
        height, rate, drive = self._bank.now()
        force, damping = self._drive_buffers
        if self._plate_views is None:  # addresses not evenly spaced: numpy's fancy indexing, copies
            layout, qpos, qvel = self.layout, self._qpos, self._qvel
            qpos[:, layout.road_dof], qvel[:, layout.road_dof] = height, rate
            wheel, wheel_rate, ctrl = qpos[:, layout.wheel_dof], qvel[:, layout.wheel_dof], force
        else:
            road, road_rate, wheel, wheel_rate, ctrl = self._plate_views
            road[...], road_rate[...] = height, rate
        np.subtract(wheel, height, out=force)
        force -= self._tyre_length  # the tendon's stretch
        force *= self._minus_tyre_stiffness
        np.subtract(wheel_rate, rate, out=damping)
        damping *= self._tyre_damping
        force -= damping
        force /= self._road_mass
        np.add(force, drive, out=ctrl)
        if self._plate_views is None:
            self._ctrl[:, self.layout.road_actuator] = ctrl

    def _forward(self) -> None:
        """``mj_forward`` with the sensors computed (they are off while stepping)."""
        model = self.model
        flags = int(model.opt.disableflags)
        model.opt.disableflags = flags & ~_SENSOR_BIT
        try:
            mujoco.mj_forward(model, self.data)
        finally:
            model.opt.disableflags = flags

    def _read_frames(self) -> np.ndarray:
        """Every copy's frame (``Setup.observation_names`` order), (n, names), at the forwarded state."""
        for target, source in self._blocks:
            target[...] = source
        return self.layout.observation_table(self._sources)

    def _terms(self, frames: np.ndarray, forces: np.ndarray) -> np.ndarray:
        """The reward's terms of every copy, (terms, n): each the mean of its stations' (sim.envs.setup)."""
        layout = self.layout
        tyre = self._qpos[:, layout.wheel_dof] - self._qpos[:, layout.road_dof]
        terms = self.setup.reward_terms(frames[:, self._body_acc], frames[:, self._deflection], tyre, forces)
        stacked = self._terms_buffer
        for j, t in enumerate(REWARD_TERMS):
            stacked[j] = terms[t]
        return stacked.mean(axis=2)


# The names of the two environments this one replaces: the quarter bus's (its vehicle by default), and the
# half and full bus's (the full bus by default).
BatchedQuarterBusEnv = BatchedVehicleEnv


class BatchedBusEnv(BatchedVehicleEnv):
    """``BatchedVehicleEnv`` of the full bus by default (its old name for the half and full bus)."""

    def __init__(self, num_envs: int = 1, task: str = "step", vehicle: str = "full_bus", **options):
        super().__init__(num_envs, task, vehicle, **options)
