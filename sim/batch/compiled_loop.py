"""The batched quarter-bus episode compiled whole: control law, bookkeeping, road drive and ``mj_step``.

The Python loop of ``sim.batch.physics`` spends about 110 us per control step
on 256 copies around 380 us of ``mj_step``: the controller's numpy calls, the
loop's own bookkeeping and the road drive. For the controllers whose law is
written out here (passive, the PID family, the skyhook family and the linear
state-space controllers of ``sim.batch.linear_law``: lqr, hinf, h2; each only in
its library form: a subclass that changes ``__call__``, ``reset`` or ``clip``
keeps the Python loop) the whole episode runs in one numba call, which calls
MuJoCo's ``mj_step`` from the C library the bindings loaded, with the
bindings' own model and data pointers.

Bit for bit the Python loop for passive, PID and the dampers (the linear
state-space law sums its products in another order: to rounding, see
``sim.batch.linear_law``): every law, check and drive does the same IEEE
operations in the same order as the numpy code it replaces (the bounds by
comparisons, which let NaN through as ``np.minimum`` / ``np.maximum`` do), and
the road is read from a table of ``road.at`` at the times ``mj_step`` reaches,
t += h from the reset; ``run`` checks the final ``data.time`` against that table.
A law that reads the accelerometers gets them as the Python loop does (road
plates at the step's time, then ``mj_forward``): MuJoCo's accelerometer on a
slide joint is qacc + g, so (qacc + g) - g is its reading less gravity, bit for bit.
With RK4 the period's first ``mj_step`` then runs as its own calls (checks,
``mj_forwardSkip`` of the acceleration stage with the new force, ``mj_RungeKutta``):
its position and velocity stages are those the observation's forward pass just
computed from the same state, so only the force's stage runs again (the bus's
loop steps so too).
Tests compare the two loops column by column and metric by metric.

A MuJoCo *error* (not a warning) inside a compiled ``mj_step`` would have no
Python frame to raise into; the quarter bus raises none (no contacts, no
constraints, a fixed-size stack), and warnings are read from ``data.warning`` as
the Python loop reads them.
"""

from __future__ import annotations

import ctypes
import pathlib

import mujoco
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from controllers import pid_compiled
from controllers.numba_cache import cached_njit
from sim.batch import linear_law, loop_kernels
from sim.batch.eligibility import Fallback

# Law codes of ``law``.
PASSIVE, PID, DAMPERS, LINEAR = 0, 1, 2, 3
# The MuJoCo functions ``_episode`` calls: mj_step, the observation's mj_forward, and mj_step's parts.
_FUNCTIONS = ("mj_step", "mj_forward", "mj_checkPos", "mj_checkVel", "mj_forwardSkip", "mj_checkAcc", "mj_RungeKutta")
_ACCELERATION_STAGE = int(mujoco.mjtStage.mjSTAGE_VEL)  # mj_forwardSkip from here: the acceleration stage


def law_of(controller) -> tuple[int, np.ndarray] | None:
    """(law code, parameters) of ``controller`` when its law is compiled here, else None."""
    return law_and_reason(controller)[0]


def law_and_reason(controller) -> tuple[tuple[int, np.ndarray] | None, str]:
    """``law_of``'s answer and, in words, why: the law compiled, or why the Python loop runs instead
    (the sweep's plan prints it, ``sim.batch.execute.plan``)."""
    from controllers.base import Controller
    from controllers.passive import Passive
    from controllers.pid import PID as PIDController
    from controllers.skyhook import Dampers

    kind = type(controller)
    if kind.clip is not Controller.clip:
        return None, f"{kind.__name__}: its own clip, which the compiled loop does not call"
    if mj_step_address() is None:
        return None, "MuJoCo's C mj_step not found in the bindings' library"
    if isinstance(controller, Passive) and kind.__call__ is Passive.__call__:
        return (PASSIVE, np.zeros(0)), "law passive"
    if isinstance(controller, PIDController) and kind.__call__ is PIDController.__call__ \
            and kind.reset is PIDController.reset:
        return (PID, np.array([controller.kp, controller.ki, controller.kd, controller.control_period_s,
                               controller.setpoint_m])), "law PID"
    if isinstance(controller, Dampers) and kind.__call__ is Dampers.__call__:
        params = controller.params
        return (DAMPERS, np.array([getattr(params, "c_sky", 0.0), getattr(params, "c_ground", 0.0)])), \
            "law sky/ground dampers"
    matrices, reason = linear_law.matrices_and_reason(controller)
    if matrices is not None:
        return (LINEAR, linear_law.pack(matrices)), reason
    return None, (f"{getattr(controller, 'name', None) or kind.__name__}: its law is not compiled (passive, PID, sky/ground "
                  "dampers and the linear state-space laws of sim/batch/linear_law.py are)")


def memory_for(controller_law: tuple[int, np.ndarray], copies: int) -> np.ndarray:
    """The zeroed state ``law`` keeps for ``copies`` copies (or corners), a column each."""
    code, gains = controller_law
    return np.zeros((linear_law.memory_width(gains) if code == LINEAR else 1, copies))


def needs_accelerations(controller_law: tuple[int, np.ndarray]) -> bool:
    """Whether ``law`` reads the accelerometers (rows 2 and 4 of its observations)."""
    code, gains = controller_law
    return code == LINEAR and linear_law.needs_accelerations(gains)


_LIBRARY: list = []  # [ctypes.CDLL or None], found once per process


def mujoco_function(name: str) -> int | None:
    """The address of MuJoCo's C function ``name`` in the libmujoco the bindings loaded (None if it
    cannot be found: the Python loop then runs)."""
    if not _LIBRARY:
        library = None
        files = sorted(pathlib.Path(mujoco.__file__).parent.glob("libmujoco.so*"))
        if len(files) == 1 and hasattr(mujoco.MjModel, "_address") and hasattr(mujoco.MjData, "_address"):
            # dlopen of a file already loaded returns that same library, not a second copy.
            library = ctypes.CDLL(str(files[0]))
        _LIBRARY.append(library)
    return None if _LIBRARY[0] is None else ctypes.cast(getattr(_LIBRARY[0], name), ctypes.c_void_p).value


def mj_step_address() -> int | None:
    """``mujoco_function("mj_step")``."""
    return mujoco_function("mj_step")


def _codegen_call(int_arguments: int):
    """Code that calls the C function at an address with (mjModel*, mjData*, int x ``int_arguments``)."""
    def codegen(context, builder, signature, args):
        pointer, integer = ir.IntType(8).as_pointer(), ir.IntType(32)
        function_type = ir.FunctionType(ir.VoidType(), [pointer, pointer] + [integer] * int_arguments)
        callee = builder.inttoptr(args[0], function_type.as_pointer())
        ints = [builder.trunc(value, integer) for value in args[3:]]
        builder.call(callee, [builder.inttoptr(args[1], pointer), builder.inttoptr(args[2], pointer), *ints])
        return context.get_dummy_value()

    return codegen


# The address is an argument, not a global, so that numba can cache the compiled loops.
@intrinsic
def call_model_data(typingctx, function, model, data):
    """Calls ``void f(const mjModel*, mjData*)`` at address ``function`` (mj_step, mj_forward, ...)."""
    return types.void(types.intp, types.intp, types.intp), _codegen_call(0)


@intrinsic
def call_model_data_int(typingctx, function, model, data, value):
    """Calls ``void f(const mjModel*, mjData*, int)`` at address ``function`` (mj_RungeKutta)."""
    return types.void(types.intp, types.intp, types.intp, types.intp), _codegen_call(1)


@intrinsic
def call_model_data_int_int(typingctx, function, model, data, first, second):
    """Calls ``void f(const mjModel*, mjData*, int, int)`` at address ``function`` (mj_forwardSkip)."""
    return types.void(types.intp, types.intp, types.intp, types.intp, types.intp), _codegen_call(2)


def step_times(time_s: float, h: float, steps: int) -> np.ndarray:
    """``data.time`` at the start of each of ``steps`` physics steps from ``time_s``, then after the
    last: t += h, as ``mj_step`` advances it."""
    times = np.empty(steps + 1)
    t = time_s
    for j in range(steps + 1):
        times[j] = t
        t = t + h
    return times


def road_table(road, time_s: float, h: float, sub_steps: int):
    """The plates' drive for each of ``sub_steps`` physics steps from ``time_s``, as
    ``sim.suite.physics.drive_road_plates`` computes it: times (one more: the time after the last
    step, ``step_times``), W, W' and the drive's constant acceleration at each step's start."""
    times = step_times(time_s, h, sub_steps)
    height, rate, acceleration = np.empty(sub_steps), np.empty(sub_steps), np.empty(sub_steps)
    for j, t in enumerate(times[:-1].tolist()):
        w, w_rate = road.at(t)
        height[j], rate[j] = w, w_rate
        acceleration[j] = 2.0 * (road.at(t + h)[0] - w - w_rate * h) / (h * h)
    return times, height, rate, acceleration


@cached_njit
def law(code, gains, memory, limit, observed, force):  # pragma: no cover - compiled
    """The controller's forces for every copy (or corner) into ``force``, as its ``__call__`` on
    arrays of the observations ``observed`` (rows in ``sim.suite.layout.OBSERVATIONS`` order; the
    accelerations, rows 2 and 4, are read only by a law that ``needs_accelerations``);
    ``memory`` is its state (``memory_for``: the PID's integral term, the linear law's z and last
    force), ``limit`` its force limit (NaN: none)."""
    n = force.shape[0]
    if code == PASSIVE:
        for i in range(n):
            force[i] = 0.0
        return
    if code == LINEAR:  # sim.batch.linear_law, its last force the clipped one, as the controllers keep it
        linear_law.step(gains, memory, observed, force)
        last = memory[int(gains[0])]
        for i in range(n):
            force[i] = loop_kernels.clip(force[i], limit)
            last[i] = force[i]
        return
    for i in range(n):
        if code == PID:  # controllers.pid.pid_law, as PID.__call__ runs it
            f, integral = pid_compiled.law(gains[0], gains[1], gains[2], gains[3], gains[4], limit, memory[0, i],
                                           observed[0, i], observed[1, i])
            memory[0, i] = integral
        else:  # DAMPERS: controllers.skyhook.Dampers.__call__
            f = -gains[0] * observed[3, i] + gains[1] * observed[5, i]
        force[i] = loop_kernels.clip(f, limit)  # Controller.clip (none for a NaN limit)


@cached_njit
def _drive(w, w_rate, drive, qpos, qvel, ctrl, addresses, tyre, road_mass):  # pragma: no cover - compiled
    """``sim.suite.physics.drive_road_plates`` of every copy at one time of the road table."""
    wheel_adr, road_adr, road_actuator = addresses[1], addresses[2], addresses[4]
    for i in range(wheel_adr.shape[0]):
        qpos[road_adr[i]] = w
        qvel[road_adr[i]] = w_rate
        stretch = (qpos[wheel_adr[i]] - w) - tyre[0, i]
        tyre_force = -tyre[1, i] * stretch - tyre[2, i] * (qvel[wheel_adr[i]] - w_rate)
        ctrl[road_actuator[i]] = drive + tyre_force / road_mass


@cached_njit
def _episode(mj, model_ptr, data_ptr, code, gains, memory, controller_limit, force_limit, diverged_force,
             diverged_limit, steps, sub_steps, height, rate, acceleration, qpos, qvel, qacc, gravity, accelerations,
             split, ctrl, warning_counts, warnings_before, addresses, tyre, road_mass, force, running,
             force_rows, Y1_rows, Y1_dot_rows, Y2_rows, Y2_dot_rows):  # pragma: no cover - compiled
    """The loop of ``sim.batch.physics._python_loop``; returns (rows run, whether every copy runs).
    ``mj``: the addresses of ``_FUNCTIONS``. ``accelerations``: the law reads the accelerometers (a
    forward pass per control step); ``split``: then the period's first ``mj_step`` (RK4) is run as its
    parts, the forward pass's position and velocity stages kept (module text)."""
    body_adr, wheel_adr, force_adr = addresses[0], addresses[1], addresses[3]
    n = force.shape[0]
    h_index = 0
    all_running = True
    observed = np.zeros((6, n))  # as sim.batch.physics.BatchedBuses.observe reads them
    for k in range(steps):
        if accelerations:  # BatchedBuses.observe: the plates at this step's time, then mj_forward
            _drive(height[h_index], rate[h_index], acceleration[h_index], qpos, qvel, ctrl, addresses, tyre,
                   road_mass)
            call_model_data(mj[1], model_ptr, data_ptr)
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
            _drive(height[h_index], rate[h_index], acceleration[h_index], qpos, qvel, ctrl, addresses, tyre,
                   road_mass)
            if split and sub == 0:  # mj_step's own calls, its forward pass from the acceleration stage
                call_model_data(mj[2], model_ptr, data_ptr)  # mj_checkPos
                call_model_data(mj[3], model_ptr, data_ptr)  # mj_checkVel
                call_model_data_int_int(mj[4], model_ptr, data_ptr, _ACCELERATION_STAGE, 1)  # mj_forwardSkip
                call_model_data(mj[5], model_ptr, data_ptr)  # mj_checkAcc
                call_model_data_int(mj[6], model_ptr, data_ptr, 4)  # mj_RungeKutta
            else:
                call_model_data(mj[0], model_ptr, data_ptr)
            h_index += 1
        if warning_counts.sum() > warnings_before:  # the model's: every live copy is run alone
            for i in range(n):
                running[i] = False
            return k + 1, False
        if not (all_running and loop_kernels.bounded(qpos, qvel, diverged_limit)):
            all_running = loop_kernels.freeze_diverged(qpos, qvel, body_adr, wheel_adr, running, all_running,
                                                       diverged_limit)
    return steps, all_running


def run(batch, controller_law: tuple[int, np.ndarray], controller_limit, force_limit, diverged_force: float,
        diverged_limit: float, steps: int, sub_steps: int, force: np.ndarray, running: np.ndarray,
        t_column: np.ndarray, w_column: np.ndarray, w_rate_column: np.ndarray, force_rows, Y1_rows,
        Y1_dot_rows, Y2_rows, Y2_dot_rows) -> int:
    """Runs the episode of ``batch`` (reset) with ``controller_law`` (``law_of``), filling the columns and rows as
    the Python loop does; returns the number of rows run.

    Raises:
        Fallback: ``data.time`` did not advance as the road table assumed (the rows are then
            not the Python loop's; nothing here has happened if MuJoCo keeps its t += h).
    """
    model, data = batch.model, batch.data
    h = model.opt.timestep
    times, height, rate, acceleration = road_table(batch.road, data.time, h, steps * sub_steps)
    code, gains = controller_law
    memory = memory_for(controller_law, batch.n)
    n = batch.n
    addresses = np.stack([np.arange(size)[where] for size, where in (
        (model.nq, batch.body_dof), (model.nq, batch.wheel_dof), (model.nq, batch.road_dof),
        (model.nu, batch.force_actuator), (model.nu, batch.road_actuator))]).astype(np.int64)
    assert addresses.shape == (5, n)
    tyre = np.stack([batch.tyre_spring_length, batch.tyre_stiffness, batch.tyre_damping])
    accelerations = needs_accelerations(controller_law)
    split = accelerations and model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    rows, _ = _episode(
        np.array([mujoco_function(name) for name in _FUNCTIONS], dtype=np.int64), model._address,  # noqa: SLF001
        data._address, code, gains, memory, np.nan if controller_limit is None else float(controller_limit),  # noqa: SLF001
        np.nan if force_limit is None else float(force_limit), diverged_force, diverged_limit, steps, sub_steps,
        height, rate, acceleration, batch.qpos, batch.qvel, data.qacc, float(batch.gravity), accelerations, split,
        batch.ctrl, batch._warning_counts,  # noqa: SLF001
        batch.warnings_before, addresses, tyre, float(batch.road_mass), force, running,
        force_rows, Y1_rows, Y1_dot_rows, Y2_rows, Y2_dot_rows)
    if rows == steps and data.time != times[-1]:
        raise Fallback(f"data.time {data.time!r} after {steps * sub_steps} steps, the road table has "
                           f"{times[-1]!r}")
    control = times[:rows * sub_steps:sub_steps]
    t_column[:rows] = control
    w_column[:rows] = height[:rows * sub_steps:sub_steps]
    w_rate_column[:rows] = rate[:rows * sub_steps:sub_steps]
    return rows
