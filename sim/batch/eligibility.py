"""Which runs share a batched model (``sim.batch.batched``), decided
without importing it.

The sweep's main process splits runs into chunks with this answer; importing
the batched model for it would load MuJoCo, numba and scipy.signal there
(0.5 s) for a question about the config and the controller's class.
"""

from __future__ import annotations

import collections

from sim.config import Config

# The three loops a sweep's runs take (``sim.batch.execute.plan`` says which, and why).
COMPILED = "compiled batched loop"
BATCHED = "batched loop"
ALONE = "episode loop, one run at a time"

# The whole-vehicle controllers whose law is linear (on the quarter bus's one station
# ``sim.batch.linear_law``, on the half and full bus ``sim.batch.vehicle_law``): they run in the
# compiled batched loop, by their matrices, and in no other batched loop (the Python batched loop
# calls a controller on arrays of copies, which a whole-vehicle controller does not take).
COMPILED_WHOLE_VEHICLE = ("modal_skyhook", "roll_skyhook", "full_lqr")
# nn_coupled runs there too, every vehicle, a network per copy (``sim.batch.nn_coupled_law``).
COMPILED_NETWORK = "nn_coupled"
# and rl_coupled, a policy per copy (``sim.batch.rl_law``).
COMPILED_POLICY = "rl_coupled"

# Runs per (controller, loop) that this process has run: what the loops actually took, which the
# tests hold against the printed plan (a local worker's or a dask worker's own count is its own).
TAKEN: collections.Counter = collections.Counter()


class Fallback(ValueError):
    """A batched model cannot give the results of record of these runs (a copy failed or diverged,
    a MuJoCo warning, copies that cannot share one loop): run each alone, whose result is the record.
    Only this is caught to fall back; any other exception of the batched path is a bug, and raises."""


def batch_reason(config: Config, controller: str) -> str | None:
    """Why ``controller`` cannot run in a batched model of ``config``'s vehicle, or None when it can:
    a vectorised controller (``Controller.vectorised``; on the bus a decoupled one, run per corner),
    or a whole-vehicle one of ``COMPILED_WHOLE_VEHICLE``, ``COMPILED_NETWORK`` or ``COMPILED_POLICY`` (compiled only),
    on the linear plant (``nonlinear_switches``: stops and lift-off would couple the copies' solver,
    and the semi-active damper and the nonlinear springs and dampers are elements the batched copies
    do not build), with an ideal actuator and perfect sensors (``sim.suite.realism`` is not mirrored
    here); the bus's batched loop integrates with ``mj_RungeKutta``, so it needs RK4.
    The sweep's plan (``sim.batch.execute.plan``) prints this reason as it is."""
    import controllers
    from controllers.coupled import is_coupled
    from sim.errors import UserError

    if is_coupled(controller):  # the lean loop, run by run, unless the compiled loop takes its law
        if controller not in (*COMPILED_WHOLE_VEHICLE, COMPILED_NETWORK, COMPILED_POLICY):
            return (f"{controller}: a whole-vehicle controller, not linear (of these only "
                    f"{', '.join(COMPILED_WHOLE_VEHICLE)} batch, compiled by their matrices, "
                    f"{COMPILED_NETWORK}, a network per copy, and {COMPILED_POLICY}, a policy per copy)")
    else:
        try:
            vectorised = bool(getattr(controllers.controller_class(controller), "vectorised", False))
        except UserError:  # an unknown name is refused elsewhere, with its own message
            return f"{controller}: not a registered controller"
        if not vectorised:
            return f"{controller}: not vectorised"
    return plant_reason(config)


def plant_reason(config: Config) -> str | None:
    """``batch_reason``'s half that is the config's: realism, the nonlinear plant, the bus's integrator
    (the compiled episode of one run, ``sim.batch.compiled_episode``, holds a run to it too)."""
    from sim.config import nonlinear_switches
    from sim.suite.realism import Realism

    if Realism.from_config(config) is not None:
        return "realism on (actuator dynamics or sensor noise)"
    switches = nonlinear_switches(config)
    if switches:
        return "nonlinear plant (" + ", ".join(f"nonlinear.{name}" for name in switches) + ")"
    if config.run.vehicle != "quarter_bus" and config.simulation.integrator != "RK4":
        return f"integrator {config.simulation.integrator} (the bus's batched loop is RK4)"
    return None


def dofs_reason(model) -> str | None:
    """Why no batched loop can step ``model`` (one copy of the vehicle, or the batched model), or None: a
    model with nq != nv (a ball or free joint). Every batched loop, compiled (``sim.batch.compiled_loop``'s
    ``run_heave``, ``run_body``) and Python (``heave_copies._python_loop``, ``BodyCopies._python_loop``),
    reads qvel at qpos's addresses, so such runs go alone, to the episode loop (whose compiled episode keeps
    the Python loop for the same reason, ``sim.batch.compiled_episode.plan``). The sweep's plan
    (``sim.batch.execute.plan``) prints this reason; the batched loops raise ``Fallback`` with it."""
    if model.nq != model.nv:
        return (f"nq {model.nq} != nv {model.nv} (a ball or free joint): the batched loops read qvel at "
                "qpos's addresses")
    return None


def can_batch(config: Config, controller: str) -> bool:
    """Whether ``controller`` runs in a batched model of ``config``'s vehicle (``batch_reason``)."""
    return batch_reason(config, controller) is None
