"""Which quarter-bus runs share a batched model (``sim.batch.physics``), decided without importing it.

The sweep's main process splits runs into chunks with this answer; importing
the batched model for it would load MuJoCo, numba and scipy.signal there
(0.5 s) for a question about the config and the controller's class.
"""

from __future__ import annotations

from sim.config import Config


def can_batch(config: Config, controller: str) -> bool:
    """Whether ``controller`` runs in a batched model under ``config``: it is vectorised, and the
    config asks for an ideal actuator and perfect sensors (``sim.suite.realism`` is not mirrored here)."""
    import controllers
    from controllers.coupled import is_coupled
    from sim.config import nonlinear_switches
    from sim.suite.realism import Realism

    if is_coupled(controller):  # a whole-vehicle controller on one station: the lean loop, run by run
        return False
    return bool(getattr(controllers.controller_class(controller), "vectorised", False)) and (
        Realism.from_config(config) is None) and not nonlinear_switches(config)  # the linear plant only
