"""The keys of a sweep file, each checked like a config: vehicle, controllers, roads, plants.

Every error is one ConfigError that names the sweep file, the dotted key, the value and what
is allowed (``sim.errors.KeyCheck``); ``sim.batch.sweep.expand`` reads a file's keys through these.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

import controllers
from sim import config as config_module
from sim import limits
from sim.errors import ConfigError, KeyCheck, UserError

_SPEC_KINDS = ("values", "grid", "uniform", "normal")


def sweep_vehicle(check: KeyCheck, data: Mapping, base_data: Mapping) -> str:
    """The sweep's ``vehicle`` (default quarter_bus); a bus base config needs it said in the sweep."""
    if "vehicle" not in data:
        configured = base_data.get("run", {}).get("vehicle", "quarter_bus")
        if configured != "quarter_bus":
            raise ConfigError(f"{check.source}: run.vehicle: {configured!r} of the base config: a sweep without "
                              f"a vehicle key runs the quarter_bus only; add 'vehicle: {configured}' to the sweep file")
        return "quarter_bus"
    vehicle = data["vehicle"]
    if vehicle not in config_module.VEHICLE_NAMES:
        raise check.fail("vehicle", vehicle, f"is not a vehicle; choose one of {', '.join(config_module.VEHICLE_NAMES)}")
    return vehicle


def vehicle_controllers(vehicle: str) -> list[str]:
    """The controllers a sweep of ``vehicle`` may name (``controllers.coupled.vehicle_controller_names``):
    the registered ones (the bus: those that run per corner, decoupled), then the whole-vehicle ones
    (``controllers.coupled.COUPLED``; the quarter bus as one station)."""
    from controllers.coupled import vehicle_controller_names

    return list(vehicle_controller_names(vehicle))


def controllers_of(check: KeyCheck, value: Any, vehicle: str = "quarter_bus") -> list[str]:
    known = vehicle_controllers(vehicle)
    if value == "all":
        return known
    names = check.nonempty_list("controllers", value)
    for i, name in enumerate(names):
        if not isinstance(name, str):
            raise check.fail(f"controllers[{i}]", name, "must be a controller name")
        if name in known:
            continue
        try:
            controllers.controller_class(name)
        except UserError:
            what = "a registered controller" if vehicle == "quarter_bus" else f"a controller of the {vehicle}"
            raise check.fail(f"controllers[{i}]", name, f"is not {what}; choose from {', '.join(known)}") from None
        raise check.fail(f"controllers[{i}]", name,
                         f"is not a controller of the {vehicle} (it cannot run per corner); choose from "
                         f"{', '.join(known)}")
    if len(set(names)) != len(names):
        raise check.fail("controllers", names, "lists a controller twice")
    return names


def roads_of(check: KeyCheck, value: Any, base_data: Mapping, vehicle: str = "quarter_bus") -> list[tuple[str, tuple]]:
    known = list(config_module.VEHICLE_ROADS[vehicle])
    roads = check.mapping("roads", value, known)
    if not roads:
        raise check.fail("roads", value, f"must name at least one road of {', '.join(known)}")
    expanded = []
    for road, params in roads.items():
        params = params or {}
        allowed = list(base_data["roads"][road])
        check.mapping(f"roads.{road}", params, allowed)
        keys, choices = [], []
        for key, choice in params.items():
            options = choice if isinstance(choice, list) else [choice]
            if not options:
                raise check.fail(f"roads.{road}.{key}", choice, "must be a value or a non-empty list")
            keys.append(key)
            choices.append(options)
        check_runs(check, f"roads.{road}", math.prod(len(c) for c in choices), "road variants")
        for combination in itertools.product(*choices):
            values = tuple(zip(keys, combination))
            # Every value is checked by the config's own rules, before any work.
            merged = config_module.merge(base_data, {"roads": {road: dict(values)}}, "", check.source)
            try:
                config_module.from_mapping(merged, check.source)
            except ConfigError as error:
                raise ConfigError(str(error)) from None
            expanded.append((road, values))
    return expanded


def plant_groups(check: KeyCheck, groups: Any, space):
    """[(group name, draw, plant section)] and the swept parameter names, from ``space``
    (``sim.batch.plants.plant_space``)."""
    groups = check.nonempty_list("plants", groups)
    plants, swept, names = [], set(), set()
    for g, group in enumerate(groups):
        where = f"plants[{g}]"
        group = check.mapping(where, group or {}, ("name", "draws", "seed", *space.names))
        name = group.get("name", f"group {g}")
        if not isinstance(name, str) or not name:
            raise check.fail(f"{where}.name", name, "must be a non-empty string")
        if name in names:
            raise check.fail(f"{where}.name", name, "is the name of an earlier group")
        names.add(name)
        grid_axes, random_specs, relative = [], [], {}
        for parameter in space.names:  # the canonical order, whatever the file's
            if parameter in group:
                key = f"{where}.{parameter}"
                kind, spec, relative[parameter] = _parameter_spec(check, key, group[parameter], space, parameter)
                (grid_axes if kind in ("values", "grid") else random_specs).append((parameter, kind, spec))
                swept.add(parameter)
        draws = 1
        if random_specs:
            if "draws" not in group:
                raise ConfigError(f"{check.source}: {where}.draws: missing; a uniform or normal parameter "
                                  "needs a count of draws")
            draws = check.integer(f"{where}.draws", group["draws"], 1)
        elif "draws" in group or "seed" in group:
            key = "draws" if "draws" in group else "seed"
            raise check.fail(f"{where}.{key}", group[key], "needs a uniform or normal parameter to draw")
        seed = check.integer(f"{where}.seed", group.get("seed", 0), 0)
        check_runs(check, where, len(plants) + math.prod(len(s) for _, _, s in grid_axes) * draws, "plants")
        rng = np.random.default_rng(seed)
        grid = list(itertools.product(*[[(p, v) for v in spec] for p, _, spec in grid_axes]))
        drawn = {p: _draw(rng, kind, spec, len(grid) * draws) for p, kind, spec in random_specs}
        for k, point in enumerate(itertools.product(grid, range(draws))):
            values = dict(point[0])
            for p, kind, spec in random_specs:
                values[p] = float(drawn[p][k])
            plant = space.make(values, relative)
            wrong = space.problem(plant)
            if wrong is not None:
                parameter, value, problem = wrong
                raise check.fail(f"{where}.{parameter}", value, f"{problem} (draw {k} of group {name!r}); "
                                 "narrow the range")
            plants.append((name, k, plant))
    return plants, tuple(p for p in space.names if p in swept)


def _parameter_spec(check: KeyCheck, key: str, value: Any, space, parameter: str):
    """Returns (kind, spec, relative): for values/grid the values (absolute, or a factor: see
    ``space.nominal``); for uniform/normal a draw rule."""
    spec = check.mapping(key, value, (*_SPEC_KINDS, "relative"))
    kinds = [k for k in _SPEC_KINDS if k in spec]
    if len(kinds) != 1:
        raise check.fail(key, dict(spec), f"must give exactly one of {', '.join(_SPEC_KINDS)}")
    kind = kinds[0]
    relative = spec.get("relative", space.relative_default(parameter))
    if not isinstance(relative, bool):
        raise check.fail(f"{key}.relative", relative, "must be true or false")
    refused = space.check_relative(parameter, relative)
    if refused:
        raise check.fail(f"{key}.relative", relative, refused)
    nominal = space.nominal(parameter)
    kind, rule = _spec_values(check, key, kind, spec, relative, nominal)
    return kind, rule, relative


def _spec_values(check: KeyCheck, key: str, kind: str, spec: Mapping, relative: bool, nominal: float):
    raw = spec[kind]
    to_value = (lambda x: nominal * (1.0 + x)) if relative else (lambda x: x)
    if kind == "values":
        listed = check.nonempty_list(f"{key}.values", raw)
        values = [float(check.number(f"{key}.values[{i}]", v)) for i, v in enumerate(listed)]
        return kind, [to_value(v) for v in values]
    if not isinstance(raw, list) or len(raw) != (3 if kind == "grid" else 2):
        shape = "[start, stop, count]" if kind == "grid" else ("[low, high]" if kind == "uniform" else "[mean, std]")
        raise check.fail(f"{key}.{kind}", raw, f"must be {shape}")
    if kind == "grid":
        start, stop = (float(check.number(f"{key}.grid", v)) for v in raw[:2])
        count = check.integer(f"{key}.grid count", raw[2], 1)
        check_runs(check, f"{key}.grid", count, "grid points")
        if stop < start:
            raise check.fail(f"{key}.grid", raw, "is a negative range: stop must be >= start")
        if count > 1 and stop == start:
            raise check.fail(f"{key}.grid", raw, "is an empty range: start == stop with count > 1")
        return kind, [to_value(float(v)) for v in np.linspace(start, stop, count)]
    a, b = (float(check.number(f"{key}.{kind}", v)) for v in raw)
    if kind == "uniform" and not b > a:
        raise check.fail(f"{key}.uniform", raw, "is an empty or negative range: high must be > low")
    if kind == "normal" and not b > 0:
        raise check.fail(f"{key}.normal", raw, "needs a standard deviation > 0")
    return kind, (a, b, nominal if relative else None)


def check_runs(check: KeyCheck, key: str, count: int, unit: str) -> None:
    """Refuses a sweep (or a part of it) beyond ``limits.MAX_SWEEP_RUNS``, before it is expanded."""
    limits.check_count(f"{check.source}: {key}", count, limits.MAX_SWEEP_RUNS, unit, limits.SWEEP_RUN_BYTES)


def _draw(rng: np.random.Generator, kind: str, spec, count: int) -> np.ndarray:
    a, b, nominal = spec
    x = rng.uniform(a, b, count) if kind == "uniform" else rng.normal(a, b, count)
    return x if nominal is None else nominal * (1.0 + x)
