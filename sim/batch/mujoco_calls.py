"""MuJoCo's C functions called from compiled code: their addresses and the numba calls of them.

The compiled batched loop (``sim.batch.compiled_loop``) runs ``mj_step`` and its parts from
inside one numba call, through the C library the bindings loaded, with the bindings' own model
and data pointers (``MjModel._address``, ``MjData._address``). The addresses are arguments of
the compiled code, not globals, so that numba can cache it.
"""

from __future__ import annotations

import ctypes
import pathlib

import mujoco
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

_LIBRARY: list = []  # [ctypes.CDLL or None], found once per process
# The functions the compiled loops call (sim.batch.compiled_loop, compiled_episode, sim.envs.compiled_period), by
# index into ``mujoco_functions()``: mj_step, the observation's mj_forward, and mj_step's parts.
FUNCTIONS = ("mj_step", "mj_forward", "mj_checkPos", "mj_checkVel", "mj_forwardSkip", "mj_checkAcc", "mj_RungeKutta")
STEP, FORWARD, CHECK_POS, CHECK_VEL, FORWARD_SKIP, CHECK_ACC, RUNGE_KUTTA = range(7)
VELOCITY_STAGE = int(mujoco.mjtStage.mjSTAGE_VEL)  # mj_forwardSkip from here: the acceleration stage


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


def functions(names) -> np.ndarray | None:
    """The addresses of ``names`` (int64), or None when one cannot be found."""
    addresses = [mujoco_function(name) for name in names]
    return None if None in addresses else np.array(addresses, dtype=np.int64)


def mujoco_functions() -> np.ndarray | None:
    """The addresses of ``FUNCTIONS``, or None when compiled code cannot call MuJoCo (the Python loop runs)."""
    return functions(FUNCTIONS)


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
