"""A config read from a file over ``configs/default.yaml`` and ``--set`` options, errors naming either; and written."""

import dataclasses
import pathlib
from collections.abc import Mapping
from typing import Any

import yaml

from sim import inputs
from sim.config.files import DEFAULT_CONFIG_PATH, read_yaml, resolve_path
from sim.config.root import Config, from_mapping
from sim.errors import ConfigError


def merge(base: Mapping[str, Any], override: Mapping[str, Any], prefix: str, source: str) -> dict:
    """Returns ``base`` with ``override`` laid over it; unknown keys are errors."""
    merged = dict(base)
    # Controller parameters are free-form here; each controller checks its own.
    free = prefix == "controllers" or prefix.startswith("controllers.")
    for key, value in override.items():
        dotted = f"{prefix}.{key}" if prefix else str(key)
        if key not in base:
            if not free:
                raise ConfigError(f"{source}: {dotted}: unknown key; allowed: {', '.join(map(str, base))}")
            merged[key] = value
        elif isinstance(base[key], Mapping) and isinstance(value, Mapping):
            merged[key] = merge(base[key], value, dotted, source)
        else:
            merged[key] = value
    return merged


def parse_set_option(text: str) -> tuple[list[str], Any]:
    """Splits ``dotted.key=value`` (value read as YAML) into its key path and value."""
    key, sep, raw = text.partition("=")
    if not sep or not key or any(not part for part in key.split(".")):
        raise ConfigError(f"--set {text!r}: expected dotted.key=value, e.g. plant.m1=3000")
    try:
        value = inputs.load_yaml(raw, "") if raw.strip() else None
    except ConfigError as error:
        shown = raw if len(raw) <= 40 else f"{raw[:40]}..."
        problem = str(error).partition("YAML")[2].removeprefix(" at line 1")
        raise ConfigError(f"--set {text if len(text) <= 80 else text[:80] + '...'!r}: value {shown!r} "
                          f"is not valid YAML{problem}") from None
    return key.split("."), value


def blame_option(error: ConfigError, overrides, source: str) -> ConfigError:
    """Names the --set option whose key the error is about (the last one, if set twice),
    else the file, for an error message that starts with the dotted key."""
    message = str(error).removeprefix("--set: ")
    for text in reversed(overrides):
        if message.startswith(text.partition("=")[0] + ":"):
            return ConfigError(f"--set {text}: {message}")
    if not overrides:
        return ConfigError(f"{source}: {message}")
    return ConfigError(f"{source} with --set {' '.join(overrides)}: {message}")


def origin(source: str, overrides, keys) -> str:
    """Where the values of the dotted ``keys`` came from, for a message about them: the ``--set``
    options that set them (or a section above them; the last one of each key), else ``source``."""
    chosen = {}
    for text in overrides:
        key = text.partition("=")[0].strip()
        for wanted in keys:
            if wanted == key or wanted.startswith(key + "."):
                chosen[wanted] = text
    if not chosen:
        return source
    return ", ".join(f"--set {text}" for text in dict.fromkeys(chosen.values()))


def _nest(path: list[str], value: Any) -> dict:
    nested: Any = value
    for part in reversed(path):
        nested = {part: nested}
    return nested


def load_config(path: str | pathlib.Path | None = None, overrides: list[str] = (), vehicle_keys: bool = True) -> Config:
    """Reads a config file merged over the defaults, then applies ``--set`` overrides.

    Args:
        path: YAML file to lay over ``configs/default.yaml``; None for the defaults alone.
        overrides: ``dotted.key=value`` strings, applied in order.
        vehicle_keys: refuse a key the vehicle does not read (``VEHICLE_ONLY_KEYS``); False for a
            command's own second look at a config on another vehicle (the bus benchmark's quarter bus).

    Raises:
        ConfigError: the file cannot be read, or a key or value is not allowed.
    """
    data: Mapping[str, Any] = read_yaml(DEFAULT_CONFIG_PATH)
    source = str(DEFAULT_CONFIG_PATH)
    if path is not None:
        source = str(path)
        data = merge(data, read_yaml(resolve_path(path)), "", source)
    # The file alone: its own errors name it; a key of another vehicle waits for --set run.vehicle.
    config = from_mapping(data, source, vehicle_keys=vehicle_keys and not overrides)
    if not overrides:
        return config
    for text in overrides:
        keys, value = parse_set_option(text)
        data = merge(data, _nest(keys, value), "", f"--set {text}")
    try:
        config = from_mapping(data, "--set", vehicle_keys=vehicle_keys)
    except ConfigError as error:
        raise blame_option(error, overrides, source) from None
    return dataclasses.replace(config, source=source, overrides=tuple(overrides))


# libyaml's emitter where PyYAML was built with it: the same text as the pure-Python one (a test holds the
# two equal on every shipped config) in a quarter of the time; sim.design writes a config per front point.
_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def dump_config(config: Config) -> str:
    """Returns the config as YAML text that ``load_config`` reads back to the same config."""
    return yaml.dump(config.to_dict(), Dumper=_DUMPER, sort_keys=False)


def check_quarter_bus(config: Config, command: str) -> None:
    """Refuses a config whose ``run.vehicle`` is a bus, for a command that runs the quarter bus only.

    Raises:
        ConfigError: naming the --set option or file, the vehicle and where the bus runs.
    """
    if config.run.vehicle != "quarter_bus":
        error = ConfigError(f"run.vehicle: {config.run.vehicle!r}: {command} runs the quarter_bus only; "
                            "run the half and full bus with python -m sim.run --vehicle (or sim.validate, "
                            "render.still, render.compare)")
        raise blame_option(error, config.overrides, config.source)
