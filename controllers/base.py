"""The one interface every controller implements: observation in, force out.

Controllers never touch the simulator. They are built with the control period
(the time step is given, never read from a clock), map an observation (the
task's ordered dict of sensor readings) to the actuator force in N, and are
``reset()`` between episodes.

Observation values may be scalars or arrays of shape (n,) for n buses run
side by side; a controller written with numpy operations handles both.
"""

from __future__ import annotations

import abc
import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from sim.errors import ConfigError, number_hint


# Every number a controller is given is 0 or of a magnitude inside this range (SI units): the
# built-in controllers' figures lie between 1e-6 (leakage) and 7e5 (a pitch damping, N m s/rad),
# and a number beyond it (a reference scale of 1e-300, a gain of 1e300) is a typo whose squares
# and inverses overflow, or a denormal that divides to infinity, not a design.
PARAMETER_MAGNITUDE_RANGE = (1e-12, 1e12)


def magnitude_problem(value: float) -> str | None:
    """Why ``value`` (a controller's number) is degenerate, or None (``PARAMETER_MAGNITUDE_RANGE``)."""
    low, high = PARAMETER_MAGNITUDE_RANGE
    if value == 0 or low <= abs(value) <= high:
        return None
    return f"must be 0 or of magnitude {low:g} to {high:g} (a controller's numbers, SI units)"


def _check_magnitudes(value: Any, key: str, in_mapping: bool = False) -> None:
    """Raises ConfigError at the first degenerate number of ``value``: a float, or a number of a
    mapping (``controllers.nn.inputs``, whose scales may be written as integers). Integer
    parameters (neuron counts, seeds) have bounds of their own."""
    if isinstance(value, Mapping):
        for name, item in value.items():
            _check_magnitudes(item, f"{key}.{name}", in_mapping=True)
        return
    number = isinstance(value, float) or (in_mapping and isinstance(value, int) and not isinstance(value, bool))
    if number:
        problem = magnitude_problem(float(value)) if abs(value) < 1e308 else magnitude_problem(math.inf)
        if problem:
            raise ConfigError(f"{key}: {value!r} {problem}")


@dataclasses.dataclass(frozen=True)
class NoParams:
    """A controller without parameters."""


class Controller(abc.ABC):
    """Base class of all controllers.

    Subclasses set ``Params`` to a frozen dataclass of their parameters (read
    from ``controllers.<name>`` of the config) and implement ``__call__``.

    Args:
        params: an instance of ``Params``.
        control_period_s: time between two calls, s (> 0).
        force_limit_n: the actuator's bound on |F|, N, or None if unlimited.
    """

    Params: ClassVar[type] = NoParams
    # True when __call__ takes observation arrays of shape (n,) and keeps state per bus, so
    # that sim.batch can run n buses through one controller (the batched model, sim.batch.batched).
    vectorised: ClassVar[bool] = False

    def __init__(self, params: Any, control_period_s: float, force_limit_n: float | None = None):
        if not isinstance(params, self.Params):
            raise TypeError(f"params must be {self.Params.__name__}, got {type(params).__name__}")
        if not (isinstance(control_period_s, (int, float)) and math.isfinite(control_period_s)
                and control_period_s > 0):
            raise ValueError(f"control_period_s must be a finite number > 0, got {control_period_s!r}")
        if force_limit_n is not None and not (math.isfinite(force_limit_n) and force_limit_n > 0):
            raise ValueError(f"force_limit_n must be a finite number > 0 or None, got {force_limit_n!r}")
        self.params = params
        self.control_period_s = float(control_period_s)
        self.force_limit_n = force_limit_n

    def reset(self) -> None:
        """Forgets everything learnt from earlier observations (no-op by default)."""

    @abc.abstractmethod
    def __call__(self, observation: Mapping[str, np.ndarray]) -> float | np.ndarray:
        """Returns the actuator force F in N for this observation."""

    def clip(self, force: float | np.ndarray) -> float | np.ndarray:
        """Bounds a force by the actuator limit (identity when unlimited)."""
        limit = self.force_limit_n
        if limit is None:
            return force
        # One bus: np.clip costs more than the network's whole step (a float, np.float64 too, skips np.ndim)
        if isinstance(force, float) or np.ndim(force) == 0:
            return float(min(max(force, -limit), limit))
        return np.minimum(np.maximum(force, -limit), limit)  # np.clip's result, at a third of its cost

    @classmethod
    def params_from_mapping(cls, data: Mapping[str, Any] | None, where: str) -> Any:
        """Builds ``Params`` from config data; errors name ``where`` and the key."""
        if data is not None and not isinstance(data, Mapping):
            raise ConfigError(f"{where}: {data!r} is not a mapping of parameter names to values")
        data = dict(data or {})
        fields = {f.name: f for f in dataclasses.fields(cls.Params)}
        hints = typing.get_type_hints(cls.Params)
        for key in data:
            if key not in fields:
                allowed = ", ".join(fields) or "none (this controller has no parameters)"
                raise ConfigError(f"{where}.{key}: unknown key; allowed: {allowed}")
        for key, value in data.items():
            kind = hints[key]
            if typing.get_origin(kind) in (typing.Union, types.UnionType) and type(None) in typing.get_args(kind):
                if value is None:
                    continue
                kind = next(a for a in typing.get_args(kind) if a is not type(None))
            if kind is str and not isinstance(value, str):
                raise ConfigError(f"{where}.{key}: {value!r} must be a string")
            if kind is bool and not isinstance(value, bool):
                raise ConfigError(f"{where}.{key}: {value!r} must be true or false")
            if kind is float and (isinstance(value, bool) or not isinstance(value, (int, float))
                                  or not math.isfinite(value)):
                raise ConfigError(f"{where}.{key}: {value!r} must be a finite number{number_hint(value)}")
            if kind is int and (isinstance(value, bool) or not isinstance(value, int)):
                raise ConfigError(f"{where}.{key}: {value!r} must be an integer")
            if kind is float:
                data[key] = float(value)
            _check_magnitudes(data[key], f"{where}.{key}")
        try:
            return cls.Params(**data)
        except TypeError as error:  # a required parameter is missing
            raise ConfigError(f"{where}: {error}") from None
        except ValueError as error:  # Params.__post_init__ rejected a value
            raise ConfigError(f"{where}.{error}") from None
        except SystemExit as stop:  # ending the program is not a parameter check's call
            raise ConfigError(f"{where}: {cls.Params.__qualname__} called sys.exit({stop.code!r}) while "
                              "checking the parameters") from None
        except Exception as error:  # a user's Params whose __post_init__ raises something else
            text = " ".join(str(error).split())[:160]
            raise ConfigError(f"{where}: {cls.Params.__qualname__} rejected the parameters: "
                              f"{type(error).__name__}: {text}") from None
