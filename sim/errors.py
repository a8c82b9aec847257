"""Exceptions a user can cause. Each subclasses a builtin so callers catch it normally."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any


class UserError(ValueError):
    """Bad input from a user: entry points print it as one line and exit with 2."""


class ConfigError(UserError):
    """A configuration file or option holds a value that is not allowed."""


class DivergenceError(RuntimeError):
    """The simulation left the finite numbers or MuJoCo raised a warning."""


class RunsFailedError(RuntimeError):
    """Episodes a command needs failed (diverged, or the controller raised): one line and exit code 1, not a bug."""


def number_hint(value) -> str:
    """Explains a number that YAML read as text: PyYAML (YAML 1.1) reads ``1e3`` and ``2.5e3``
    as strings; only a signed exponent after a decimal point (``2.5e+3``) is a float."""
    if isinstance(value, str):
        try:
            number = float(value)
        except ValueError:
            return ""
        if number != number or number in (float("inf"), float("-inf")):
            return ""
        return f" (YAML reads {value} as text: write e.g. 2.5e+3, with a point and a signed exponent, or 2500.0)"
    return ""


class MissingExtraError(ModuleNotFoundError, UserError):
    """An optional extra of pyproject.toml (``rl``, ``dev``) is not installed.

    Both an ImportError (``import sim.envs.quarter`` without Gymnasium fails as an import does)
    and a UserError (entry points print it as one line and exit with 2).
    """


class KeyCheck:
    """The one-line errors of a file's keys (a sweep file, a design study): ``ConfigError`` naming the file,
    the dotted key, the value and what is allowed."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, key: str, value: Any, problem: str) -> ConfigError:
        return ConfigError(f"{self.source}: {key}: {value!r} {problem}{number_hint(value)}")

    def number(self, key: str, value: Any, positive: bool = False, integer: bool = False):
        """``value``, as given, if it is a finite number (an integer, with ``integer``), > 0 with ``positive``."""
        kind = int if integer else (int, float)
        if isinstance(value, bool) or not isinstance(value, kind) or not math.isfinite(value):
            raise self.fail(key, value, "must be " + ("an integer" if integer else "a finite number"))
        if positive and not value > 0:
            raise self.fail(key, value, "must be > 0")
        return value

    def integer(self, key: str, value: Any, minimum: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise self.fail(key, value, f"must be an integer >= {minimum}")
        return value

    def mapping(self, key: str, value: Any, allowed: Sequence[str]) -> Mapping:
        if not isinstance(value, Mapping):
            raise self.fail(key, value, "must be a mapping of keys")
        for name in value:
            if name not in allowed:
                raise ConfigError(f"{self.source}: {key}.{name}: unknown key; allowed: {', '.join(allowed)}")
        return value

    def nonempty_list(self, key: str, value: Any) -> list:
        if not isinstance(value, list) or not value:
            raise self.fail(key, value, "must be a non-empty list")
        return value
