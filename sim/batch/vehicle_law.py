"""A whole-vehicle controller of the half and full bus as the compiled bus loop runs it: its matrices, one step.

``sim.batch.linear_law`` gives a station law (one force from one station's observations); a
whole-vehicle controller (``controllers.coupled``) reads every corner and the body at once and
gives every corner's force. Where that law is linear it is given to ``sim.batch.compiled_loop``'s
``run_body`` as matrices on the inputs of one bus (``inputs``): the six station observations of
``sim.suite.layout.OBSERVATIONS`` at every corner (kind by kind, corner by corner), the body's
(``sim.suite.layout.body_observation_names``: heave, pitch, [roll], their rates and accelerations),
then every corner's force the controller itself gave last, clipped by its own limit:

    z_0 = S0 y_0 (the first call),   F_k = clip(C z_k + D y_k),   z_(k+1) = A z_k + B y_k,

F the corners' forces (C, D: a row per corner).

- ``modal_skyhook``, ``roll_skyhook``: static, F = pinv(T) Q with Q = -(c_heave Z', c_pitch theta',
  c_roll phi') (and -k_roll phi on the full bus), D's rows pinv(T)'s times the modal gains; only
  with ``saturation: clip`` (or no force limit): ``forces`` and ``accelerations`` solve a
  box-constrained least squares per step, which is not a matrix (they keep the episode loop).
- ``full_lqr``: F = -(P (d, t_k[, phi]) + V (body rates, Y2')), t_k each corner's tyre deflection
  estimated from Ft = m2 Y2'' - k1 d - c1 d' + F_(k-1) as ``FullLQR.measured`` does (exactly over
  each period: t_k = e t_(k-1) - (1 - e) (Ft_(k-1) + Ft_k) / (2 k2), t_0 = -Ft_0 / k2); state
  (t_(k-1), Ft_(k-1)) per corner, S0 so that the recurrence gives t_0; ``roll_angle: gyro`` too (phi
  read from the ``roll`` observation).

The products are summed in another order than the controllers' numpy code, so the loop agrees with the
episode loop to rounding (tests/test_batch_linear_law.py: 1e-12 of each trace column's peak, 1e-12
relative in every metric). One law serves every copy: the bus's copies run the controller designed on
the sweep's nominal bus (``sim.batch.batched``), as each run alone does.
"""

from __future__ import annotations

import numpy as np

from controllers.coupled_base import BODY_RATES
from controllers.numba_cache import cached_njit
from sim.suite.layout import OBSERVATIONS, body_observation_names


def inputs(corners, vehicle: str) -> tuple[str, ...]:
    """The names of a bus's law inputs: ``KIND[CORNER]`` of every station observation (kind by kind),
    the body's observations, then ``previous_force[CORNER]``."""
    return (*(f"{kind}[{c}]" for kind in OBSERVATIONS for c in corners), *body_observation_names(vehicle),
            *(f"previous_force[{c}]" for c in corners))


def matrices_and_reason(controller) -> tuple[tuple[np.ndarray, ...] | None, str]:
    """(A, B, C, D, S0) on ``inputs`` of a whole-vehicle ``controller`` of the bus in its library form,
    and why; (None, why not) where its law is not linear or is changed by a subclass; (None, "") for any
    other controller."""
    from controllers.base import Controller
    from controllers.coupled import FullLQR, ModalSkyhook, WholeVehicleController

    kind = type(controller)
    if not isinstance(controller, WholeVehicleController) or controller.body_dofs == ("heave",):
        return None, ""  # the quarter bus's one station: sim.batch.linear_law
    name = controller.name
    if kind.clip is not Controller.clip:
        return None, f"{name}: its own clip, which the compiled loop does not call"
    if isinstance(controller, ModalSkyhook) and all(getattr(kind, key) is getattr(ModalSkyhook, key)
                                                     for key in ("__call__", "modal_forces", "reset")):
        if controller.box is not None:
            return None, (f"{name}: saturation {controller.params.saturation} (a box-constrained least squares "
                          "each step, not a linear law)")
        return _modal_matrices(controller), f"law linear state space ({name}: static gain through pinv(T))"
    if isinstance(controller, FullLQR) and all(getattr(kind, key) is getattr(FullLQR, key)
                                               for key in ("__call__", "measured", "reset")):
        return _full_lqr_matrices(controller), f"law linear state space (full_lqr: gain and {len(controller.corners)} " \
                                               "tyre estimators)"
    return None, f"{name}: its law is not compiled (modal_skyhook, roll_skyhook and full_lqr are, by their matrices)"


def _columns(controller) -> dict[str, int]:
    vehicle = "full_bus" if controller.full else "half_bus"  # the body observations the bus has
    return {name: j for j, name in enumerate(inputs(controller.corners, vehicle))}


def _modal_matrices(controller) -> tuple[np.ndarray, ...]:
    """F = pinv(T) Q, Q_j = -c_j (body rate j) [- k_roll phi]: D's rows pinv(T)'s times -c_j."""
    column, p = _columns(controller), len(controller.corners)
    d = np.zeros((p, len(column)))
    distribution, damping = controller.distribution, controller.modal_damping
    for j, dof in enumerate(controller.body_dofs):
        d[:, column[BODY_RATES[dof]]] = distribution[:, j] * -damping[j]
    if controller.full and controller.params.k_roll:
        d[:, column["roll"]] = distribution[:, 2] * -controller.params.k_roll
    n_z = np.zeros((0, len(column)))
    return np.zeros((0, 0)), n_z, np.zeros((p, 0)), d, n_z


def _full_lqr_matrices(controller) -> tuple[np.ndarray, ...]:
    """``FullLQR``'s gains and tyre estimators (module text), state (t_(k-1), Ft_(k-1)) of every corner."""
    column, corners = _columns(controller), controller.corners
    p, m = len(corners), len(column)
    tyre_force = np.zeros((p, m))  # Ft_c = m2 Y2'' - k1 d - c1 d' + F_(k-1)
    for c, corner in enumerate(corners):
        for key, weight in (("wheel_acceleration", controller._m2[c]),  # noqa: SLF001 - its estimator's constants
                            ("suspension_deflection", -controller._k1[c]), ("suspension_velocity", -controller._c1[c]),  # noqa: SLF001
                            ("previous_force", 1.0)):
            tyre_force[c, column[f"{key}[{corner}]"]] = weight
    decay, k2 = controller._decay, controller._k2  # noqa: SLF001
    g = (1.0 - decay) / (2.0 * k2)
    estimate_state = np.hstack([np.diag(decay), np.diag(-g)])  # t_k = these z_k + estimate_input y_k
    estimate_input = -g[:, None] * tyre_force
    positions = controller.position_gain  # on (d, t[, phi])
    p_d, p_t = positions[:, :p], positions[:, p:2 * p]
    d = -p_t @ estimate_input
    for c, corner in enumerate(corners):
        d[:, column[f"suspension_deflection[{corner}]"]] -= p_d[:, c]
        d[:, column[f"wheel_velocity[{corner}]"]] -= controller.velocity_gain[:, len(controller.body_dofs) + c]
    for j, dof in enumerate(controller.body_dofs):
        d[:, column[BODY_RATES[dof]]] -= controller.velocity_gain[:, j]
    if controller.roll_from_gyro:
        d[:, column["roll"]] -= positions[:, 2 * p]
    a = np.vstack([estimate_state, np.zeros((p, 2 * p))])
    start = np.vstack([-tyre_force / k2[:, None], tyre_force])
    return a, np.vstack([estimate_input, tyre_force]), -p_t @ estimate_state, d, start


def pack(matrices: tuple[np.ndarray, ...]) -> np.ndarray:
    """The parameters ``step`` reads: n_z, the corners p, then (A, B, C, D, S0) flattened, row by row."""
    a, b, c, d, start = (np.asarray(x, dtype=float) for x in matrices)
    n, (p, m) = len(a), d.shape
    assert a.shape == (n, n) and b.shape == start.shape == (n, m) and c.shape == (p, n), "shapes"
    return np.concatenate([[float(n), float(p)], a.ravel(), b.ravel(), c.ravel(), d.ravel(), start.ravel()])


def _sizes(parameters: np.ndarray) -> tuple[int, int, int]:
    """(n_z, corners p, inputs m) of packed parameters (their length is 2 + n^2 + p n + m (2 n + p))."""
    n, p = int(parameters[0]), int(parameters[1])
    return n, p, (len(parameters) - 2 - n * n - p * n) // (2 * n + p)


def memory_width(parameters: np.ndarray) -> int:
    """Rows of state ``step`` keeps per copy: z, the corners' last forces, whether it has started, then its
    work rows: the next z, the inputs y, the forces (each a contiguous row over the copies)."""
    n, p, m = _sizes(parameters)
    return 2 * n + p + 1 + m + p


def used_inputs(parameters: np.ndarray, corners: int, body: int) -> tuple[np.ndarray, np.ndarray]:
    """(the station observations' kinds, the body observations' rows) the law reads (a nonzero weight):
    the compiled loop gathers only these."""
    n, p, m = _sizes(parameters)
    assert p == corners and m == 7 * p + body, "the law's inputs are not this bus's"
    entries = parameters[2 + n * n:]
    b, d, start = entries[:n * m], entries[n * m + p * n:n * m + p * n + p * m], entries[n * m + p * n + p * m:]
    used = np.any(np.vstack([b.reshape(n, m), d.reshape(p, m), start.reshape(n, m)]) != 0.0, axis=0)
    kinds = np.flatnonzero(used[:6 * corners].reshape(6, corners).any(axis=1))
    return kinds.astype(np.int64), np.flatnonzero(used[6 * corners:6 * corners + body]).astype(np.int64)


@cached_njit
def step(parameters, memory, observed, body, force):  # pragma: no cover - compiled
    """Every copy's corner forces before their clip into ``force`` (copy i's corner c at i p + c),
    advancing the states: the module text's recurrence on ``observed`` (the six station observations,
    a column per corner of every copy), ``body`` (the body's, a column per copy) and the last forces.
    ``memory`` (``memory_width`` rows, a column per copy): z, the last forces (the caller stores them,
    clipped), whether the law has started, then the next z, the inputs and the forces while they are
    computed. The inputs are first copied into rows of their own, so that every product runs over a
    contiguous row of copies (the compiler vectorises it); a zero weight is skipped, and each sum runs
    in index order: z's terms, then y's."""
    n, p = int(parameters[0]), int(parameters[1])
    nb, copies = body.shape[0], body.shape[1]
    m = 7 * p + nb
    b0 = 2 + n * n  # entries: A, B, C, D, S0
    c0 = b0 + n * m
    d0 = c0 + p * n
    s0 = d0 + p * m
    started, after = n + p, n + p + 1
    y0, f0 = after + n, after + n + m
    for kind in range(6):  # y: the station observations kind by kind, corner by corner, the body's, the last forces
        for c in range(p):
            row = memory[y0 + kind * p + c]
            for i in range(copies):
                row[i] = observed[kind, i * p + c]
    for r in range(nb):
        memory[y0 + 6 * p + r] = body[r]
    for c in range(p):
        memory[y0 + 6 * p + nb + c] = memory[n + c]
    for i in range(copies):
        if memory[started, i] == 0.0:  # the first call: z_0 = S0 y_0
            for r in range(n):
                total = 0.0
                for j in range(m):
                    total += parameters[s0 + r * m + j] * memory[y0 + j, i]
                memory[r, i] = total
            memory[started, i] = 1.0
    for c in range(p):
        _accumulate(parameters, c0 + c * n, d0 + c * m, n, m, memory, y0, memory[f0 + c])
    for r in range(n):
        _accumulate(parameters, 2 + r * n, b0 + r * m, n, m, memory, y0, memory[after + r])
    for r in range(n):
        memory[r] = memory[after + r]
    for c in range(p):
        out = memory[f0 + c]
        for i in range(copies):
            force[i * p + c] = out[i]


@cached_njit
def _accumulate(parameters, on_state, on_input, n, m, memory, y0, out):  # pragma: no cover - compiled
    """out = (entries on_state..) . z + (entries on_input..) . y (rows y0.. of memory), copy by copy."""
    out[:] = 0.0
    for k in range(n):
        weight = parameters[on_state + k]
        if weight != 0.0:
            _add(weight, memory[k], out)
    for j in range(m):
        weight = parameters[on_input + j]
        if weight != 0.0:
            _add(weight, memory[y0 + j], out)


@cached_njit
def _add(weight, values, out):  # pragma: no cover - compiled
    for i in range(out.shape[0]):
        out[i] += weight * values[i]
