"""Which runs share a batched model (``sim.batch.physics``, ``sim.batch.bus_batched``), decided
without importing it.

The sweep's main process splits runs into chunks with this answer; importing
the batched model for it would load MuJoCo, numba and scipy.signal there
(0.5 s) for a question about the config and the controller's class.
"""

from __future__ import annotations

from sim.config import Config


class Fallback(ValueError):
    """A batched model cannot give the results of record of these runs (a copy failed or diverged,
    a MuJoCo warning, copies that cannot share one loop): run each alone, whose result is the record.
    Only this is caught to fall back; any other exception of the batched path is a bug, and raises."""


def can_batch(config: Config, controller: str) -> bool:
    """Whether ``controller`` runs in a batched model of ``config``'s vehicle: a vectorised controller
    (``Controller.vectorised``; on the bus a decoupled one, run per corner) on the linear plant
    (``nonlinear_switches``: stops and lift-off would couple the copies' solver, and the semi-active
    damper and the nonlinear springs and dampers are elements the batched copies do not build), with
    an ideal actuator and perfect sensors (``sim.suite.realism`` is not mirrored here); the bus's
    batched loop integrates with ``mj_RungeKutta``, so it needs RK4."""
    import controllers
    from controllers.coupled import is_coupled
    from sim.config import nonlinear_switches
    from sim.errors import UserError
    from sim.suite.realism import Realism

    if is_coupled(controller):  # a whole-vehicle controller on one station: the lean loop, run by run
        return False
    try:
        vectorised = bool(getattr(controllers.controller_class(controller), "vectorised", False))
    except UserError:  # an unknown name is refused elsewhere, with its own message
        return False
    return vectorised and Realism.from_config(config) is None and not nonlinear_switches(config) and (
        config.run.vehicle == "quarter_bus" or config.simulation.integrator == "RK4")
