"""The PPO policies (``controllers.rl``, ``controllers.rl_coupled``) as the compiled loops run them.

``PolicyRunner`` per network, in its order: every policy period (``hold`` control periods; the
controller's call count) the frame (the observation's values in the file's order) joins the last
``history`` frames (the first call repeats it ``history`` times), the stacked frames are divided by
the file's scales, run through the actor (tanh layers, then a linear output layer), the outputs
clipped to [-1, 1] and multiplied by the force scale (a non-finite force: NaN); the forces are
held in between, and each call's force is the controller's ``clip`` of the held one.

- ``rl`` (code ``RL``): a network per station column of the loop (a copy, or a bus corner; on the bus
  the decoupled controller's one vectorised instance runs every corner's frames, row by row), its frame
  that station's six observations; ``rl_coupled`` on the quarter bus (``controllers.one_station``:
  its one station's sensors) is the same law.
- ``rl_coupled`` on the half and full bus (``RL_COUPLED``): a network per copy, its frame every
  station observation over the corners (kind by kind, corner by corner) then the body's
  (``sim.suite.layout.body_observation_names``), its outputs the corners' forces.

The forward pass sums each neuron's products in index order, then adds the bias; torch's matrix
product (BLAS) sums in another order, so the forces agree to rounding, not bit for bit
(tests/test_compiled_rl.py holds the traces to the episode loop's within 1e-12 of each column's peak).

Parameters (``parameters_and_reason``): the header (outputs per network, frame length, history, hold,
force scale, layers), the layer widths, the frame's entries (e < 6 p: observation kind e // p of the
network's corner e % p; else body row e - 6 p), the scales, then each layer's weights (row-major,
out x in) and bias. Memory (``memory_for``): a row per network: the call count, the held forces and
the frames. A policy step runs every network's layer at once, a column per network (each network's
sums still in index order), so that the products vectorise over the networks.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.numba_cache import cached_njit
from sim.batch import loop_kernels
from sim.suite.layout import OBSERVATIONS, body_observation_names

_ROWS = list(OBSERVATIONS)
_HEADER = 6  # outputs, frame length, history, hold, force scale, layers; then the layers + 1 widths
_ACCELERATIONS = ("body_acceleration", "wheel_acceleration", "heave_acceleration", "pitch_acceleration",
                  "roll_acceleration")


def _policy_of(controller):
    """(the controller that holds the policy, whether it is a whole-vehicle one of a bus) or (None, False)."""
    from controllers.one_station import OneStation
    from controllers.rl import RLController
    from controllers.rl_coupled import RLCoupled

    inner = controller.coupled if type(controller) is OneStation else controller
    if isinstance(inner, RLController):
        return inner, False
    if isinstance(inner, RLCoupled):
        return inner, inner is controller and inner.vehicle.name != "quarter_bus"
    return None, False


def parameters_and_reason(controller) -> tuple[np.ndarray | None, bool, str]:
    """(the law's parameters or None, whether it is a bus's whole-vehicle law, why) of ``controller`` when it
    is the library's ``RLController`` or ``RLCoupled`` (on the quarter bus behind ``OneStation``); a subclass
    that changes how it computes its force keeps the episode loop. (None, False, "") for any other."""
    inner, coupled = _policy_of(controller)
    if inner is None:
        return None, False, ""
    import torch  # loaded already: the controller's network is torch's

    from controllers.rl import PolicyRunner, RLController
    from controllers.rl_coupled import RLCoupled

    name = "rl" if isinstance(inner, RLController) else "rl_coupled"
    base = RLController if isinstance(inner, RLController) else RLCoupled
    kind = type(inner)
    changed = [name for name in ("__call__", "reset") if getattr(kind, name) is not getattr(base, name)]
    if type(inner.policy) is not PolicyRunner:
        changed.append("policy runner")
    if changed:
        return None, False, f"{kind.__name__}: its own {', '.join(changed)}, which the compiled loop does not run"
    runner = inner.policy
    layers = list(runner.network)
    linear = layers[::2]
    if not all(type(layer) is torch.nn.Linear for layer in linear) or \
            not all(type(layer) is torch.nn.Tanh for layer in layers[1::2]) or len(layers) % 2 == 0:
        return None, False, f"{name}: a network other than tanh layers and a linear output"
    weights = [(layer.weight.detach().double().numpy(), layer.bias.detach().double().numpy()) for layer in linear]
    widths = [weights[0][0].shape[1], *(w.shape[0] for w, _ in weights)]
    if coupled:
        corners = len(inner.corners)
        station = set(_ROWS)
        body = list(body_observation_names(inner.vehicle.name))
        entries = [float(_ROWS.index(key) * corners + c) if key in station else float(6 * corners + body.index(key))
                   for key in inner.keys for c in (range(corners) if key in station else (0,))]
        outputs = corners
    else:
        names = inner.names if isinstance(inner, RLController) else inner.keys
        entries, outputs = [float(_ROWS.index(name)) for name in names], 1
    assert widths[-1] == outputs and widths[0] == len(entries) * runner.history
    header = [outputs, len(entries), runner.history, runner.hold, runner.force_scale_n, len(weights)]
    assert len(header) == _HEADER
    parameters = np.concatenate([np.array(header + widths, dtype=float), entries, runner.scales,
                                 *(np.concatenate([w.ravel(), b]) for w, b in weights)])
    shape, frames = " x ".join(str(w) for w in widths), f"{runner.history} frame{'s' * (runner.history != 1)}"
    return parameters, coupled, (f"law rl policy ({name}: {shape} tanh MLP, {frames}, held "
                                 f"{runner.hold} control periods; "
                                 f"{'a network per copy' if coupled else 'a network per station'})")


def _sizes(parameters: np.ndarray) -> tuple[int, int, int, int, np.ndarray]:
    outputs, names, history, layers = (int(parameters[k]) for k in (0, 1, 2, 5))
    return outputs, names, history, layers, parameters[_HEADER:_HEADER + layers + 1].astype(np.int64)


def _entries(parameters: np.ndarray) -> np.ndarray:
    outputs, names, history, layers, _ = _sizes(parameters)
    start = _HEADER + layers + 1
    return parameters[start:start + names].astype(np.int64)


def memory_for(parameters: np.ndarray, networks: int) -> np.ndarray:
    """A row per network, at rest (``PolicyRunner.reset``: no frames, no calls; the held force 0)."""
    outputs, names, history, _, _ = _sizes(parameters)
    return np.zeros((networks, 1 + outputs + names * history))


def needs_accelerations(parameters: np.ndarray) -> bool:
    """Whether the frame holds an accelerometer (a station's or the body's)."""
    station, body = used_inputs(parameters, int(parameters[0]))
    return bool(np.isin(station, [2, 4]).any() or np.isin(body, [2, 5, 8]).any())


def used_inputs(parameters: np.ndarray, corners: int) -> tuple[np.ndarray, np.ndarray]:
    """(the station observations' kinds, the body's rows) a whole-vehicle law reads (``run_body`` gathers these)."""
    entries = _entries(parameters)
    kinds = np.unique(entries[entries < 6 * corners] // corners)
    return kinds.astype(np.int64), np.unique(entries[entries >= 6 * corners] - 6 * corners).astype(np.int64)


@cached_njit(fastmath=False)
def step(parameters, memory, limit, observed, body, force):  # pragma: no cover - compiled
    """Every network's forces into ``force`` (network i's output p at i outputs + p) as the controller's
    call gives them (module text); ``observed``: the station observations, a column per station of
    every network; ``body``: the body's, a column per network (read by a whole-vehicle law only)."""
    outputs, names, history, hold = int(parameters[0]), int(parameters[1]), int(parameters[2]), int(parameters[3])
    scale, layers = parameters[4], int(parameters[5])
    w0 = _HEADER
    e0 = w0 + layers + 1
    s0 = e0 + names
    p0 = s0 + names * history  # the first layer's weights
    size = names * history
    f0 = 1 + outputs  # memory: calls, held forces, frames
    i0 = f0 + size
    width = 0
    for k in range(layers + 1):
        width = max(width, int(parameters[w0 + k]))
    networks = memory.shape[0]
    if networks > 0 and memory[0, 0] % hold == 0.0:  # a policy step (every network's count is the same)
        layer_in = np.empty((width, networks))  # a column per network: each product runs over a row of
        layer_out = np.empty((width, networks))  # networks, which vectorises without reordering any sum
        for net in range(networks):
            row = memory[net]
            calls = row[0]
            frames = row[f0:i0]
            start = 0 if calls == 0.0 else size - names
            if calls != 0.0:  # the oldest frame out
                for k in range(size - names):
                    frames[k] = frames[k + names]
            for n in range(names):
                e = int(parameters[e0 + n])
                if e < 6 * outputs:
                    value = observed[e // outputs, net * outputs + e % outputs]
                else:
                    value = body[e - 6 * outputs, net]
                for k in range(start + n, size, names):  # the first call: every frame this one
                    frames[k] = value
            for k in range(size):
                layer_in[k, net] = frames[k] / parameters[s0 + k]
        offset = p0
        for layer in range(layers):
            n_in, n_out = int(parameters[w0 + layer]), int(parameters[w0 + layer + 1])
            bias = offset + n_out * n_in
            for o in range(n_out):  # each network's sum in index order, then the bias
                total = layer_out[o]
                for net in range(networks):
                    total[net] = 0.0
                for k in range(n_in):
                    weight = parameters[offset + o * n_in + k]
                    source = layer_in[k]
                    for net in range(networks):
                        total[net] += weight * source[net]
                b = parameters[bias + o]
                for net in range(networks):
                    value = total[net] + b
                    total[net] = math.tanh(value) if layer < layers - 1 else value
            offset = bias + n_out
            layer_in, layer_out = layer_out, layer_in
        for net in range(networks):
            for p in range(outputs):
                fraction = layer_in[p, net]
                if fraction < -1.0:
                    fraction = -1.0
                elif fraction > 1.0:
                    fraction = 1.0
                value = fraction * scale
                memory[net, 1 + p] = value if np.isfinite(value) else np.nan
    for net in range(networks):
        row = memory[net]
        row[0] = row[0] + 1.0
        for p in range(outputs):
            force[net * outputs + p] = loop_kernels.clip(row[1 + p], limit)
