"""The recurrent hybrid network of Yildirim (2004), Section 3.2, Eqs. (3)-(5), in torch.

This is the network of record: training, saved weights and the reference
gradient (``torch.autograd``) all use it. ``controllers.rtrl`` runs the same
equations step by step in numpy for the control loop, and a test shows both
agree to 1e-12 in float64.

At discrete time t, with input u(t), output y(t), linear hidden part x1(t) and
non-linear hidden part x2(t):

    x1(t+1) = WI1 u(t+1) + beta x1(t) + alpha J1 y(t)          (3)
    x2(t+1) = F{WI2 u(t+1) + beta x2(t) + alpha J2 y(t)}       (4)
    y(t+1)  = WH1 x1(t+1) + WH2 x2(t+1)                        (5)

J1 (nH1 x nO) and J2 (nH2 x nO) are all ones; alpha (output feedback) and beta
(self-feedback) are fixed gains, not trained (Table 2: 0.8 each); F is tanh.
The state starts at x1 = x2 = 0, y = 0.
"""

from __future__ import annotations

import dataclasses
import warnings

import torch
from torch import nn

WEIGHT_NAMES = ("WI1", "WI2", "WH1", "WH2")
FORMAT = "quarter-bus/recurrent-hybrid"
FORMAT_VERSION = 1


@dataclasses.dataclass(frozen=True)
class Sizes:
    """Layer sizes: inputs nI, linear hidden nH1, non-linear hidden nH2, outputs nO."""

    n_inputs: int
    n_linear: int
    n_nonlinear: int
    n_outputs: int = 1

    def shapes(self) -> dict[str, tuple[int, int]]:
        """The shape of each weight matrix, by name."""
        return {
            "WI1": (self.n_linear, self.n_inputs),
            "WI2": (self.n_nonlinear, self.n_inputs),
            "WH1": (self.n_outputs, self.n_linear),
            "WH2": (self.n_outputs, self.n_nonlinear),
        }


class RecurrentHybrid(nn.Module):
    """Eqs. (3)-(5): a hidden layer of ``n_linear`` linear and ``n_nonlinear`` tanh neurons.

    Args:
        sizes: layer sizes.
        alpha: output-feedback gain (Table 2: 0.8).
        beta: hidden self-feedback gain (Table 2: 0.8).
        dtype: torch dtype of the weights (float64 for the control loop).
    """

    def __init__(self, sizes: Sizes, alpha: float, beta: float, dtype=torch.float64):
        super().__init__()
        self.sizes = sizes
        self.alpha = float(alpha)
        self.beta = float(beta)
        for name, shape in sizes.shapes().items():
            self.register_parameter(name, nn.Parameter(torch.zeros(shape, dtype=dtype)))

    def initial_state(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(x1, x2, y) at rest: all zero."""
        dtype = self.WI1.dtype
        return (torch.zeros(self.sizes.n_linear, dtype=dtype),
                torch.zeros(self.sizes.n_nonlinear, dtype=dtype),
                torch.zeros(self.sizes.n_outputs, dtype=dtype))

    def step(self, u: torch.Tensor, state):
        """One step of Eqs. (3)-(5): returns y(t+1) and the new state (x1, x2, y)."""
        x1, x2, y = state
        feedback = self.alpha * y.sum()  # alpha J y(t): every hidden neuron gets alpha * sum(y)
        x1 = self.WI1 @ u + self.beta * x1 + feedback
        x2 = torch.tanh(self.WI2 @ u + self.beta * x2 + feedback)
        y = self.WH1 @ x1 + self.WH2 @ x2
        return y, (x1, x2, y)

    def forward(self, inputs: torch.Tensor, state=None):
        """Runs a sequence ``inputs`` of shape (T, nI); returns outputs (T, nO) and the last state."""
        state = self.initial_state() if state is None else state
        outputs = []
        for u in inputs:
            y, state = self.step(u, state)
            outputs.append(y)
        return torch.stack(outputs), state

    def recurrence_gain(self) -> float:
        """beta + alpha * (||WH1||_1 + ||WH2||_1): a bound on the state Jacobian's inf-norm.

        Below 1 the recurrence of Eqs. (3)-(5) is a contraction for any input
        (|tanh'| <= 1), so x1, x2 and y stay bounded whenever u does.
        """
        norm = self.WH1.detach().abs().sum() + self.WH2.detach().abs().sum()
        return self.beta + self.alpha * float(norm)


def initialise(network: RecurrentHybrid, seed: int, scale: float) -> None:
    """Fills the weights with uniform values in [-scale, scale] from ``seed`` (reproducible)."""
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for name in WEIGHT_NAMES:
            weight = getattr(network, name)
            weight.copy_((torch.rand(weight.shape, generator=generator, dtype=weight.dtype) * 2 - 1) * scale)


# -- weights files ------------------------------------------------------------------------
# A weights file is a torch.save'd dict of plain data and tensors, read back with
# torch.load(weights_only=True) (no arbitrary pickle):
#   format, version, sizes {n_inputs, n_linear, n_nonlinear, n_outputs}, alpha, beta,
#   inputs [sensor names], weights {WI1, WI2, WH1, WH2: float64 tensors},
#   config (the configuration that made them, plain data), training (how, plain data).


def flat_weights(network: RecurrentHybrid):
    """theta = [WI1, WI2, WH1, WH2], each row-major, as a float64 numpy vector."""
    return torch.cat([getattr(network, n).detach().reshape(-1) for n in WEIGHT_NAMES]).to(torch.float64).numpy()


def set_flat_weights(network: RecurrentHybrid, theta) -> None:
    """The inverse of ``flat_weights``."""
    theta = torch.as_tensor(theta, dtype=torch.float64)
    offset = 0
    with torch.no_grad():
        for name in WEIGHT_NAMES:
            weight = getattr(network, name)
            weight.copy_(theta[offset: offset + weight.numel()].reshape(weight.shape))
            offset += weight.numel()


def save_weights(path, network: RecurrentHybrid, inputs, config: dict, training: dict) -> None:
    """Writes ``network``'s weights with what made them; the file appears whole or not at all."""
    import os
    import pathlib
    import tempfile

    path = pathlib.Path(path)
    document = {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "sizes": dataclasses.asdict(network.sizes),
        "alpha": network.alpha,
        "beta": network.beta,
        "inputs": list(inputs),
        "weights": {name: getattr(network, name).detach().clone() for name in WEIGHT_NAMES},
        "config": config,
        "training": training,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(handle, "wb") as stream:
            torch.save(document, stream)
        os.chmod(temporary, 0o644)  # mkstemp makes it private; a weights file is for sharing
        os.replace(temporary, path)
    except BaseException:
        os.unlink(temporary)
        raise


class WeightsError(ValueError):
    """A weights file that cannot be used; the message is one line naming the file."""


def load_weights(path) -> dict:
    """Reads a weights file written by ``save_weights`` and checks its form (not its sizes).

    Raises:
        WeightsError: missing, unreadable, corrupt, or not this network's weights.
    """
    import pathlib

    path = pathlib.Path(path)
    try:
        found = path.exists()
    except (OSError, ValueError) as error:  # a name too long, a NUL character
        raise WeightsError(f"{str(path)[:80]!r}: cannot read weights file: {getattr(error, 'strerror', None) or error}") from None
    if not found:
        raise WeightsError(f"{path}: weights file not found")
    if not path.is_file():  # a folder, /dev/zero or a pipe (torch.load would wait on a pipe for ever)
        raise WeightsError(f"{path}: not a regular file; a weights file is written by python -m sim.train")
    try:
        with warnings.catch_warnings():  # torch warns about foreign pickles; the error below says it
            warnings.simplefilter("ignore")
            document = torch.load(path, map_location="cpu", weights_only=True)
    except OSError as error:
        raise WeightsError(f"{path}: cannot read weights file: {error.strerror or error}") from None
    except Exception as error:  # torch raises many kinds for a damaged file
        raise WeightsError(f"{path}: not a readable torch weights file ({type(error).__name__})") from None
    if not isinstance(document, dict) or document.get("format") != FORMAT:
        found = document.get("format") if isinstance(document, dict) else type(document).__name__
        raise WeightsError(f"{path}: not recurrent-hybrid weights (format {found!r}, expected {FORMAT!r})")
    if document.get("version") != FORMAT_VERSION:
        raise WeightsError(f"{path}: weights format version {document.get('version')!r}, expected {FORMAT_VERSION}")
    weights = document.get("weights")
    if not isinstance(weights, dict) or set(weights) != set(WEIGHT_NAMES):
        raise WeightsError(f"{path}: weights must hold exactly {', '.join(WEIGHT_NAMES)}")
    for name in WEIGHT_NAMES:
        tensor = weights[name]
        if not isinstance(tensor, torch.Tensor) or tensor.dim() != 2:
            raise WeightsError(f"{path}: {name} is not a matrix")
        if tensor.layout != torch.strided or tensor.device.type != "cpu" or not tensor.dtype.is_floating_point:
            raise WeightsError(f"{path}: {name} must be a dense real floating-point CPU matrix, "
                               f"not {tensor.dtype} {tensor.layout} on {tensor.device.type}")
        if not bool(torch.isfinite(tensor).all()):
            raise WeightsError(f"{path}: {name} holds non-finite values")
    # The fields the controller compares with its config: of the types save_weights writes.
    inputs = document.get("inputs")
    if not (isinstance(inputs, (list, tuple)) and all(isinstance(item, str) for item in inputs)):
        raise WeightsError(f"{path}: inputs must be a list of sensor names, not {_shown(inputs)}")
    for key in ("alpha", "beta"):
        value = document.get(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value != value or abs(value) == float("inf"):
            raise WeightsError(f"{path}: {key} must be a finite number, not {_shown(value)}")
    return document


def _shown(value) -> str:
    text = f"{type(value).__name__} {value!r}"
    return text if len(text) <= 60 else f"{text[:60]}..."
