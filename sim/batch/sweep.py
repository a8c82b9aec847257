"""Sweep files: which runs a batch makes, validated like every config (see docs/batch.md).

A sweep file is YAML with these keys (all but ``controllers`` optional)::

    base_config: configs/default.yaml  # laid over configs/default.yaml, as --config
    duration_s: 5.0                    # each episode's length, s (default: the base config's)
    controllers: [passive, pid, nn]    # registered names, or "all"
    roads:                             # task name -> its roads.<name> keys; a list: one run per value
      step: {}
      bump: {speed_m_s: [5.0, 10.0]}
    seeds: [0, 1]                      # episode seeds (default: run.seed of the base config)
    plants:                            # groups of plants; the runs take every plant of every group
      - name: nominal                  # no parameter: the base config's plant
      - name: m1 +/-20 %
        m1: {values: [-0.2, 0.2]}      # relative by default: m1 = base m1 x (1 + value)
      - name: tyre grid
        k2: {grid: [350000, 650000, 4], relative: false}   # start, stop, count; absolute N/m
      - name: monte carlo
        draws: 100                     # Monte Carlo draws of every uniform/normal parameter
        seed: 1
        m1: {uniform: [-0.2, 0.4]}
        c1: {normal: [0.0, 0.1]}       # mean, standard deviation

Within a group, ``values`` and ``grid`` parameters form a grid (their product)
and each grid point takes ``draws`` random draws of the ``uniform`` and
``normal`` ones. The runs are the product controllers x roads (with their
values) x seeds x plants, in that order; each has a stable id, a hash of
everything that decides its result.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import json
import pathlib
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import yaml

import controllers
from sim import config as config_module
from sim.batch import sweep_keys
from sim.batch.plants import PLANT_PARAMETERS, plant_columns, plant_space
from sim.config import Config, resolve_path
from sim import limits
from sim.errors import ConfigError, KeyCheck, UserError

_TOP_KEYS = ("description", "vehicle", "base_config", "duration_s", "controllers", "roads", "seeds", "plants")


@dataclasses.dataclass(frozen=True)
class Run:
    """One episode of a sweep.

    Attributes:
        index: its place in the sweep's order.
        run_id: a hash of everything that decides its result (see ``run_id``).
        config: the resolved configuration (controller, road, seed, plant, duration set).
        plant_group: the name of the plant group it came from.
        draw: its index within that group.
        road_params: the road's parameters, as its ``roads.<name>`` section holds them.
    """

    index: int
    run_id: str
    config: Config
    plant_group: str
    draw: int
    road_params: tuple[tuple[str, Any], ...]
    common_key: str = ""  # the hash of everything but the plant (see ``batch_key``)
    # A bus run: the sweep's base config with this run's controller, road and seed, on the nominal
    # bus. Every controller is built from it (a model-based one is designed on the nominal bus)
    # and then runs on ``config``'s perturbed bus. None for the quarter bus, whose controllers
    # carry their own design model (controllers.lqr's m1 ... c2), never the plant's.
    design: Config | None = None

    @property
    def vehicle(self) -> str:
        return self.config.run.vehicle

    @property
    def controller(self) -> str:
        return self.config.run.controller

    @property
    def road(self) -> str:
        return self.config.run.road

    @property
    def seed(self) -> int:
        return self.config.run.seed

    def batch_key(self) -> str:
        """Runs with the same key differ in their plant only, so they can share a batched model."""
        if self.common_key:
            return self.common_key
        return short_digest({**decisive(self.config), "plant": None})

    def parameters(self) -> dict[str, Any]:
        """The run's columns of the results table: what was run, before what came of it."""
        plant = self.config.plant
        row = {"run_id": self.run_id, "index": self.index, "controller": self.controller, "road": self.road,
               "seed": self.seed, "duration_s": self.config.simulation.duration_s,
               "force_limit_n": self.config.actuator.force_limit_n, "plant_group": self.plant_group,
               "draw": self.draw}
        row.update({f"road.{key}": value for key, value in self.road_params})
        if self.design is not None:
            from controllers.coupled import is_coupled

            row["vehicle"] = self.vehicle
            row["scheme"] = ("coupled" if is_coupled(self.controller) else
                             "passive" if self.controller == "passive" else "decoupled")
            plant = plant_columns(self.config, self.vehicle)
            row["nominal_plant"] = plant == plant_columns(self.design, self.vehicle)  # the design's own bus
            row.update(plant)
            return row
        row.update({name: getattr(plant, name) for name in PLANT_PARAMETERS})
        return row


@dataclasses.dataclass(frozen=True)
class Sweep:
    source: str
    runs: tuple[Run, ...]
    swept_parameters: tuple[str, ...]  # plant parameters that some group varies

    @property
    def sweep_id(self) -> str:
        return short_digest([run.run_id for run in self.runs])


def short_digest(data: Any) -> str:
    """The first 16 hex digits of the sha256 of ``data`` as canonical JSON: run, chunk and sweep ids."""
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# The code that decides a run's result: every module of the project but rendering (pictures
# only), with the models, the shipped weights, configs and roads, and the versions of the
# libraries that compute it (a new MuJoCo or numpy may move a result in its last digits).
# Entry points are included too: hashing a module that cannot change a result costs a resume
# after an edit, leaving out one that can returns stale rows.
_CODE_PACKAGES = ("models", "controllers", "sim", "configs")
_CODE_SUFFIXES = (".py", ".xml", ".pt", ".yaml", ".csv")
_LIBRARIES = ("mujoco", "dm-control", "numpy", "scipy", "numba", "llvmlite", "torch")


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """``<package version>+<sha256 of the code and libraries that decide results, 12 hex>``,
    found through the installed packages (so a checkout and an installed wheel agree when their
    code does)."""
    import importlib.metadata
    import importlib.util

    def version_of(distribution: str) -> str:
        try:
            return importlib.metadata.version(distribution)
        except importlib.metadata.PackageNotFoundError:
            return "unknown"

    files = []
    for package in _CODE_PACKAGES:
        for location in importlib.util.find_spec(package).submodule_search_locations or ():
            root = pathlib.Path(location)
            files += [(f"{package}/{p.relative_to(root).as_posix()}", p) for p in root.rglob("*")
                      if p.suffix in _CODE_SUFFIXES and "__pycache__" not in p.parts]
    digest = hashlib.sha256()
    for name, path in sorted(files):
        digest.update(name.encode() + b"\0" + hashlib.sha256(path.read_bytes()).digest())
    for library in _LIBRARIES:
        digest.update(f"{library}=={version_of(library)}".encode() + b"\0")
    return f"{version_of('quarter-bus')}+{digest.hexdigest()[:12]}"


# The sections of a config that change no run's result, each with the reason. Every other key
# the schema holds is hashed: a key added to the schema decides results until it is listed here
# (tests/test_run_id.py changes every key in turn). Of ``roads`` and ``controllers`` only the
# run's own road and controller are read; the others are left out in ``decisive``.
COSMETIC = {
    "rl": "read by sim.envs and sim.train only: the rl controller takes its period, history and "
          "scales from its policy file (controllers.rl)",
}


def decisive(config: Config) -> dict[str, Any]:
    """Everything that decides one run's result: the whole config (``Config.to_dict``, the
    schema) less the ``COSMETIC`` sections and the other roads' and controllers' sections, with
    the contents of the files it names (a weights file, a CSV road, a plugin's module: replacing
    such a file makes new runs, not a resume) and the code's version (``code_version``)."""
    data = config.to_dict()
    for section in COSMETIC:
        del data[section]
    run = data["run"]
    data["roads"] = {road: data["roads"][road] for road in roads_read(data)}
    data["controllers"] = {run["controller"]: data["controllers"].get(run["controller"])}
    files = {}
    sections = [(f"road.{road}", section) for road, section in data["roads"].items()]
    for key, section in (*sections, ("controller", data["controllers"][run["controller"]])):
        for name, value in (section or {}).items():  # a road's path, the full bus's two_track_path, weights
            if isinstance(value, str) and (name == "weights" or name.endswith("path")):
                files[f"{key}.{name}"] = _file_digest(value)
    plugin = _plugin_file(run["controller"])
    if plugin is not None:
        files["controller.module"] = _file_digest(plugin)
    data["files"] = files
    data["code"] = code_version()
    return data


def roads_read(data: dict) -> tuple[str, ...]:
    """The road sections a run of config ``data`` (``Config.to_dict``) reads: its road's, and on the
    rig the section of the road the rig carries (``roads.rig.road``)."""
    road = data["run"]["road"]
    return (road, data["roads"]["rig"]["road"]) if road == "rig" else (road,)


def _plugin_file(name: str) -> str | None:
    """The source file of a plugin controller (``--plugin``), which ``code_version`` does not
    hash; None for the project's own controllers and for names it cannot find."""
    import inspect

    try:
        cls = controllers.controller_class(name)
        path = pathlib.Path(inspect.getsourcefile(cls) or "")
    except (UserError, TypeError, OSError):  # a coupled bus controller: the project's own
        return None
    package = pathlib.Path(controllers.__file__).resolve().parent.parent
    ours = any(path.resolve().is_relative_to(package / p) for p in _CODE_PACKAGES)
    return None if ours or not path.is_file() else str(path)


def _file_digest(path: str) -> str:
    """sha256 of a file the run reads, found as the run finds it (a relative path: the working
    folder, then the project), or a marker when it cannot be read (the run then fails alone)."""
    try:
        resolved = resolve_path(path)
        if not resolved.is_file():  # /dev/zero, a pipe or a folder would never end or fail here
            return f"unreadable:{path}"
        return hashlib.sha256(resolved.read_bytes()).hexdigest()
    except (OSError, ValueError):
        return f"unreadable:{path}"


def run_id(config: Config) -> str:
    """A stable id of one run: a hash of its resolved, decisive parameters (float reprs exact)."""
    return short_digest(decisive(config))



def load_sweep(path: str | pathlib.Path) -> Sweep:
    """Reads and expands a sweep file; every error is a one-line ConfigError (see the module text).

    Raises:
        ConfigError: unreadable file, unknown key or parameter, empty or negative range,
            a plant value <= 0, an empty product of runs.
    """
    path = resolve_path(path)  # the working folder, then the shipped sweeps (configs/sweeps/...)
    data = config_module.read_yaml(path)  # the same reading and errors as configs
    return expand(data, str(path))


def expand(data: Mapping[str, Any], source: str = "<sweep>") -> Sweep:
    """Builds the runs of a sweep from plain data (see ``load_sweep``)."""
    check = KeyCheck(source)
    for name in data:
        if name not in _TOP_KEYS:
            raise ConfigError(f"{source}: {name}: unknown key; allowed: {', '.join(_TOP_KEYS)}")
    if "controllers" not in data:
        raise ConfigError(f"{source}: controllers: missing; give a list of controller names or \"all\"")
    base_path = data.get("base_config")
    if base_path is not None and not isinstance(base_path, str):
        raise check.fail("base_config", base_path, "must be a path (a string)")
    base_data = dict(config_module.read_yaml(config_module.DEFAULT_CONFIG_PATH))
    if base_path is not None:
        resolved = resolve_path(base_path, written_in=source)  # a shipped sweep's: the shipped config
        if not resolved.is_file():
            raise check.fail("base_config", base_path, "is not a file")
        laid_over = config_module.read_yaml(resolved)
        base_data = config_module.merge(base_data, laid_over, "", str(resolved))
    vehicle = sweep_keys.sweep_vehicle(check, data, base_data)
    if vehicle != "quarter_bus":
        base_data = config_module.merge(base_data, {"run": {"vehicle": vehicle, "road": "step"}}, "", source)
    base = config_module.from_mapping(base_data, str(base_path or config_module.DEFAULT_CONFIG_PATH))
    if base.preview.range_m > 0:  # road preview (docs/preview.md): the batched loop has no such sensor
        raise ConfigError(f"{base.source}: preview.range_m: {base.preview.range_m!r} m: the batched loop of "
                          "python -m sim.batch has no road-preview sensor; run preview with python -m sim.run "
                          "or sim.benchmark")
    if "duration_s" in data:
        duration = float(check.number("duration_s", data["duration_s"], positive=True))
        duration_data = {"simulation": {"duration_s": duration}}
        base_data = config_module.merge(base_data, duration_data, "", source)
        try:
            base = config_module.from_mapping(base_data, source)
        except ConfigError as error:
            raise ConfigError(f"{source}: duration_s: {error}") from None

    names = sweep_keys.controllers_of(check, data["controllers"], vehicle)
    roads = sweep_keys.roads_of(check, data.get("roads", {"step": {}}), base_data, vehicle)
    seeds = [check.integer(f"seeds[{i}]", s, 0)
             for i, s in enumerate(check.nonempty_list("seeds", data.get("seeds", [base.run.seed])))]
    groups = data.get("plants", [{"name": "nominal"}])
    space = plant_space(base, vehicle)
    plants, swept = sweep_keys.plant_groups(check, groups, space)
    count = len(names) * len(roads) * len(seeds) * len(plants)
    sweep_keys.check_runs(check, "the product of controllers, roads, seeds and plants", count, "runs")
    limits.check(f"{source}: {count:,} runs of {base.simulation.duration_s:g} s",
                 count * limits.SWEEP_RUN_BYTES,
                 count * limits.episode_estimate(base.simulation.duration_s, base.simulation.timestep_s,
                                                 base.simulation.control_period_s)[1],
                 limits.SWEEP_TIME_LIMIT_S)

    runs = []
    for name, (road, road_values), seed in itertools.product(names, roads, seeds):
        # One validated config per combination; the plants (checked above) only replace its plant.
        merged = config_module.merge(base_data, {
            "run": {"controller": name, "road": road, "seed": seed},
            "roads": {road: dict(road_values)}}, "", source)
        common = config_module.from_mapping(merged, source).replace(source=source)
        hashed = decisive(common)
        key = short_digest({**hashed, "plant": None, "bus": None})
        road_params = tuple(sorted(dataclasses.asdict(getattr(common.roads, road)).items()))
        design = None if vehicle == "quarter_bus" else common
        if design is not None:  # the nominal bus every controller is designed on decides the result too
            hashed["design"] = {"bus": hashed["bus"], "plant": hashed["plant"]}
        for group, draw, plant in plants:
            config = space.apply(common, plant)
            if vehicle == "quarter_bus":
                hashed["plant"] = dataclasses.asdict(plant)
            else:
                hashed["bus"] = dataclasses.asdict(plant)
            runs.append(Run(len(runs), short_digest(hashed), config, group, draw, road_params, key, design))
    if not runs:
        raise ConfigError(f"{source}: the product of controllers, roads, seeds and plants is empty")
    seen: dict[str, Run] = {}
    for run in runs:  # the later of two identical runs is the one to remove: name it, and what it repeats
        first = seen.setdefault(run.run_id, run)
        if first is not run:
            raise ConfigError(f"{source}: run {_named(run)} is identical to run {_named(first)} (the same run "
                              "appears more than once: identical parameters); remove the duplicate")
    return Sweep(source, tuple(runs), swept)


def _named(run: Run) -> str:
    return f"{run.controller}/{run.road}/seed {run.seed}/plant group {run.plant_group!r} draw {run.draw}"




def chunks(runs: Sequence[Run], batched_size: int, single_size: int) -> list[tuple[Run, ...]]:
    """Splits runs into the work items of a batch, a deterministic function of the runs.

    Runs that can share a batched model (same ``batch_key``, ``can_batch``) go out
    ``batched_size`` at a time; the others ``single_size`` at a time, each then run alone.
    """
    from sim.batch.eligibility import can_batch

    groups: dict[tuple[bool, str], list[Run]] = {}
    batchable: dict[str, bool] = {}
    for run in runs:
        key = run.batch_key()
        if key not in batchable:
            batchable[key] = can_batch(run.config, run.controller)
        vectorised = batchable[key]
        groups.setdefault((vectorised, key if vectorised else run.controller), []).append(run)
    items = []
    for (vectorised, _), members in groups.items():
        size = batched_size if vectorised else single_size
        count = -(-len(members) // size)  # as few chunks as the size allows, of near-equal length
        bounds = np.linspace(0, len(members), count + 1).round().astype(int)
        items.extend(tuple(members[lo:hi]) for lo, hi in zip(bounds[:-1], bounds[1:]))
    return items


def chunk_id(chunk: Sequence[Run]) -> str:
    return short_digest([run.run_id for run in chunk])


def describe(sweep: Sweep) -> str:
    """One line: how many runs of what."""
    runs = sweep.runs
    sizes = [len({key(r) for r in runs}) for key in (
        lambda r: r.controller, lambda r: (r.road, r.road_params), lambda r: r.seed,
        lambda r: (r.plant_group, r.draw))]
    return f"{len(runs)} runs: {sizes[0]} controllers x {sizes[1]} roads x {sizes[2]} seeds x {sizes[3]} plants"


def dump(sweep: Sweep) -> str:
    """The run list as YAML (for the output folder): enough to see what was run."""
    return yaml.safe_dump([run.parameters() for run in sweep.runs], sort_keys=False)
