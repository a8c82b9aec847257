"""How a section is declared and read: ``checked(rule)`` gives a field its rule of values, and
``build`` turns plain data into a section's dataclass (every key required, no other allowed), each
value converted to its type and checked; an error names the source, the dotted key and the value."""

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from typing import Any

from sim.errors import ConfigError, number_hint


def checked(rule, **kwargs):
    """A dataclass field whose value (not null) must pass ``rule``: it returns the problem, or None."""
    return dataclasses.field(metadata={"check": rule}, **kwargs)


def positive(value: float) -> str | None:
    return None if value > 0 else "must be > 0"


def non_negative(value: float) -> str | None:
    return None if value >= 0 else "must be >= 0"


def nonzero(value: float) -> str | None:
    return None if value != 0 else "must not be 0 (overshoot and settling are relative to it)"


def one_of(names):
    """The rule: the value is one of ``names``, matched whole."""
    return lambda value: None if value in names else f"must be one of {', '.join(names)}"


def in_range(low: int, high: int):
    """The rule: ``low <= value <= high``."""
    return lambda value: None if low <= value <= high else f"must be in {low}..{high}"


def _type_name(kind: Any) -> str:
    if typing.get_origin(kind) in (typing.Union, types.UnionType):
        return " or ".join("null" if a is type(None) else _type_name(a) for a in typing.get_args(kind))
    return {float: "a number", int: "an integer", str: "a string", bool: "true or false"}.get(
        kind, getattr(kind, "__name__", str(kind))
    )


def _convert(kind: Any, value: Any, key: str, source: str) -> Any:
    """Converts one YAML value to ``kind``, or raises ConfigError naming it."""

    def fail(problem: str) -> ConfigError:
        return ConfigError(f"{source}: {key}: {value!r} {problem}")

    origin = typing.get_origin(kind)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in typing.get_args(kind):
            return None
        inner = [a for a in typing.get_args(kind) if a is not type(None)]
        return _convert(inner[0], value, key, source)
    if dataclasses.is_dataclass(kind) or origin in (Mapping, dict, typing.Mapping):
        if not isinstance(value, Mapping):
            raise fail("is not a mapping of keys")
        if dataclasses.is_dataclass(kind):
            return build(kind, value, key, source)
        return {k: _copy_free_form(v, f"{key}.{k}", source) for k, v in value.items()}  # free-form: controllers
    if origin is list:
        if not isinstance(value, list):
            raise fail("is not a list")
        inner = typing.get_args(kind)[0]
        return [_convert(inner, item, f"{key}[{i}]", source) for i, item in enumerate(value)]
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise fail(f"must be {_type_name(kind)}{number_hint(value)}")
        try:
            number = float(value)
        except OverflowError:
            raise fail("must be a finite number") from None
        if not math.isfinite(number):
            raise fail("must be a finite number")
        return number
    if kind in (int, str, bool):
        # true and false are ints to Python, not integers to a config
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            raise fail(f"must be {_type_name(kind)}")
        return value
    raise TypeError(f"config type {kind!r} of {key} is not supported")


def _copy_free_form(value: Any, key: str, source: str) -> Any:
    """Copies free-form controller parameters, rejecting non-finite numbers."""
    if isinstance(value, Mapping):
        return {k: _copy_free_form(v, f"{key}.{k}", source) for k, v in value.items()}
    if isinstance(value, list):
        return [_copy_free_form(v, key, source) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"{source}: {key}: {value!r} must be a finite number")
    return value


def build(cls: type, data: Mapping[str, Any], prefix: str, source: str) -> Any:
    """An instance of the dataclass ``cls`` from ``data``, the keys under the dotted ``prefix``."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.name not in ("source", "overrides")}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        key = f"{prefix}.{unknown[0]}" if prefix else str(unknown[0])
        raise ConfigError(f"{source}: {key}: unknown key; allowed: {', '.join(fields)}")
    values = {}
    for name, spec in fields.items():
        key = f"{prefix}.{name}" if prefix else name
        if name not in data:
            raise ConfigError(f"{source}: {key}: missing; every key of {prefix or 'the file'} is required")
        value = _convert(hints[name], data[name], key, source)
        rule = spec.metadata.get("check")
        if rule is not None and value is not None:
            problem = rule(value)
            if problem:
                raise ConfigError(f"{source}: {key}: {value!r} {problem}")
        values[name] = value
    return cls(**values)
