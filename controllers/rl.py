"""The ``rl`` controller: a policy trained by ``python -m sim.train --ctrl rl`` (PPO, sim.envs.training).

The policy file holds the actor as a plain state_dict with the spaces it was trained
on (observation names, frames of history, scales, period, force scale) and is read
with ``torch.load(weights_only=True)``: tensors, numbers and strings, never pickled
objects. The controller does what the Gymnasium environment does (sim.envs): every
policy period (10 ms, a whole number of control periods) it stacks the last
``history`` observations, divides them by the file's scales, runs the network, clips
its output to [-1, 1] and multiplies by the file's force scale; the force is held in
between. It is vectorised: ``sim.batch`` runs it over many buses at once.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib

import numpy as np

from controllers.base import Controller
from controllers.registry import register
from sim.errors import UserError

POLICY_FORMAT = "quarter-bus rl policy v1"
DEFAULT_WEIGHTS = "controllers/weights/rl_default.pt"
_KEYS = ("format", "state_dict", "hidden", "activation", "observations", "history", "observation_scales",
         "control_period_s", "force_scale_n")


@dataclasses.dataclass(frozen=True)
class RLParams:
    """Attributes: weights: the policy file (``python -m sim.train --ctrl rl --out FILE``)."""

    weights: str = DEFAULT_WEIGHTS


def policy_network(inputs: int, hidden, activation: str = "tanh", outputs: int = 1):
    """The actor: inputs -> hidden layers (tanh) -> ``outputs`` (one per station), the force fractions before clipping."""
    import torch

    if activation != "tanh":
        raise ValueError(f"activation {activation!r}: only tanh is known")
    layers, width = [], inputs
    for size in hidden:
        layers += [torch.nn.Linear(width, int(size)), torch.nn.Tanh()]
        width = int(size)
    layers.append(torch.nn.Linear(width, int(outputs)))
    return torch.nn.Sequential(*layers).double()


def load_policy(path, observations, policy_format: str = POLICY_FORMAT, outputs: int = 1,
                key: str = "controllers.rl.weights") -> tuple[object, dict]:
    """Reads a policy file of ``policy_format`` for the observation names ``observations`` and
    ``outputs`` forces; returns (network, the file's data).

    Raises:
        UserError: the file is missing or not a policy file of that format, or it was trained on
            another observation space (one line naming the file and both spaces).
    """
    import torch

    from sim.config import resolve_path

    resolved = resolve_path(path)
    if not pathlib.Path(resolved).is_file():
        raise UserError(f"{key}: {str(path)!r}: no such policy file "
                        "(python -m sim.train --ctrl rl --out FILE writes one)")
    try:
        data = torch.load(resolved, map_location="cpu", weights_only=True)
    except Exception as error:  # not a torch file, or pickled objects weights_only refuses
        raise UserError(f"{resolved}: not a policy file torch.load(weights_only=True) can read: "
                        f"{type(error).__name__}: {str(error).splitlines()[0] if str(error) else ''}") from None
    if not isinstance(data, dict) or data.get("format") != policy_format or any(k not in data for k in _KEYS):
        found = data.get("format") if isinstance(data, dict) and isinstance(data.get("format"), str) else None
        raise UserError(f"{resolved}: not a {policy_format!r} file"
                        + (f" but a {found!r} one" if found else "") + " (python -m sim.train --ctrl rl writes one)")
    observations = list(observations)
    history = data["history"]
    trained = list(data["observations"])
    if trained != observations:
        raise UserError(f"{resolved}: the policy was trained on observations {trained} x {history} frames; this "
                        f"controller observes {observations}: another observation space")
    size = len(observations) * history
    state = data["state_dict"]
    first = state.get("0.weight")
    if first is None or first.ndim != 2 or first.shape[1] != size or len(data["observation_scales"]) != size:
        shape = None if first is None else tuple(first.shape)
        raise UserError(f"{resolved}: the network's input (weights {shape}) does not match its observation space "
                        f"of {len(observations)} sensors x {history} frames = {size}")
    for name, tensor in state.items():
        if not isinstance(tensor, torch.Tensor) or tensor.is_sparse or tensor.is_complex() \
                or not bool(torch.isfinite(tensor).all()):
            raise UserError(f"{resolved}: weights {name} must be finite real dense tensors")
    last = state.get(f"{2 * len(data['hidden'])}.weight")
    if last is None or last.ndim != 2 or last.shape[0] != outputs:
        shape = None if last is None else tuple(last.shape)
        raise UserError(f"{resolved}: the network's output (weights {shape}) is not {outputs} force(s)")
    network = policy_network(size, data["hidden"], data["activation"], outputs)
    try:
        network.load_state_dict({k: v.double() for k, v in state.items()})
    except RuntimeError as error:
        raise UserError(f"{resolved}: the weights do not fit the network of hidden sizes {data['hidden']}: "
                        f"{str(error).splitlines()[0]}") from None
    network.eval()
    return network, data


# Up to this many rows (buses or a bus's corners) a policy call runs on one thread (PolicyRunner.evaluate).
_ONE_THREAD_ROWS = 16


class PolicyRunner:
    """A policy file's network run as the Gymnasium environments run it (module text): ``forces(frame)`` on
    each policy period's frame (the observation's values in the file's order; one row per bus when batched)
    gives the forces, one column per output, that are then held for ``hold`` control periods.

    Raises:
        UserError: the policy's period is not a whole number of control periods.
    """

    def __init__(self, network, data: dict, control_period_s: float, weights):
        import torch

        self._torch = torch
        self.network = network
        self.history = int(data["history"])
        self.scales = np.asarray(data["observation_scales"], dtype=float)
        self.force_scale_n = float(data["force_scale_n"])
        self.policy_period_s = float(data["control_period_s"])
        ratio = self.policy_period_s / control_period_s
        if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise UserError(f"{weights}: the policy acts every {self.policy_period_s:g} s, which is not a whole "
                            f"number of control periods of {control_period_s:g} s (simulation.control_period_s)")
        self.hold = int(round(ratio))
        self.training = data.get("training", {})
        self.reset()

    def reset(self) -> None:
        self._frames = None

    def forces(self, frame: np.ndarray) -> np.ndarray:
        """(rows, outputs) forces, N, of ``frame`` (names,) or (rows, names): the last ``history`` frames
        scaled, through the network, clipped to [-1, 1], times the force scale (non-finite: NaN)."""
        if self._frames is None:
            self._frames = np.repeat(frame[..., None, :], self.history, axis=-2)
        else:
            self._frames = np.concatenate([self._frames[..., 1:, :], frame[..., None, :]], axis=-2)
        inputs = np.atleast_2d(self._frames.reshape(*frame.shape[:-1], -1) / self.scales)
        output = self.evaluate(self._torch.from_numpy(inputs))
        force = np.clip(output, -1.0, 1.0) * self.force_scale_n
        if not np.all(np.isfinite(force)):
            force = np.where(np.isfinite(force), force, math.nan)
        return force


    def evaluate(self, inputs):
        """The network on ``inputs`` (rows, size), without gradients. A few rows (a bus's corners) run on one
        thread: torch's intra-op threads cost ~1.4 ms of CPU a call for 4 rows on a busy 2-core machine
        (their wake-up and spin), 30 times the arithmetic, and give the same numbers for these sizes
        (tests/test_rl_threads.py); the process's thread count is restored after."""
        torch = self._torch
        threads = torch.get_num_threads()
        if 1 < len(inputs) <= _ONE_THREAD_ROWS and threads > 1:
            torch.set_num_threads(1)
            try:
                with torch.no_grad():
                    return self.network(inputs).numpy()
            finally:
                torch.set_num_threads(threads)
        with torch.no_grad():
            return self.network(inputs).numpy()


@register("rl")
class RLController(Controller):
    """Runs a trained policy (module text)."""

    Params = RLParams
    vectorised = True

    def __init__(self, params: RLParams, control_period_s: float, force_limit_n: float | None = None):
        super().__init__(params, control_period_s, force_limit_n)
        from sim.suite.tasks import OBSERVATIONS

        self.names = tuple(OBSERVATIONS)
        network, data = load_policy(params.weights, self.names)
        self.policy = PolicyRunner(network, data, control_period_s, params.weights)
        self.hold = self.policy.hold
        self.reset()

    def reset(self) -> None:
        self._calls = 0
        self.policy.reset()
        self._force = 0.0

    def __call__(self, observation):
        if self._calls % self.hold == 0:
            frame = np.stack([np.asarray(observation[name], dtype=float) for name in self.names], axis=-1)
            force = self.policy.forces(frame)[:, 0]
            self._force = float(force[0]) if frame.ndim == 1 else force
        self._calls += 1
        return self.clip(self._force)
