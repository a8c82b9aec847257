"""The PID law of ``controllers.pid`` compiled with numba: for many buses at once, and for the
compiled loops of ``sim.batch`` (``compiled_loop.law`` calls ``law``).

``law`` is ``controllers.pid.pid_law`` itself, compiled: one text of the law, so the Python
controller, its array path and the compiled loops do the same IEEE operations in the same order
(numba leaves floating-point contraction off without fastmath). Cached on disk
(``controllers.numba_cache``).
"""

from __future__ import annotations

from controllers.numba_cache import cached_njit
from controllers.pid import pid_law

law = cached_njit(pid_law)


@cached_njit
def forces(kp, ki, kd, period, setpoint, limit, held, deflection, rate, integral, force):  # pragma: no cover
    """``law`` for every bus: ``integral`` and ``force`` (before the controller's clip) from ``held``,
    ``deflection`` and ``rate`` (1-d float arrays of one length; ``limit`` NaN for none)."""
    for i in range(force.shape[0]):
        f, now = law(kp, ki, kd, period, setpoint, limit, held[i], deflection[i], rate[i])
        force[i] = f
        integral[i] = now
