"""One episode of the lean loop compiled whole: ``sim.run``'s episode in one numba call.

``sim.suite.fast_episode.EpisodeLoop`` spends most of a step in Python around a few microseconds
of MuJoCo (the controller's call, ``actuate``, the road drive, the trace's copy). For a run the
compiled batched loop would take (``sim.batch.eligibility.plant_reason``, the config's half of its
``batch_reason``, and a law of ``sim.batch.compiled_laws``: ``plan``), ``run`` runs the same episode
on the lean loop's own environment (its model and data, reset as the lean loop resets them) in one
compiled call, which fills the lean loop's trace sources; ``EpisodeLoop.trace`` and the metrics are
then the lean loop's own:

- the quarter bus, ``_quarter_episode``: ``EpisodeLoop.step`` compiled. The observation is read
  as ``StationLayout.reader`` reads it (the sensors, the accelerometers less gravity, the two
  velocities: copies, no arithmetic), the force bounded as ``actuate`` bounds it, then under RK4
  the acceleration stage (its sensors when the trace records them), the trace row (qpos, qvel,
  sensordata, force, time), the checks and ``mj_RungeKutta``; any other integrator
  ``mj_forward`` (when recording) and ``mj_step``; the other physics steps, the drive and
  ``mj_forward``;
- the half and full bus: ``sim.batch.compiled_loop.run_body`` on one copy, the episode's own
  environment (it is the lean loop's step already).

The same IEEE operations in the same order, so the trace and metrics are the lean loop's bit for
bit, but for the linear state-space laws (lqr, preview_lqr, hinf, h2, full_lqr, the modal and
roll skyhooks), whose matrix products round otherwise (``sim.batch.linear_law``; measured within 4e-13
relative, the bus seats' MSDV within 3.3e-10, and figures that are zero but for rounding not at all: docs/batch.md). A non-finite force, a MuJoCo warning or a clock that did not run as the road table
assumed stops the compiled call (``run`` returns the reason), and the caller runs the episode
again in the Python loop, whose result (its failure and message) is the one of record (its times
both tries'). The nn's and nn_coupled's networks are handed back to the controller as the Python
loop leaves them, and mpc's period state (its counts, last plan, estimate: ``sim.batch.mpc_law``; a bus's
corner mpcs of one design run as one law, a state column per corner), and full_mpc's (its period and
estimator state: ``sim.batch.full_mpc_law``). Not recording, the trace
sources are one row, overwritten each step. A model with nq != nv keeps the Python loop (the trace rows and the plates read qvel at qpos's addresses).
Tests: tests/test_compiled_episode.py, tests/test_compiled_episode_nn_coupled.py, tests/test_compiled_episode_mpc.py,
tests/test_compiled_episode_full_mpc.py.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from controllers.numba_cache import cached_njit
from sim.batch import compiled_loop, full_mpc_law, mpc_law, nn_coupled_law, nn_law
from sim.batch.compiled_laws import (DAMPERS, FULL_MPC, LINEAR, MPC, NN, NN_COUPLED, PASSIVE, PID, RL, RL_COUPLED, SEMI_ACTIVE,
                                     VEHICLE, for_law, law, law_and_reason, memory_for)
from sim.batch.compiled_loop import DONE, NON_FINITE_FORCE, WARNING, drive_plates, road_tables
from sim.batch.eligibility import Fallback, dofs_reason, plant_reason
from sim.batch.loop_kernels import clip
from sim.batch.mujoco_calls import (CHECK_ACC, CHECK_POS, CHECK_VEL, FORWARD, FORWARD_SKIP, RUNGE_KUTTA, STEP,
                                     VELOCITY_STAGE, call_model_data, call_model_data_int, call_model_data_int_int)

_STOPS = {NON_FINITE_FORCE: "a non-finite force", WARNING: "a MuJoCo warning"}
# The laws run here; any other keeps the Python loop. The nn's networks are handed back (training carries them
# on); the PID's integral and a linear law's state are not (``reset`` starts every episode afresh).
_RUNS = (PASSIVE, PID, DAMPERS, LINEAR, VEHICLE, SEMI_ACTIVE, NN, RL, RL_COUPLED)
_RUNS += (NN_COUPLED,)  # nn_coupled's network, handed back as the nn's (its kernel and components)
_RUNS += (MPC,)  # mpc's period state (its counts, last plan, estimator), handed back
_RUNS += (FULL_MPC,)  # full_mpc's period and estimator state, handed back as mpc's
_WHOLE_VEHICLE = (VEHICLE, RL_COUPLED)  # a bus's whole-vehicle laws (they read the body too)


@dataclass
class Plan:
    """What ``run`` runs: the law (``compiled_laws.law_of``'s (code, parameters)) of ``target`` (the
    controller, or a ``Decoupled`` bus's one vectorised controller), its own force limit."""

    law: tuple
    target: object
    controller_limit: float | None
    stations: tuple = ()  # an mpc's: the controllers whose state ``memory``'s columns are (handed back)


def plan(config, name: str, controller, loop) -> tuple[Plan | None, str]:
    """(the plan, or None for the Python loop; why, in words) of ``controller`` (registered as ``name``)
    on ``loop`` (a reset ``EpisodeLoop``): the compiled batched loop's eligibility, for one run."""
    from controllers.base import Controller
    from controllers.decoupled import Decoupled

    # The batch's eligibility: the config's part as it is; a controller's, that its law is compiled in its
    # library form (law_and_reason, below: the batch's vectorised call is no matter here).
    reason = plant_reason(config)
    if reason is not None:
        return None, reason
    if loop.realism is not None or loop.preview is not None or loop.semi_active is not None:
        return None, "realism, a road-preview sensor or a semi-active damper"
    if not loop.layout.direct and not loop.rk4:  # config.run.vehicle may not be this episode's vehicle
        return None, f"integrator {config.simulation.integrator} (the bus's compiled loop is RK4)"
    target = controller
    if isinstance(controller, Decoupled):
        if type(controller).__call__ is not Decoupled.__call__ or \
                type(controller).corner_forces is not Decoupled.corner_forces:
            return None, f"{type(controller).__name__}: its own __call__ or corner_forces"
        if not controller.vectorised and not _one_mpc_law(controller.controllers):
            return None, f"{name}: one controller per corner (not vectorised)"
        target = controller.controllers[0]
    if not isinstance(target, Controller):  # a wrapper of the user's (a recorder, a spy): its own call
        return None, f"{type(target).__name__}: not a controllers.base.Controller"
    found, reason = law_and_reason(target)
    if found is None:
        return None, reason
    if found[0] not in _RUNS:  # a law whose state this module does not hand back (a network it does not know)
        return None, f"{name}: {reason}, which the compiled episode does not run"
    # A VEHICLE or RL_COUPLED law is the half or full bus's own controller's, any other a station's (a Decoupled
    # bus's corner controller, or the quarter bus's); nn_coupled's and full_mpc's are the controller's own on every
    # vehicle (the quarter bus's behind controllers.one_station).
    bus_own = target is controller and not loop.layout.direct
    if not (target is controller if found[0] in (NN_COUPLED, FULL_MPC) else (found[0] in _WHOLE_VEHICLE) == bus_own):
        return None, f"{name}: {reason} is not a law of this vehicle's loop"
    if dofs_reason(loop.model) is not None:  # the trace rows, the plates and the gathers read qvel at qpos's addresses
        return None, dofs_reason(loop.model)
    if compiled_loop.mujoco_functions() is None:
        return None, "MuJoCo's C functions not found in the bindings' library"
    stations = (tuple(controller.controllers) if isinstance(controller, Decoupled) else (target,)) \
        if found[0] == MPC else ()
    return Plan(found, target, getattr(target, "force_limit_n", None), stations), reason


def _one_mpc_law(corners) -> bool:
    """Whether a bus's corner controllers (one per corner) are mpcs of one compiled law and one force limit:
    ``sim.batch.mpc_law`` then runs them as one law, a state column per corner."""
    laws = [law_and_reason(corner)[0] for corner in corners]
    return all(found is not None and found[0] == MPC and np.array_equal(found[1], laws[0][1]) for found in laws) \
        and len({getattr(corner, "force_limit_n", None) for corner in corners}) == 1


def run(loop, the_plan: Plan, steps: int, record: bool) -> str | None:
    """Runs the episode of ``loop`` (reset, not stepped) as ``the_plan`` says, filling its trace sources
    (``EpisodeLoop.adopt_sources``; with ``record`` False one row, not adopted) and handing the nn's and
    nn_coupled's networks back to the controller; returns None, or why the compiled call stopped (the
    caller then runs the episode again in the Python loop)."""
    memory = memory_for(the_plan.law, 1, len(loop.corners))
    try:
        if loop.layout.direct:
            status, rows, sources = _run_quarter(loop, the_plan, memory, steps, record)
        else:
            status, rows, sources = _run_bus(loop, the_plan, memory, steps, record)
    except Fallback as stop:
        return str(stop)
    if status != DONE:
        return _STOPS[status] + ("" if rows is None else f" at control step {rows}")
    if record:
        loop.adopt_sources(sources, rows)
    if the_plan.law[0] == NN:
        if loop.layout.direct:
            nn_law.hand_back_one(the_plan.target, the_plan.law[1], memory)
        else:  # the corners' networks, as the vectorised controller's batch (sim.batch.body_copies)
            nn_law.hand_back(the_plan.target, the_plan.law[1], memory)
    elif the_plan.law[0] == NN_COUPLED:  # the one copy's network: the controller's kernel and components
        nn_coupled_law.hand_back(the_plan.target, the_plan.law[1], memory)
    elif the_plan.law[0] == MPC:  # each station's counts of metrics.json, its last plan, its estimate
        for column, station in enumerate(the_plan.stations):
            mpc_law.hand_back(station, memory[:, column])
    elif the_plan.law[0] == FULL_MPC:  # its counts of metrics.json, its last plan, its estimators
        full_mpc_law.hand_back(the_plan.target, memory[:, 0])
    return None


def _limit(value) -> float:
    return np.nan if value is None else float(value)


def _run_quarter(loop, the_plan: Plan, memory, steps: int, record: bool):
    model, data, layout = loop.model, loop.data, loop.layout
    h = model.opt.timestep
    times, heights, rates, ahead = road_tables([[loop.road]], data.time, h, steps * loop.n_sub_steps)
    road_dof, wheel_dof, actuator, *tyre = layout._plates[0]  # noqa: SLF001 - the layout's one plate
    deflection, rate, body_acc, wheel_acc = layout._sensors  # noqa: SLF001 - what its reader reads
    reads = np.array([deflection, rate, body_acc, loop.body_dof, wheel_acc, loop.wheel_dof], dtype=np.int64)
    sources = np.empty((max(steps, 1) if record else 1, layout.trace_source_width))  # not recording: one row
    sources[:, -2:] = (0.0, 1.0)
    code, gains = the_plan.law
    status, rows = for_law(_quarter_episode, code)(  # the kernel with the law's family alone compiled in
        compiled_loop.mujoco_functions(), model._address, data._address, code, gains, memory,  # noqa: SLF001
        _limit(the_plan.controller_limit), _limit(loop.force_limit), steps, loop.n_sub_steps, h,
        loop.rk4, loop.skip_sensors, record, heights, rates, ahead,
        np.array([road_dof, wheel_dof, actuator], dtype=np.int64), np.array(tyre, dtype=float),
        int(np.arange(model.nu)[layout.force_actuator][0]), reads, layout.gravity,
        data.qpos, data.qvel, data.sensordata, data.ctrl, times, data.warning.number, loop.warnings_before,
        sources)
    if status == DONE and data.time != times[-1]:
        raise Fallback(f"data.time {data.time!r} after the episode, the road table has {times[-1]!r}")
    return status, rows, sources


@cached_njit
def _quarter_episode(mj, model_ptr, data_ptr, code, gains, memory, controller_limit, force_limit, steps, sub_steps, h,
                     rk4, skip_sensors, record, heights, rates, ahead, plate, tyre, force_adr, reads, gravity, qpos,
                     qvel, sensordata, ctrl, times, warning_counts, warnings_before, sources):  # pragma: no cover
    """``EpisodeLoop.step`` of the quarter bus, ``steps`` times (module text); returns (DONE, steps) or
    (why it stopped, the step). ``plate``: the road plate's dof, the wheel's dof, the drive's actuator;
    ``tyre``: its spring length, stiffness, damping and the plate's mass; ``reads``: the addresses of
    the observation (deflection, rate, body accelerometer sensors, body dof, wheel accelerometer
    sensor, wheel dof)."""
    nq, ns = qpos.shape[0], sensordata.shape[0]
    group = np.zeros(1, dtype=np.int64)
    road_dof, wheel_dof, actuator = plate[0:1], plate[1:2], plate[2:3]
    length, k, c, mass = tyre[0:1], tyre[1:2], tyre[2:3], tyre[3:4]
    observed = np.zeros((6, 1))  # the compiled laws' rows: sim.suite.layout.OBSERVATIONS
    force = np.empty(1)
    j = 0  # physics steps done
    for step in range(steps):
        observed[0, 0] = sensordata[reads[0]]
        observed[1, 0] = sensordata[reads[1]]
        observed[2, 0] = sensordata[reads[2]] - gravity
        observed[3, 0] = qvel[reads[3]]
        observed[4, 0] = sensordata[reads[4]] - gravity
        observed[5, 0] = qvel[reads[5]]
        law(code, gains, memory, controller_limit, observed, force)
        f = force[0]
        if not np.isfinite(f):
            return NON_FINITE_FORCE, step
        f = clip(f, force_limit)  # actuate's bound
        ctrl[force_adr] = f
        if rk4:  # the state is the last mj_forward's: the acceleration stage alone
            call_model_data_int_int(mj[FORWARD_SKIP], model_ptr, data_ptr, VELOCITY_STAGE, skip_sensors)
        elif record:
            call_model_data(mj[FORWARD], model_ptr, data_ptr)
        if warning_counts.sum() != warnings_before:
            return WARNING, step
        row = sources[min(step, sources.shape[0] - 1)]  # one row when not recording: the last step's
        row[:nq] = qpos
        row[nq:2 * nq] = qvel
        row[2 * nq:2 * nq + ns] = sensordata
        row[2 * nq + ns] = f
        row[2 * nq + ns + 1] = times[j]
        if rk4:
            call_model_data(mj[CHECK_POS], model_ptr, data_ptr)
            call_model_data(mj[CHECK_VEL], model_ptr, data_ptr)
            if warning_counts.sum() != warnings_before:
                return WARNING, step
            call_model_data(mj[CHECK_ACC], model_ptr, data_ptr)
            call_model_data_int(mj[RUNGE_KUTTA], model_ptr, data_ptr, 4)
        else:
            call_model_data(mj[STEP], model_ptr, data_ptr)
        j += 1
        for _ in range(1, sub_steps):
            drive_plates(j, heights, rates, ahead, group, road_dof, wheel_dof, actuator, length, k, c, mass, 1, h,
                         qpos, qvel, ctrl)
            call_model_data(mj[STEP], model_ptr, data_ptr)
            j += 1
        drive_plates(j, heights, rates, ahead, group, road_dof, wheel_dof, actuator, length, k, c, mass, 1, h,
                     qpos, qvel, ctrl)
        call_model_data(mj[FORWARD], model_ptr, data_ptr)
        if warning_counts.sum() != warnings_before:
            return WARNING, step
    return DONE, steps


@dataclass
class _OneBus:
    """The one copy ``compiled_loop.run_body`` reads (``sim.batch.body_copies.BodyCopies``' attributes):
    the lean loop's own environment."""

    model: object
    data: object
    steps: int
    n_sub_steps: int
    force_limit: float | None
    layouts: list
    roads_by_group: list
    plate_arrays: tuple
    observation_gather: tuple
    nq: int
    ns: int
    n_copies: int = 1
    road_of_copy: np.ndarray = field(default_factory=lambda: np.zeros(1, dtype=np.int64))


def _run_bus(loop, the_plan: Plan, memory, steps: int, record: bool):
    model, layout = loop.model, loop.layout
    plates = np.array(layout._plates)  # noqa: SLF001 - each corner's (road dof, wheel dof, drive, tyre constants)
    a, b, x, c, y = layout._obs_gather  # noqa: SLF001 - the observations' gather (corners, then the body)
    bus = _OneBus(model, loop.data, steps, loop.n_sub_steps, loop.force_limit, [layout], [loop.road],
                  (*(plates[:, k].astype(np.int64) for k in range(3)), *(plates[:, k] for k in range(3, 7))),
                  (a, b, x[None, :], c, y[None, :]), model.nq, model.nsensordata)
    sources = np.empty((max(steps, 1) if record else 1, 1, layout.trace_source_width))  # not recording: one row
    sources[:, :, -2:] = (0.0, 1.0)
    force_actuator = np.arange(model.nu)[layout.force_actuator].astype(np.int64)
    status = compiled_loop.run_body(bus, the_plan.law, the_plan.controller_limit, compiled_loop.mujoco_functions(),
                                    force_actuator, sources, loop.warnings_before, memory)
    return status, steps if status == DONE else None, sources.reshape(len(sources), -1)
