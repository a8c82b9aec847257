"""The parameter checks the paper's network shares between its decoupled and its coupled form.

Kept apart from ``controllers.nn`` so that checking (and importing ``controllers.coupled``) does not
import torch and numba, which only building a network needs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

UPDATES = ("plain", "normalised")  # the weight update of both networks (controllers.nn's module text)
ACTIVATIONS = ("tanh",)


def check_network_params(params, sensors, *, non_negative, counts, hidden_limit, per_station=False,
                         choices=()) -> None:
    """The checks of the decoupled and the coupled network's parameters (``controllers.nn.NeuralParams``,
    ``controllers.nn_coupled.NeuralCoupledParams``), which also make the inputs floats (params is frozen:
    set through object.__setattr__).

    Args:
        non_negative: keys that must be >= 0 (momentum and leakage are checked in [0, 1) besides).
        counts: keys that must be >= 1, the linear and the non-linear neurons' first.
        hidden_limit: the most hidden neurons (a station's, ``per_station``): RTRL's memory grows as the square.
        choices: (key, allowed values) beyond the activation and the update.

    Raises:
        ValueError: "key: value problem", the config prefixes the section.
    """
    def bad(key, value, problem):
        return ValueError(f"{key}: {value!r} {problem}")

    for key in non_negative:
        if getattr(params, key) < 0:
            raise bad(key, getattr(params, key), "must be >= 0")
    for key in ("momentum", "leakage"):
        if not 0 <= getattr(params, key) < 1:
            raise bad(key, getattr(params, key), "must be in [0, 1)")
    for key in counts:
        if getattr(params, key) < 1:
            raise bad(key, getattr(params, key), "must be >= 1")
    linear, nonlinear = counts[:2]
    if getattr(params, linear) + getattr(params, nonlinear) > hidden_limit:
        raise bad(nonlinear, getattr(params, nonlinear),
                  f"with {linear}={getattr(params, linear)!r} makes more than {hidden_limit} hidden neurons"
                  f"{' a station' if per_station else ''} (RTRL holds hidden x weights sensitivities: memory grows "
                  "as the square)")
    if params.force_scale_n <= 0:
        raise bad("force_scale_n", params.force_scale_n, "must be > 0")
    for key, allowed in (("activation", ACTIVATIONS), ("update", UPDATES), *choices):
        if getattr(params, key) not in allowed:
            raise bad(key, getattr(params, key), f"must be one of {', '.join(allowed)}")
    if params.recurrence_bound is not None and not params.beta < params.recurrence_bound < 1:
        raise bad("recurrence_bound", params.recurrence_bound, f"must be in (beta={params.beta!r}, 1) or null")
    if params.alpha == 0 and params.recurrence_bound is not None:
        raise bad("recurrence_bound", params.recurrence_bound, "needs alpha != 0 (with alpha = 0 set it null)")
    if not isinstance(params.inputs, Mapping) or not params.inputs:
        raise bad("inputs", params.inputs, "must map sensor names to scales, e.g. {suspension_deflection: 0.01}")
    for name, scale in params.inputs.items():
        if name not in sensors:
            raise bad(f"inputs.{name}", scale, f"is not a sensor; choose from {', '.join(sensors)}")
        if scale is None:  # the config merges mappings: null is how a --set takes a default input away
            continue
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not (math.isfinite(scale) and scale > 0):
            raise bad(f"inputs.{name}", scale, "must be a number > 0 (the signal's scale, SI units), "
                      "or null (not an input)")
    kept = {name: float(scale) for name, scale in params.inputs.items() if scale is not None}
    if not kept:
        raise bad("inputs", dict(params.inputs), "leaves no input (every scale null); keep at least one sensor")
    object.__setattr__(params, "inputs", kept)
