"""A linear state-space controller as the compiled loops run it: its matrices, and one step of it.

A controller whose law is linear in its observations and its own last force (the
built-in ``lqr``, ``hinf`` and ``h2``, and ``preview_lqr`` without a road-preview scan;
on the quarter bus, where each reduces to its station law (``controllers.one_station``),
the whole-vehicle ``modal_skyhook``,
``roll_skyhook`` and ``full_lqr`` too) is given to ``sim.batch.compiled_loop`` as
matrices on the inputs ``INPUTS`` (the six station observations of
``sim.suite.layout.OBSERVATIONS``, then the force the controller itself gave last,
clipped by its own limit: the robust controllers subtract its direct part from the
accelerometers):

    z_0 = S0 y_0 (the first call),   F_k = clip(C z_k + D y_k),   z_(k+1) = A z_k + B y_k.

``lqr``'s is its sampled ``linear_form`` (state (x3_(k-1), Ft_(k-1))) with S0 its quasi-static
start x3_0 = -Ft_0 / k2 (z_0 = (-Ft_0 / k2, Ft_0) gives that x3_0 through the recurrence);
``preview_lqr``'s the same with its discrete gain: the batched loops have no road-preview sensor
(a sweep refuses ``preview.range_m`` > 0, the bus's copies refuse a preview), and without a scan
its feed-forward is absent, F = -K x_hat, clipped;
``hinf`` / ``h2``'s are their Tustin-discretised (A_d, B_d, C_d, D_d) on y0 = y - D22 F_(k-1),
with y0 written as a matrix on ``INPUTS``; ``modal_skyhook`` / ``roll_skyhook`` on one station
are F = -c_heave Y1' (pinv(T) = 1), bit for bit (the other products are zeros, which add exactly);
``full_lqr`` on one station is its gains with the estimator of Ft = m2 Y2'' - k1 d - c1 d' + F_(k-1),
state (t_(k-1), Ft_(k-1)) and S0 as lqr's. The others are not bit for bit the numpy code: the
products are summed in another order (numpy's matmul for the robust controllers, the estimators'
own expressions for lqr and full_lqr), so the loops agree to rounding (tests: 1e-12 of each trace
column's peak, 1e-12 relative in each metric).

Not linear, so not here: ``preview_lqr``'s feed-forward on a road-preview scan (no batched loop has
the sensor), the semi-active controllers (their dissipative clip is a switch on the sign of the
relative velocity: ``sim.batch.semi_active_law``), the nn, and
``modal_skyhook`` with ``saturation: forces`` or ``accelerations`` (a box-constrained least squares).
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
    from controllers.hinf import RobustController
    from controllers.lqr import LQR
    from controllers.one_station import OneStation
    from controllers.preview_lqr import PreviewLQR

    kind = type(controller)
    if kind is OneStation:
        return _one_station_matrices(controller.coupled)
    if isinstance(controller, PreviewLQR) and all(getattr(kind, name) is getattr(PreviewLQR, name)
                                                  for name in ("__call__", "reset", "state_estimate", "feedforward")):
        return _lqr_matrices(controller), ("law linear state space (preview_lqr: its discrete gain and the tyre "
                                           "estimator; no road-preview sensor in the batched loops)")
    if isinstance(controller, LQR) and all(getattr(kind, name) is getattr(LQR, name)
                                           for name in ("__call__", "reset", "state_estimate")):
        return _lqr_matrices(controller), "law linear state space (lqr: gain and tyre estimator)"
    if isinstance(controller, RobustController) and all(getattr(kind, name) is getattr(RobustController, name)
                                               for name in ("__call__", "reset")):
        return _robust_matrices(controller), f"law linear state space ({controller.kind}: {len(controller._a)} states)"
    return None, ""


def _one_station_matrices(coupled) -> tuple[tuple[np.ndarray, ...] | None, str]:
    """A whole-vehicle controller's matrices on the quarter bus's one station, when linear."""
    from controllers.base import Controller
    from controllers.coupled import FullLQR, ModalSkyhook

    kind = type(coupled)
    if kind.clip is not Controller.clip:
        return None, ""
    if isinstance(coupled, ModalSkyhook) and coupled.box is None and all(
            getattr(kind, name) is getattr(ModalSkyhook, name) for name in ("__call__", "modal_forces", "reset")):
        d = np.zeros(len(INPUTS))
        d[INPUTS.index("body_velocity")] = -coupled.modal_damping[0] * coupled.distribution[0, 0]
        n_z = np.zeros((0, len(INPUTS)))
        return (np.zeros((0, 0)), n_z, np.zeros(0), d, n_z), f"law linear state space ({coupled.name}: static gain)"
    if isinstance(coupled, FullLQR) and not coupled.roll_from_gyro and all(
            getattr(kind, name) is getattr(FullLQR, name) for name in ("__call__", "measured", "reset")):
        return _full_lqr_matrices(coupled), "law linear state space (full_lqr: gain and tyre estimator)"
    return None, ""


def _full_lqr_matrices(coupled) -> tuple[np.ndarray, ...]:
    """``controllers.full_lqr`` on one station: F = -(P_d d + P_t t_k + V_h Z' + V_w Y2'), its t_k
    estimated from Ft = m2 Y2'' - k1 d - c1 d' + F_(k-1) as ``FullLQR.measured`` does."""
    column = {name: INPUTS.index(name) for name in INPUTS}
    m2, k1, c1, k2 = (float(getattr(coupled, key)[0]) for key in ("_m2", "_k1", "_c1", "_k2"))
    decay = float(coupled._decay[0])
    g = (1.0 - decay) / (2.0 * k2)
    tyre_force = np.zeros(len(INPUTS))
    tyre_force[[column["wheel_acceleration"], column["suspension_deflection"], column["suspension_velocity"],
                column["previous_force"]]] = (m2, -k1, -c1, 1.0)
    (p_d, p_t), (v_heave, v_wheel) = coupled.position_gain[0], coupled.velocity_gain[0]
    estimate_state, estimate_input = np.array([decay, -g]), -g * tyre_force  # t_k = these . (z_k, y_k)
    d = -p_t * estimate_input
    for name, gain in (("suspension_deflection", p_d), ("body_velocity", v_heave), ("wheel_velocity", v_wheel)):
        d[column[name]] -= gain
    a = np.array([estimate_state, [0.0, 0.0]])
    start = np.vstack([-tyre_force / k2, tyre_force])
    return a, np.vstack([estimate_input, tyre_force]), -p_t * estimate_state, d, start


def _lqr_matrices(controller) -> tuple[np.ndarray, ...]:
    """lqr's, or preview_lqr's without a scan: the same estimator, each its own gain (``lqr_form``)."""
    from sim.analysis.frequency_forms import lqr_form

    form = lqr_form(controller, sampled=True).on_observations()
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
    """The parameters ``step`` reads: n_z, the width 1 (one law for every copy), then (A, B, C, D, S0)
    flattened, row by row."""
    a, b, c, d, start = (np.asarray(m, dtype=float) for m in matrices)
    n = len(a)
    assert a.shape == (n, n) and b.shape == start.shape == (n, len(INPUTS)) and c.shape == (n,), "shapes"
    return np.concatenate([[float(n), 1.0], a.ravel(), b.ravel(), c, d.reshape(len(INPUTS)), start.ravel()])


def per_copy(packed: list[np.ndarray]) -> np.ndarray:
    """One parameter vector for copies whose laws are ``packed`` (``pack``, one per copy, the same
    n_z): the first when all are equal, else width = copies, each entry followed by every copy's
    (``full_lqr`` designed on each copy's own plant)."""
    if all(np.array_equal(p, packed[0]) for p in packed[1:]):
        return packed[0]
    if any(p[0] != packed[0][0] or len(p) != len(packed[0]) for p in packed):
        raise ValueError("the copies' linear laws have different numbers of states")
    entries = np.stack([p[2:] for p in packed], axis=1)  # (entries, copies)
    return np.concatenate([[packed[0][0], float(len(packed))], entries.ravel()])


def _entries(parameters: np.ndarray) -> np.ndarray:
    """(entries, width) of the parameters."""
    return parameters[2:].reshape(-1, int(parameters[1]))


def memory_width(parameters: np.ndarray) -> int:
    """Rows of state ``step`` keeps (a column per copy): z, the last force, whether it has started,
    and room for the next z while it is computed (no allocation per call)."""
    return 2 * int(parameters[0]) + 2


def needs_accelerations(parameters: np.ndarray) -> bool:
    """Whether the law reads an accelerometer (the quarter bus then runs a forward pass per step)."""
    n, m = int(parameters[0]), len(INPUTS)
    used = np.any(_entries(parameters) != 0.0, axis=1)
    b = used[n * n:n * n + n * m].reshape(n, m)
    d = used[n * n + n * m + n:n * n + n * m + n + m]
    start = used[n * n + n * m + n + m:].reshape(n, m)
    return bool(np.any(np.concatenate([b, start, d[None]])[:, list(_ACCELERATIONS)]))


@cached_njit
def _weight(parameters, width, entry, i):  # pragma: no cover - compiled
    """Entry ``entry`` of the law of copy i."""
    return parameters[2 + entry * width + (i if width > 1 else 0)]


@cached_njit
def step(parameters, memory, observed, force):  # pragma: no cover - compiled
    """Every copy's force before its clip into ``force``, advancing their states: the module text's
    recurrence on ``observed`` (the six observations, a column per copy) and the last force.
    ``memory`` (``memory_width`` rows, a column per copy) holds z, the last force (the caller
    stores it, clipped), whether the law has started, then the next z while it is computed. The
    copies are the inner loop (no dependency between them: the compiler vectorises it), and a
    zero entry of a law shared by every copy is skipped (it adds nothing); each copy's sum runs in
    index order."""
    n = int(parameters[0])
    width = int(parameters[1])
    m = observed.shape[0] + 1
    copies = force.shape[0]
    b0 = n * n  # entries: A, B, C, D, S0
    c0 = b0 + n * m
    d0 = c0 + n
    s0 = d0 + m
    for i in range(copies):
        if memory[n + 1, i] == 0.0:  # the first call: z_0 = S0 y_0
            for r in range(n):
                total = 0.0
                for j in range(m):
                    y = observed[j, i] if j < m - 1 else memory[n, i]
                    total += _weight(parameters, width, s0 + r * m + j, i) * y
                memory[r, i] = total
            memory[n + 1, i] = 1.0
    force[:] = 0.0
    _accumulate(parameters, width, c0, d0, n, m, memory, observed, force)
    for r in range(n):
        out = memory[n + 2 + r]
        out[:] = 0.0
        _accumulate(parameters, width, r * n, b0 + r * m, n, m, memory, observed, out)
    for r in range(n):
        memory[r] = memory[n + 2 + r]


@cached_njit
def _accumulate(parameters, width, on_state, on_input, n, m, memory, observed, out):  # pragma: no cover
    """out += (entries on_state.. of the law) . z + (entries on_input..) . y for every copy."""
    for k in range(n):
        _add(parameters, width, on_state + k, memory[k], out)
    for j in range(m - 1):
        _add(parameters, width, on_input + j, observed[j], out)
    _add(parameters, width, on_input + m - 1, memory[n], out)  # the last force


@cached_njit
def _add(parameters, width, entry, values, out):  # pragma: no cover - compiled
    """out += entry's weight (one, or one per copy) x values, copy by copy."""
    base = 2 + entry * width
    if width == 1:
        weight = parameters[base]
        if weight != 0.0:
            for i in range(out.shape[0]):
                out[i] += weight * values[i]
    else:
        for i in range(out.shape[0]):
            out[i] += parameters[base + i] * values[i]
