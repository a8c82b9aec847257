"""The control laws the compiled batched loop runs (``sim.batch.compiled_loop``), every vehicle.

Passive, the PID family, the sky/ground dampers, the semi-active laws (``sim.batch.semi_active_law``)
the linear state-space laws of
``sim.batch.linear_law`` (lqr, hinf, h2; on the quarter bus also modal_skyhook, roll_skyhook and
full_lqr by their matrices) and the paper's network (``sim.batch.nn_law``: the nn, learning on line,
a network per copy or bus corner; ``sim.batch.nn_coupled_law``: nn_coupled's network, one per copy) and
the PPO policies (``sim.batch.rl_law``: rl, a network per station; rl_coupled, one per copy, ``RL_COUPLED`` on
the half and full bus, which ``law_with_body`` runs: it reads the body too), ``mpc`` with its exact
active-set QP (``sim.batch.mpc_law``, the controller's own numba period; run by the compiled episode),
``full_mpc`` likewise (``sim.batch.full_mpc_law``, ``FULL_MPC``: on the half and full bus ``law_with_body`` runs it),
each only in its library form: a subclass that changes ``__call__``, ``reset`` or ``clip`` keeps the
Python loop. ``law`` computes the forces of every
copy (or every corner of every copy) with the same IEEE operations in the same order as the
controller's own numpy code (the linear law to rounding: ``sim.batch.linear_law``). On the half and
full bus the whole-vehicle modal_skyhook, roll_skyhook and full_lqr are ``VEHICLE`` laws
(``sim.batch.vehicle_law``: every corner and the body in, every corner's force out), which
``law_with_body`` runs.

``law`` and ``law_with_body`` dispatch on the law's code to every law; a kernel that called them would have every
law compiled into it, whichever runs (a first PID run from a fresh clone paid for mpc's QP solvers). The kernels
run ``for_law(kernel, code)``: the kernel's source with these two bound to one family's law (``FAMILIES``: core,
nn, rl, mpc), compiled and cached apart (``controllers.numba_cache.variant``).
"""

from __future__ import annotations

import numpy as np

from controllers import pid_compiled
from controllers.numba_cache import cached_njit, variant
from sim.batch import full_mpc_law, linear_law, loop_kernels, mpc_law, nn_coupled_law, nn_law, rl_law, semi_active_law, vehicle_law
from sim.batch.mujoco_calls import mj_step_address

# Law codes of ``law``.
PASSIVE, PID, DAMPERS, LINEAR, VEHICLE, SEMI_ACTIVE, NN, NN_COUPLED, RL, RL_COUPLED, MPC, FULL_MPC = range(12)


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
    parameters, reason = semi_active_law.parameters_and_reason(controller)
    if parameters is not None:
        return (SEMI_ACTIVE, parameters), reason
    parameters, reason = nn_law.parameters_and_reason(controller)
    if parameters is not None or reason:
        return (None if parameters is None else (NN, parameters)), reason
    parameters, reason = nn_coupled_law.parameters_and_reason(controller)
    if parameters is not None or reason:
        return (None if parameters is None else (NN_COUPLED, parameters)), reason
    parameters, coupled, reason = rl_law.parameters_and_reason(controller)
    if parameters is not None or reason:
        return (None if parameters is None else (RL_COUPLED if coupled else RL, parameters)), reason
    parameters, reason = mpc_law.parameters_and_reason(controller)
    if parameters is not None or reason:
        return (None if parameters is None else (MPC, parameters)), reason
    parameters, reason = full_mpc_law.parameters_and_reason(controller)
    if parameters is not None or reason:
        return (None if parameters is None else (FULL_MPC, parameters)), reason
    matrices, reason = linear_law.matrices_and_reason(controller)
    if matrices is not None:
        return (LINEAR, linear_law.pack(matrices)), reason
    matrices, reason = vehicle_law.matrices_and_reason(controller)
    if matrices is not None:
        return (VEHICLE, vehicle_law.pack(matrices)), reason
    if reason:
        return None, reason
    return None, (f"{getattr(controller, 'name', None) or kind.__name__}: its law is not compiled (passive, PID, sky/ground "
                  "dampers, the semi-active laws, the linear state-space laws of sim/batch/linear_law.py, the "
                  "nn, nn_coupled, mpc and full_mpc are)")


def memory_for(controller_law: tuple[int, np.ndarray], copies: int, corners: int = 1) -> np.ndarray:
    """The zeroed state ``law`` keeps for ``copies`` copies of ``corners`` corners, a column each
    corner (a ``VEHICLE`` law: each copy)."""
    code, gains = controller_law
    if code == VEHICLE:
        return np.zeros((vehicle_law.memory_width(gains), copies))
    if code == NN:  # a row per network (sim.batch.nn_law)
        return nn_law.memory_for(gains, copies * corners)
    if code == NN_COUPLED:  # a row per copy's network (sim.batch.nn_coupled_law)
        return nn_coupled_law.memory_for(gains, copies)
    if code in (RL, RL_COUPLED):  # a row per network: each station's (rl), each copy's (rl_coupled on a bus)
        return rl_law.memory_for(gains, copies * corners // int(gains[0]))
    if code == MPC:  # a column of the period state per station (sim.batch.mpc_law)
        return mpc_law.memory_for(gains, copies * corners)
    if code == FULL_MPC:  # a column per copy: the period state and the estimators' (sim.batch.full_mpc_law)
        return full_mpc_law.memory_for(gains, copies)
    return np.zeros((linear_law.memory_width(gains) if code == LINEAR else 1, copies * corners))


def needs_accelerations(controller_law: tuple[int, np.ndarray]) -> bool:
    """Whether ``law`` reads the accelerometers (rows 2 and 4 of its observations)."""
    code, gains = controller_law
    if code == NN:
        return nn_law.needs_accelerations(gains)
    if code == NN_COUPLED:
        return nn_coupled_law.needs_accelerations(gains)
    if code in (RL, RL_COUPLED):
        return rl_law.needs_accelerations(gains)
    return code in (MPC, FULL_MPC) or (code == LINEAR and linear_law.needs_accelerations(gains))


# The law families: a kernel that calls ``law`` or ``law_with_body`` compiles only the family of the law it
# runs (``for_law``), so a PID run compiles none of the networks or mpc's QP solvers.
FAMILIES = {"core": (PASSIVE, PID, DAMPERS, LINEAR, VEHICLE, SEMI_ACTIVE), "nn": (NN, NN_COUPLED),
            "rl": (RL, RL_COUPLED), "mpc": (MPC, FULL_MPC)}
_FAMILY_OF = {code: family for family, codes in FAMILIES.items() for code in codes}


def family_of(code: int) -> str:
    """The family (a key of ``FAMILIES``) of the law ``code``."""
    return _FAMILY_OF[code]


def for_law(kernel, code: int):
    """``kernel`` (a ``cached_njit`` function that calls ``law`` or ``law_with_body``) compiled with only the
    family of law ``code`` (``numba_cache.variant``: the same source, cached under its own name)."""
    return variant(kernel, family_of(code), law=law_for(code), law_with_body=law_with_body_for(code))


def law_for(code: int):
    """``law`` with only the family of law ``code`` compiled in: what a kernel's ``for_law`` version calls, and
    what a caller from Python should call (``law`` itself compiles every family's laws: about 35 s of CPU from
    a cold cache, mpc's QP solvers among them)."""
    return variant(law, family_of(code), law_with_body=law_with_body_for(code))


def law_with_body_for(code: int):
    """``law_with_body``'s counterpart of ``law_for``: the family's own dispatcher (the same arguments)."""
    return _WITH_BODY[family_of(code)]


@cached_njit
def law_with_body(code, gains, memory, limit, observed, body, force):  # pragma: no cover - compiled
    """``law``, and a law that also reads ``body`` (the body's observations, a column per copy: ``VEHICLE``,
    ``RL_COUPLED`` and the bus's ``FULL_MPC``); ``force`` has the corners of each copy in turn, the clip and the
    last forces as ``law``'s. Every family's; ``for_law`` compiles one."""
    if code == NN or code == NN_COUPLED:
        nn_family(code, gains, memory, limit, observed, body, force)
    elif code == RL or code == RL_COUPLED:
        rl_family(code, gains, memory, limit, observed, body, force)
    elif code == MPC or code == FULL_MPC:
        mpc_family(code, gains, memory, limit, observed, body, force)
    else:
        core_family(code, gains, memory, limit, observed, body, force)


@cached_njit
def law(code, gains, memory, limit, observed, force):  # pragma: no cover - compiled
    """The controller's forces for every copy (or corner) into ``force``, as its ``__call__`` on
    arrays of the observations ``observed`` (rows in ``sim.suite.layout.OBSERVATIONS`` order; the
    accelerations, rows 2 and 4, are read only by a law that ``needs_accelerations``);
    ``memory`` is its state (``memory_for``: the PID's integral term, the linear law's z and last
    force), ``limit`` its force limit (NaN: none). A station's law: no body observation (``observed``
    stands in: rl's policy and the quarter bus's full_mpc read the station's own)."""
    law_with_body(code, gains, memory, limit, observed, observed, force)


@cached_njit
def nn_family(code, gains, memory, limit, observed, body, force):  # pragma: no cover - compiled
    """NN (``sim.batch.nn_law``: the network and its teacher, learning on line, its clip its own) and
    NN_COUPLED (``sim.batch.nn_coupled_law``: a network per copy, every corner's force, clipped)."""
    if code == NN:
        nn_law.step(gains, memory, limit, observed, force)
    else:
        nn_coupled_law.step(gains, memory, limit, observed, force)


@cached_njit
def rl_family(code, gains, memory, limit, observed, body, force):  # pragma: no cover - compiled
    """RL (``sim.batch.rl_law``: a policy per station, ``observed`` for the body) and RL_COUPLED (a policy per
    copy, its frame the corners' and the body's)."""
    if code == RL_COUPLED:
        rl_law.step(gains, memory, limit, observed, body, force)
    else:
        rl_law.step(gains, memory, limit, observed, observed, force)


@cached_njit
def mpc_family(code, gains, memory, limit, observed, body, force):  # pragma: no cover - compiled
    """MPC (``sim.batch.mpc_law``: lqr's estimate, the QP, the fallback, the rate and the clip its own) and
    FULL_MPC (``sim.batch.full_mpc_law``: the estimate and the QP per copy, ``body`` its body observations;
    the quarter bus's: ``observed``, the station's body velocity)."""
    if code == FULL_MPC:
        full_mpc_law.step(gains, memory, limit, observed, body, force)
    else:
        mpc_law.step(gains, memory, limit, observed, force)


@cached_njit
def core_family(code, gains, memory, limit, observed, body, force):  # pragma: no cover - compiled
    """PASSIVE, PID, DAMPERS, LINEAR, SEMI_ACTIVE (``observed`` alone) and VEHICLE (``sim.batch.vehicle_law``:
    every corner and the body in, every corner's force out)."""
    n = force.shape[0]
    if code == VEHICLE:
        vehicle_law.step(gains, memory, observed, body, force)
        corners = int(gains[1])
        last = int(gains[0])  # memory's rows: z, then the last forces
        for f in range(n):
            force[f] = loop_kernels.clip(force[f], limit)
            memory[last + f % corners, f // corners] = force[f]
        return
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
        elif code == SEMI_ACTIVE:  # controllers.semi_active: Y1', Y2', v
            f = semi_active_law.force(gains, observed[3, i], observed[5, i], observed[1, i])
        else:  # DAMPERS: controllers.skyhook.Dampers.__call__
            f = -gains[0] * observed[3, i] + gains[1] * observed[5, i]
        force[i] = loop_kernels.clip(f, limit)  # Controller.clip (none for a NaN limit)


_WITH_BODY = {"core": core_family, "nn": nn_family, "rl": rl_family, "mpc": mpc_family}
