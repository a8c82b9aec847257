"""A linear state-space controller as the compiled loops run it: its matrices, and one step of it.

A controller whose law is linear in its observations and its own last force (the
built-in ``lqr``, ``hinf`` and ``h2``) is given to ``sim.batch.compiled_loop`` as
matrices on the inputs ``INPUTS`` (the six station observations of
``sim.suite.layout.OBSERVATIONS``, then the force the controller itself gave last,
clipped by its own limit: the robust controllers subtract its direct part from the
accelerometers):

    z_0 = S0 y_0 (the first call),   F_k = clip(C z_k + D y_k),   z_(k+1) = A z_k + B y_k.

``lqr``'s is its sampled ``linear_form`` (state (x3_(k-1), Ft_(k-1))) with S0 its quasi-static
start x3_0 = -Ft_0 / k2 (z_0 = (-Ft_0 / k2, Ft_0) gives that x3_0 through the recurrence);
``hinf`` / ``h2``'s are their Tustin-discretised (A_d, B_d, C_d, D_d) on y0 = y - D22 F_(k-1),
with y0 written as a matrix on ``INPUTS``. Not bit for bit the numpy code: the products are
summed in another order (numpy's matmul for the robust controllers, the estimator's own
expression for lqr), so the loops agree to rounding (tests: 1e-12 of each trace column's peak).

Not linear, so not here: ``preview_lqr`` (its road-preview scan), the semi-active controllers
(their dissipative clip is a switch on the sign of the relative velocity), the nn.
"""

from __future__ import annotations

import numpy as np

from controllers.numba_cache import cached_njit
from sim.suite.layout import OBSERVATIONS

INPUTS = (*OBSERVATIONS, "previous_force")
_ACCELERATIONS = (list(OBSERVATIONS).index("body_acceleration"), list(OBSERVATIONS).index("wheel_acceleration"))


def matrices_and_reason(controller) -> tuple[tuple[np.ndarray, ...] | None, str]:
    """(A, B, C, D, S0) on ``INPUTS`` of ``controller`` when its law is one of the module text's in its
    library form (a subclass that changes how it computes its force keeps the Python loop), and why."""
    from controllers.hinf import _Robust
    from controllers.lqr import LQR

    kind = type(controller)
    if isinstance(controller, LQR) and all(getattr(kind, name) is getattr(LQR, name)
                                           for name in ("__call__", "reset", "state_estimate")):
        return _lqr_matrices(controller), "law linear state space (lqr: gain and tyre estimator)"
    if isinstance(controller, _Robust) and all(getattr(kind, name) is getattr(_Robust, name)
                                               for name in ("__call__", "reset")):
        return _robust_matrices(controller), f"law linear state space ({controller.kind}: {len(controller._a)} states)"
    return None, ""


def _lqr_matrices(controller) -> tuple[np.ndarray, ...]:
    from sim.analysis.frequency_forms import linear_form

    form = linear_form(controller, sampled=True).on_observations()
    n = len(form.a)
    b, d = np.zeros((n, len(INPUTS))), np.zeros(len(INPUTS))
    b[:, :len(OBSERVATIONS)], d[:len(OBSERVATIONS)] = form.b, form.d
    p = controller.params
    tyre_force = np.zeros(len(INPUTS))  # Ft = m1 Y1'' + m2 Y2''
    tyre_force[list(_ACCELERATIONS)] = (p.m1, p.m2)
    start = np.vstack([-tyre_force / p.k2, tyre_force])
    return form.a, b, form.c, d, start


def _robust_matrices(controller) -> tuple[np.ndarray, ...]:
    from controllers.robust_design import MEASUREMENTS

    g = controller._feedthrough  # y0_j = y_j - g_j F_(k-1)
    to_y0 = np.zeros((len(MEASUREMENTS), len(INPUTS)))
    for j, name in enumerate(MEASUREMENTS):
        to_y0[j, INPUTS.index(name)] = 1.0
        to_y0[j, -1] = -g[j]
    a, b, c, d = controller._a, controller._b, controller._c, controller._d
    return a, b @ to_y0, c, d @ to_y0, np.zeros((len(a), len(INPUTS)))


def pack(matrices: tuple[np.ndarray, ...]) -> np.ndarray:
    """The parameters ``step`` reads: (n_z, A, B, C, D, S0) flattened, row by row."""
    a, b, c, d, start = (np.asarray(m, dtype=float) for m in matrices)
    n = len(a)
    assert a.shape == (n, n) and b.shape == start.shape == (n, len(INPUTS)) and c.shape == (n,), "shapes"
    return np.concatenate([[float(n)], a.ravel(), b.ravel(), c, d.reshape(len(INPUTS)), start.ravel()])


def memory_width(parameters: np.ndarray) -> int:
    """Numbers ``step`` keeps per copy: z, the last force, whether it has started, and room for the next z."""
    return 2 * int(parameters[0]) + 2


def needs_accelerations(parameters: np.ndarray) -> bool:
    """Whether the law reads an accelerometer (the quarter bus then runs a forward pass per step)."""
    n, m = int(parameters[0]), len(INPUTS)
    a_end = 1 + n * n
    b = parameters[a_end:a_end + n * m].reshape(n, m)
    d = parameters[a_end + n * m + n:a_end + n * m + n + m]
    start = parameters[a_end + n * m + n + m:].reshape(n, m)
    return bool(np.any(np.concatenate([b, start, d[None]])[:, list(_ACCELERATIONS)] != 0.0))


@cached_njit
def _input(observed, memory, i, j, n):  # pragma: no cover - compiled
    """Input j of ``INPUTS`` for copy i: an observation, or the last force (kept in memory[i, n])."""
    return observed[j, i] if j < observed.shape[0] else memory[i, n]


@cached_njit
def step(parameters, memory, observed, i):  # pragma: no cover - compiled
    """Copy i's force before its clip, advancing its state: the module text's recurrence on
    ``observed[:, i]`` (the six observations) and the last force. ``memory[i]`` holds z, the last
    force (the caller stores it, clipped), whether the law has started, and the next z while it is
    computed (no allocation per call)."""
    n = int(parameters[0])
    m = observed.shape[0] + 1
    b0 = 1 + n * n
    c0 = b0 + n * m
    d0 = c0 + n
    s0 = d0 + m
    if memory[i, n + 1] == 0.0:  # the first call: z_0 = S0 y_0
        for r in range(n):
            total = 0.0
            for j in range(m):
                total += parameters[s0 + r * m + j] * _input(observed, memory, i, j, n)
            memory[i, r] = total
        memory[i, n + 1] = 1.0
    force = 0.0
    for r in range(n):
        force += parameters[c0 + r] * memory[i, r]
    for j in range(m):
        force += parameters[d0 + j] * _input(observed, memory, i, j, n)
    for r in range(n):
        total = 0.0
        for col in range(n):
            total += parameters[1 + r * n + col] * memory[i, col]
        for j in range(m):
            total += parameters[b0 + r * m + j] * _input(observed, memory, i, j, n)
        memory[i, n + 2 + r] = total
    for r in range(n):
        memory[i, r] = memory[i, n + 2 + r]
    return force
