"""The PID law of ``controllers.pid`` compiled with numba, for the compiled loops of ``sim.batch``
(``sim.batch.compiled_laws.law`` calls ``law``).

``law`` is ``controllers.pid.pid_law`` itself, compiled: one text of the law, so the Python
controller and the compiled loops do the same IEEE operations in the same order
(numba leaves floating-point contraction off without fastmath). Cached on disk
(``controllers.numba_cache``).
"""

from __future__ import annotations

from controllers.numba_cache import cached_njit
from controllers.pid import pid_law

law = cached_njit(pid_law)

