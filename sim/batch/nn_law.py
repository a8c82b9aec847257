"""The paper's network (``controllers.nn``, Fig. 3) as the compiled batched loops run it: F = F_fb + F_NN,
learning on line, one network per copy (or per bus corner).

``NeuralController._call_batch`` on arrays of n buses, per bus and in its order: the inputs u = value x
inverse scale, the teacher's F_fb = -gain x its observation (the P term of Fig. 3, or the skyhook
teacher's -c_sky Y1'), the network's forward pass and on-line RTRL step from the error F_fb / scale
(``controllers.rtrl_compiled.step_one``, the single kernel's own functions, which
``CompiledRTRLBatch`` runs too), then F = clip(F_fb + scale x y). Every operation is the numpy code's,
on the same operands, so each copy's forces and weights are the Python loop's bit for bit.

Each network's state is a row of ``memory`` (``memory_for``): its weights, momentum, RTRL
sensitivities, hidden state and last output, and two buffers (the pre-activations, the inputs), the
layout ``_layout`` says;
``hand_back`` gives the controller those networks at the end, as its own ``batch``, as the
Python loop leaves it. The lqr teacher keeps the Python loop (its tyre estimator has its own state).
"""

from __future__ import annotations

import sys

import numpy as np

from controllers.numba_cache import cached_njit
from controllers.rtrl_compiled import CompiledRTRLBatch, step_one
from sim.batch import loop_kernels
from sim.suite.layout import OBSERVATIONS

_ROWS = list(OBSERVATIONS)  # the compiled loops' observation rows
_HEADER = 14  # the scalar parameters before the input rows, the inverse scales and the weights


def parameters_and_reason(controller) -> tuple[np.ndarray | None, str]:
    """The law's parameters of ``controller`` when it is the library's ``NeuralController`` (a subclass
    that changes how it computes its force keeps the Python loop), and why; (None, "") for any other."""
    nn_module = sys.modules.get("controllers.nn")  # not imported: no NeuralController exists (and torch stays out)
    if nn_module is None or not isinstance(controller, nn_module.NeuralController):
        return None, ""
    NeuralController, kind = nn_module.NeuralController, type(controller)
    changed = [name for name in ("__call__", "_call_batch", "feedback", "reset", "reset_state", "teacher_and_inputs")
               if getattr(kind, name) is not getattr(NeuralController, name)]
    if changed:
        return None, f"{kind.__name__}: its own {', '.join(changed)}, which the compiled loop does not run"
    teacher, inputs, inverse_scales = controller.teacher_and_inputs()
    if teacher is None:
        return None, "nn with teacher lqr: its teacher's tyre estimator is not compiled"
    p, sizes = controller.params, controller.sizes
    bound = np.nan if p.recurrence_bound is None else float(p.recurrence_bound)
    header = [sizes.n_inputs, p.n_linear, p.n_linear + p.n_nonlinear, p.alpha, p.beta, p.force_scale_n,
              _ROWS.index(teacher[0]), teacher[1], float(p.learn_online), p.learning_rate, p.momentum,
              float(p.update == "normalised"), p.leakage, bound]
    assert len(header) == _HEADER
    parameters = np.concatenate([np.array(header, dtype=float), [float(_ROWS.index(name)) for name in inputs],
                                 inverse_scales, controller.kernel.theta])
    return parameters, (f"law nn ({sizes.n_inputs} inputs, {p.n_linear} + {p.n_nonlinear} hidden, teacher "
                        f"{p.teacher}, {'learning on line' if p.learn_online else 'frozen'})")


def needs_accelerations(parameters: np.ndarray) -> bool:
    """Whether the network reads an accelerometer (the quarter bus then runs a forward pass per step)."""
    rows = parameters[_HEADER:_HEADER + int(parameters[0])]
    return bool(np.isin(rows, [_ROWS.index("body_acceleration"), _ROWS.index("wheel_acceleration")]).any())


def _layout(parameters: np.ndarray) -> dict[str, tuple[int, int]]:
    """Each state array's (start, length) in a network's row of ``memory``."""
    n_inputs, n = int(parameters[0]), int(parameters[2])
    n_params = n * n_inputs + n
    sizes = dict(theta=n_params, velocity=n_params, q=n_params, h=n, a=n, S=n * n_params, y=1, u=n_inputs)
    starts = np.cumsum([0, *sizes.values()])
    return {name: (int(start), size) for (name, size), start in zip(sizes.items(), starts)}


def memory_for(parameters: np.ndarray, networks: int) -> np.ndarray:
    """A row per network (copy, or bus corner in the force's order): the weights the controller holds,
    everything else at rest, as ``CompiledRTRLBatch`` starts."""
    layout = _layout(parameters)
    start, size = layout["theta"]
    memory = np.zeros((networks, sum(length for _, length in layout.values())))
    memory[:, start:start + size] = parameters[-size:]
    return memory


def hand_back(controller, parameters: np.ndarray, memory: np.ndarray) -> None:
    """Makes the networks of ``memory`` the controller's ``batch``, as the Python loop leaves it (the
    weights each learnt: what ``keep_learnt`` averages; ``components`` stays at rest: the loop keeps no F_P, F_NN)."""
    p = controller.params
    batch = CompiledRTRLBatch(memory.shape[0], int(parameters[0]), p.n_linear, p.n_nonlinear, p.alpha, p.beta,
                              parameters[-_layout(parameters)["theta"][1]:])
    for name, (start, size) in _layout(parameters).items():
        if name not in ("a", "u"):  # those two are scratch, written before they are read each step
            target = getattr(batch, name)
            target[...] = memory[:, start:start + size].reshape(target.shape)
    controller.adopt_batch(batch)


def hand_back_one(controller, parameters: np.ndarray, memory: np.ndarray) -> None:
    """Makes the one network of ``memory`` the controller's own ``kernel``, as the lean loop's single calls
    leave it (``sim.batch.compiled_episode``: one quarter bus); ``components`` stays at rest, as in ``hand_back``."""
    kernel = controller.kernel
    row = memory[0]
    for name, (start, size) in _layout(parameters).items():
        if name == "y":
            kernel.y = float(row[start])
        elif name not in ("a", "u"):  # scratch, as in hand_back
            target = getattr(kernel, name)
            target[...] = row[start:start + size].reshape(target.shape)  # in place: WI and WH view theta


@cached_njit(fastmath=False)
def step(parameters, memory, limit, observed, force):  # pragma: no cover - compiled
    """Every network's force into ``force`` (module text); ``observed``: a column per network, its rows
    ``sim.suite.layout.OBSERVATIONS``; ``limit``: the controller's force limit (NaN: none)."""
    n_inputs, n_linear, n = int(parameters[0]), int(parameters[1]), int(parameters[2])
    alpha, beta, scale = parameters[3], parameters[4], parameters[5]
    teacher, gain, learn = int(parameters[6]), parameters[7], parameters[8] != 0.0
    learning_rate, momentum, normalised = parameters[9], parameters[10], parameters[11] != 0.0
    leakage, bound = parameters[12], parameters[13]
    scales = _HEADER + n_inputs
    n_params = n * n_inputs + n
    h0 = 3 * n_params  # the order of _layout: theta, velocity, q, h, a, S, y, u
    s0 = h0 + 2 * n
    y0 = s0 + n * n_params
    for c in range(force.shape[0]):
        row = memory[c]
        u = row[y0 + 1:y0 + 1 + n_inputs]
        for k in range(n_inputs):
            u[k] = observed[int(parameters[_HEADER + k]), c] * parameters[scales + k]
        feedback = -gain * observed[teacher, c]
        y = step_one(row[:n_params], row[n_params:2 * n_params], row[h0:h0 + n], row[s0:y0].reshape((n, n_params)),
                     row[2 * n_params:h0], row[h0 + n:s0], u, row[y0], feedback / scale, learn, learning_rate,
                     momentum, normalised, leakage, bound, alpha, beta, n_linear)
        row[y0] = y
        force[c] = loop_kernels.clip(feedback + scale * y, limit)
