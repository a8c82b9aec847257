"""The coupled neural scheme (``controllers.nn_coupled``: one recurrent hybrid network for the whole bus) as
the compiled loops run it: one network per copy, learning on line.

``NeuralCoupled.__call__`` per copy, in its order: the inputs u (station by station, each observation times
its inverse scale), F_P,c = -Kp (Y1 - Y2)_c at every corner, the network's forward pass and, learning on
line, its RTRL step on the errors F_P,c / force_scale_n (``controllers.rtrl_coupled.forward_step`` and
``learn_step``, the functions ``CoupledRTRLKernel`` calls), then F_c = clip(F_P,c + force_scale_n y_c).
The same operations on the same operands: each copy's forces and weights are its episode loop's bit for
bit (tests/test_batch_nn_coupled.py).

Each copy's network is a row of ``memory`` (``memory_for``, the layout ``_layout`` says): its weights,
momentum, hidden state, outputs, the sensitivities S and Q, the kernel's scratch, and the last (F_P, F_NN)
(the controller's ``components``). ``hand_back`` makes those networks kernels again, as the episode leaves
its own. The law reads the corners' observations only (no body observation), so the quarter bus's
one station (``controllers.one_station``) runs it too, in ``run_heave``; its parameters
(``parameters_and_reason``) hold the sizes and constants, the input rows, the inverse scales, the
output-feedback pattern, the learning mask and the initial weights.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.numba_cache import cached_njit
from controllers.rtrl_coupled import CoupledRTRLKernel, forward_step, learn_step
from sim.batch import loop_kernels
from sim.suite.layout import OBSERVATIONS

_ROWS = list(OBSERVATIONS)  # the compiled loops' observation rows
_HEADER = 15  # the scalar parameters before the input rows
_METHODS = ("__call__", "reset", "clip", "keep_learnt")


def _network_of(controller):
    """The ``NeuralCoupled`` of ``controller``: itself, or on the quarter bus the one ``OneStation`` wraps."""
    from controllers.one_station import OneStation

    return controller.coupled if type(controller) is OneStation else controller


def parameters_and_reason(controller) -> tuple[np.ndarray | None, str]:
    """The law's parameters of ``controller`` when it is the library's ``NeuralCoupled`` (on the quarter bus
    behind ``OneStation``, its one station; a subclass that changes how it computes its force keeps the
    episode loop), and why; (None, "") for any other controller."""
    from controllers.nn_coupled import NeuralCoupled

    controller = _network_of(controller)
    if not isinstance(controller, NeuralCoupled):
        return None, ""
    kind = type(controller)
    changed = [name for name in _METHODS if getattr(kind, name) is not getattr(NeuralCoupled, name)]
    if changed:
        return None, f"{kind.__name__}: its own {', '.join(changed)}, which the compiled loop does not run"
    p, kernel, layout = controller.params, controller.kernel, controller.layout
    bound = math.nan if p.recurrence_bound is None else float(p.recurrence_bound)
    header = [layout.n_stations, layout.n_inputs, kernel.n_linear, kernel.n_hidden, kernel.alpha, kernel.beta,
              p.force_scale_n, p.kp, float(p.learn_online), p.learning_rate, p.momentum,
              float(p.update == "normalised"), p.leakage, bound, float(kernel.bound_per_output)]
    assert len(header) == _HEADER
    parameters = np.concatenate([np.array(header, dtype=float),
                                 [float(_ROWS.index(name)) for name in controller.input_names],
                                 controller._inverse_scales,  # noqa: SLF001 - the scales its __call__ multiplies by
                                 kernel.feedback_of.astype(float), kernel.free.astype(float), kernel.theta])
    return parameters, (f"law nn_coupled ({layout.n_stations} x {layout.n_inputs} inputs, {kernel.n_linear} + "
                        f"{kernel.n_nonlinear} hidden, coupling {p.coupling}, output feedback {p.output_feedback}, "
                        f"{'learning on line' if p.learn_online else 'frozen'}; a network per copy)")


def needs_accelerations(parameters: np.ndarray) -> bool:
    """Whether the network reads an accelerometer."""
    rows = parameters[_HEADER:_HEADER + int(parameters[1])]
    return bool(np.isin(rows, [_ROWS.index("body_acceleration"), _ROWS.index("wheel_acceleration")]).any())


def _sizes(parameters: np.ndarray) -> tuple[int, int, int, int]:
    """(outputs = stations, all inputs, hidden neurons, weights) of the network."""
    n_out, n_inputs, n = int(parameters[0]), int(parameters[0] * parameters[1]), int(parameters[3])
    return n_out, n_inputs, n, n * n_inputs + n_out * n


def _layout(parameters: np.ndarray) -> dict[str, tuple[int, int]]:
    """Each array's (start, length) in a copy's row of ``memory``."""
    n_out, n_inputs, n, n_params = _sizes(parameters)
    sizes = dict(theta=n_params, velocity=n_params, h=n, y=n_out, S=n * n_params, Q=n_out * n_params, a=n,
                 qsum=n_params, gram=n_out * n_out, x=n_out, error=n_out, u=n_inputs, force_p=n_out,
                 force_nn=n_out)
    starts = np.cumsum([0, *sizes.values()])
    return {name: (int(start), size) for (name, size), start in zip(sizes.items(), starts)}


def memory_for(parameters: np.ndarray, copies: int) -> np.ndarray:
    """A row per copy: the controller's weights, everything else at rest (as ``NeuralCoupled.reset``)."""
    layout = _layout(parameters)
    start, size = layout["theta"]
    memory = np.zeros((copies, sum(length for _, length in layout.values())))
    memory[:, start:start + size] = parameters[-size:]
    return memory


def hand_back(controller, parameters: np.ndarray, memory: np.ndarray) -> list[CoupledRTRLKernel]:
    """Every copy's network as a ``CoupledRTRLKernel`` as its episode leaves the controller's (weights,
    momentum, state, sensitivities); with one copy the controller's own kernel and ``components`` are set
    to it, the controller then as its episode leaves it. One controller holds one network, so with several
    copies the list is the hand-back (``keep_learnt`` of a copy: ``controller.kernel.theta[:] = kernel.theta``)."""
    controller = _network_of(controller)
    layout, own = _layout(parameters), controller.kernel
    kernels = []
    for row in memory:
        kernel = own if len(memory) == 1 else CoupledRTRLKernel(
            own.n_inputs, own.n_linear, own.n_nonlinear, own.n_outputs, own.alpha, own.beta, own.theta,
            own.feedback_of, own.free)
        for name in ("theta", "velocity", "h", "y", "S", "Q"):
            start, size = layout[name]
            target = getattr(kernel, name)
            target[...] = row[start:start + size].reshape(target.shape)  # in place: WI and WH view theta
        kernels.append(kernel)
    if len(memory) == 1:
        (p0, n_out), (q0, _) = layout["force_p"], layout["force_nn"]
        controller.components = (memory[0, p0:p0 + n_out].copy(), memory[0, q0:q0 + n_out].copy())
    return kernels


@cached_njit(fastmath=False)
def step(parameters, memory, limit, observed, force):  # pragma: no cover - compiled
    """Every copy's corner forces into ``force`` (copy i's corner c at i p + c, clipped by ``limit``, NaN:
    none); ``observed``: the station observations (rows ``sim.suite.layout.OBSERVATIONS``), a column per
    corner of every copy."""
    n_out, per_station, n_linear, n = int(parameters[0]), int(parameters[1]), int(parameters[2]), int(parameters[3])
    alpha, beta, scale, kp = parameters[4], parameters[5], parameters[6], parameters[7]
    learn, learning_rate, momentum = parameters[8] != 0.0, parameters[9], parameters[10]
    normalised, leakage, bound = parameters[11] != 0.0, parameters[12], parameters[13]
    per_output = parameters[14] != 0.0
    n_inputs = n_out * per_station
    n_params = n * n_inputs + n_out * n
    scales = _HEADER + per_station
    f0 = scales + per_station
    feedback_of = parameters[f0:f0 + n].astype(np.int64)
    free = parameters[f0 + n:f0 + n + n_params] != 0.0
    h0 = 2 * n_params  # the order of _layout
    y0 = h0 + n
    s0 = y0 + n_out
    q0 = s0 + n * n_params
    a0 = q0 + n_out * n_params
    qs0 = a0 + n
    g0 = qs0 + n_params
    x0 = g0 + n_out * n_out
    e0 = x0 + n_out
    u0 = e0 + n_out
    p0 = u0 + n_inputs
    nn0 = p0 + n_out
    for i in range(memory.shape[0]):
        row = memory[i]
        theta = row[:n_params]
        u, force_p, force_nn = row[u0:p0], row[p0:nn0], row[nn0:nn0 + n_out]
        for s in range(n_out):
            for k in range(per_station):
                u[s * per_station + k] = observed[int(parameters[_HEADER + k]), i * n_out + s] * parameters[scales + k]
            force_p[s] = -kp * observed[0, i * n_out + s]  # R = 0: -Kp (Y1 - Y2)
        y = row[y0:s0]
        q = row[q0:a0].reshape((n_out, n_params))
        forward_step(theta[:n * n_inputs].reshape((n, n_inputs)), theta[n * n_inputs:].reshape((n_out, n)),
                     row[h0:y0], row[s0:q0].reshape((n, n_params)), q, row[a0:qs0], y, row[qs0:g0], u,
                     feedback_of, alpha, beta, n_linear)
        for s in range(n_out):
            force_nn[s] = scale * y[s]
        if learn:
            error = row[e0:u0]
            for s in range(n_out):
                error[s] = force_p[s] / scale
            learn_step(theta, row[n_params:h0], q, free, error, row[g0:x0].reshape((n_out, n_out)), row[x0:e0],
                       row[qs0:g0], learning_rate, momentum, normalised, leakage, bound, alpha, beta, n * n_inputs, n,
                       per_output)
        for s in range(n_out):
            force[i * n_out + s] = loop_kernels.clip(force_p[s] + force_nn[s], limit)
