"""Typed, frozen configuration read from YAML with ``yaml.safe_load``.

A config file is merged over ``configs/default.yaml``: it may leave keys out,
but every key it gives must exist there. Every error names the file (or
option), the dotted key, the value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.resources
import math
import pathlib
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import yaml

from models.quarter_bus import INTEGRATOR_NAMES, PlantParameters
from sim import inputs, limits
from sim.errors import ConfigError, number_hint

# The shipped configs are package data (the ``configs`` package), found through the package
# whether it is a checkout or an installed wheel.
CONFIG_DIR = pathlib.Path(str(importlib.resources.files("configs")))
# Top-level packages that ship data files a config may name by a relative path.
DATA_PACKAGES = ("configs", "controllers", "models")
DEFAULT_CONFIG_PATH = CONFIG_DIR / "default.yaml"
ROAD_NAMES = ("step", "bump", "iso", "sine", "chirp", "bumps", "csv")  # the quarter bus's roads
# The vehicles (models.bus.VEHICLES) and the roads of the half and full bus (sim.suite.roads).
VEHICLE_NAMES = ("quarter_bus", "half_bus", "full_bus")
BUS_ROAD_NAMES = ("step", "bump", "pothole", "kerb", "rig", "iso", "csv")
VEHICLE_ROADS = {"quarter_bus": ROAD_NAMES, "half_bus": BUS_ROAD_NAMES, "full_bus": BUS_ROAD_NAMES}
_ALL_ROADS = tuple(dict.fromkeys(ROAD_NAMES + BUS_ROAD_NAMES))


def _positive(value: float) -> str | None:
    return None if value > 0 else "must be > 0"


def _non_negative(value: float) -> str | None:
    return None if value >= 0 else "must be >= 0"


def _nonzero(value: float) -> str | None:
    return None if value != 0 else "must not be 0 (overshoot and settling are relative to it)"


_MIN_TIMESTEP_S = 1e-6  # below 1 us a 5-s episode takes hours, and rounding dominates


def _timestep(value: float) -> str | None:
    return None if value >= _MIN_TIMESTEP_S else f"must be >= {_MIN_TIMESTEP_S:g} s"


_MAX_SEED = 2**32 - 1  # numpy's RandomState seeds


def _seed(value: int) -> str | None:
    return None if 0 <= value <= _MAX_SEED else f"must be in 0..{_MAX_SEED}"


def _check(rule, **kwargs):
    return field(metadata={"check": rule}, **kwargs)


@dataclass(frozen=True)
class RunConfig:
    """What to run: controller (a registered name or ``all``), road, seed and vehicle.

    The road must be one of the vehicle's (``VEHICLE_ROADS``; checked in ``from_mapping``).
    """

    controller: str
    road: str = _check(lambda v: None if v in _ALL_ROADS else f"must be one of {', '.join(_ALL_ROADS)}")
    seed: int = _check(_seed)
    vehicle: str = _check(lambda v: None if v in VEHICLE_NAMES else f"must be one of {', '.join(VEHICLE_NAMES)}")


@dataclass(frozen=True)
class SimulationConfig:
    """Time base: physics step, control period and episode length, all in s."""

    timestep_s: float = _check(_timestep)
    control_period_s: float = _check(_positive)
    duration_s: float = _check(_positive)
    integrator: str = _check(
        lambda v: None if v in INTEGRATOR_NAMES else f"must be one of {', '.join(INTEGRATOR_NAMES)}"
    )


@dataclass(frozen=True)
class ActuatorConfig:
    """Bound on |F| in N; null means unlimited, as in the paper's runs.

    ``bandwidth_hz`` (first-order lag) and ``rate_limit_n_s`` (bound on |F'|)
    make the actuator realistic; null means ideal (``sim.suite.realism``).
    """

    force_limit_n: float | None = _check(_positive)
    bandwidth_hz: float | None = _check(_positive)
    rate_limit_n_s: float | None = _check(_positive)


@dataclass(frozen=True)
class SensorsConfig:
    """Standard deviation of the Gaussian noise on each observation, SI units; 0 is a perfect sensor."""

    suspension_deflection_std_m: float = _check(_non_negative)
    suspension_velocity_std_m_s: float = _check(_non_negative)
    body_acceleration_std_m_s2: float = _check(_non_negative)
    body_velocity_std_m_s: float = _check(_non_negative)
    wheel_acceleration_std_m_s2: float = _check(_non_negative)
    wheel_velocity_std_m_s: float = _check(_non_negative)


# -- road preview (docs/preview.md) -----------------------------------------------------
PREVIEW_REAR_SOURCES = ("own", "wheelbase", "both")  # a bus's rear wheels: own sensor, the front's record, both


@dataclass(frozen=True)
class PreviewConfig:
    """The look-ahead road sensor (``sim.suite.preview``); ``range_m`` 0 is no sensor (the default).

    It scans the road ahead of each wheel on its own track, ``range_m`` m, one sample per control
    period of travel; the scan reaches the controller ``delay_s`` late, each sample with Gaussian
    noise of ``noise_std_m``, and a period's scan is lost with probability ``dropout`` (the last
    one is held). ``rear``: a bus's rear wheels scan with a sensor of their own, or get the front
    wheel's scans of their track, taken wheelbase / speed earlier (wheelbase preview), or both, fused.
    """

    range_m: float = _check(_non_negative)
    delay_s: float = _check(_non_negative)
    noise_std_m: float = _check(_non_negative)
    dropout: float = _check(lambda v: None if 0 <= v <= 1 else "must be a probability in [0, 1]")
    rear: str = _check(lambda v: None if v in PREVIEW_REAR_SOURCES
                       else f"must be one of {', '.join(PREVIEW_REAR_SOURCES)}")


def _check_preview(config: "Config", source: str) -> None:
    """The sensor's delay is a whole number of control periods (the scans come once a period)."""
    delay, period = config.preview.delay_s, config.simulation.control_period_s
    periods = delay / period
    if abs(periods - round(periods)) > 1e-9 * max(periods, 1.0):
        raise ConfigError(f"{source}: preview.delay_s: {delay!r} must be a whole multiple of "
                          f"simulation.control_period_s ({period!r}): a scan arrives once a period")
# -- end road preview ------------------------------------------------------------------


@dataclass(frozen=True)
class StepRoadConfig:
    """Road step (the bus leaving a pothole): W rises by ``height_m`` in ``rise_time_s``."""

    height_m: float = _check(_nonzero)
    rise_time_s: float = _check(_positive)
    start_s: float = _check(_non_negative)
    speed_m_s: float = _check(_positive)  # bus vehicles: the rear wheels meet the step wheelbase / speed later


@dataclass(frozen=True)
class BumpRoadConfig:
    """A (1 - cos) bump ``length_m`` long crossed at ``speed_m_s``, starting ``start_m`` ahead."""

    height_m: float = _check(_nonzero)
    length_m: float = _check(_positive)
    speed_m_s: float = _check(_positive)
    start_m: float = _check(_non_negative)


@dataclass(frozen=True)
class IsoRoadConfig:
    """ISO 8608 random road (``sim.roads.iso8608``): class A-H crossed at ``speed_m_s``, from the run's seed."""

    road_class: str = _check(lambda v: None if len(v) == 1 and v in "ABCDEFGH"
                             else "must be one of A, B, C, D, E, F, G, H")
    speed_m_s: float = _check(_positive)
    length_m: float | None = _check(_positive)  # null: the run's distance plus the fade-in (iso8608.road_length_m)
    waviness: float = _check(_positive)
    n_min_cycles_m: float = _check(_positive)
    n_max_cycles_m: float = _check(lambda v: None if 0 < v < 25 else "must be > 0 and < 25 (the 1 cm grid)")
    fade_in_m: float = _check(_non_negative)
    # half/full bus: the coherence of the left and right tracks (sim.roads.two_track)
    coherence_model: str = _check(lambda v: None if v in ("isotropic", "independent", "identical")
                                  else "must be one of isotropic, independent, identical")
    coherence_separation_m: float | None = _check(_positive)  # null: bus.track_m


@dataclass(frozen=True)
class SineRoadConfig:
    """W = amplitude_m sin(2 pi frequency_hz t)."""

    amplitude_m: float = _check(_nonzero)
    frequency_hz: float = _check(_positive)


@dataclass(frozen=True)
class ChirpRoadConfig:
    """W = amplitude_m sin(phi), a linear sweep from start_hz to end_hz over sweep_s."""

    amplitude_m: float = _check(_nonzero)
    start_hz: float = _check(_positive)
    end_hz: float = _check(_positive)
    sweep_s: float = _check(_positive)


@dataclass(frozen=True)
class BumpsRoadConfig:
    """``count`` (1 - cos) bumps, ``spacing_m`` apart start to start, the first ``start_m`` ahead."""

    count: int = _check(lambda v: None if v >= 1 else "must be >= 1")
    height_m: float = _check(_nonzero)
    length_m: float = _check(_positive)
    spacing_m: float = _check(_positive)
    speed_m_s: float = _check(_positive)
    start_m: float = _check(_non_negative)


@dataclass(frozen=True)
class CsvRoadConfig:
    """A measured profile: CSV rows of distance_m,height_m (``sim.roads.profiles.read_profile_csv``).

    ``path`` serves the quarter bus and the half bus (one track); ``two_track_path``, rows of
    distance_m,left_m,right_m, the full bus (``sim.roads.tracks.csv_tracks``).
    """

    path: str
    speed_m_s: float = _check(_positive)
    start_m: float = _check(_non_negative)
    two_track_path: str


@dataclass(frozen=True)
class PotholeRoadConfig:
    """Bus vehicles: a (1 - cos) dip ``depth_m`` deep and ``length_m`` long under the left track only."""

    depth_m: float = _check(_positive)
    length_m: float = _check(_positive)
    speed_m_s: float = _check(_positive)
    start_m: float = _check(_non_negative)


@dataclass(frozen=True)
class KerbRoadConfig:
    """Bus vehicles: a (1 - cos) bump under one track (``side``) only."""

    height_m: float = _check(_nonzero)
    length_m: float = _check(_positive)
    speed_m_s: float = _check(_positive)
    start_m: float = _check(_non_negative)
    side: str = _check(lambda v: None if v in ("left", "right") else "must be one of left, right")


@dataclass(frozen=True)
class RigRoadConfig:
    """Bus vehicles: the in-phase four-post rig, the quarter-bus road ``road`` under every wheel at once."""

    road: str = _check(lambda v: None if v in ROAD_NAMES else f"must be one of {', '.join(ROAD_NAMES)}")


@dataclass(frozen=True)
class RoadsConfig:
    step: StepRoadConfig
    bump: BumpRoadConfig
    iso: IsoRoadConfig
    sine: SineRoadConfig
    chirp: ChirpRoadConfig
    bumps: BumpsRoadConfig
    csv: CsvRoadConfig
    pothole: PotholeRoadConfig
    kerb: KerbRoadConfig
    rig: RigRoadConfig


@dataclass(frozen=True)
class PlantConfig(PlantParameters):
    """Table 1 parameters; each must be > 0."""

    m1: float = _check(_positive)
    m2: float = _check(_positive)
    k1: float = _check(_positive)
    k2: float = _check(_positive)
    c1: float = _check(_positive)
    c2: float = _check(_positive)


@dataclass(frozen=True)
class CornerConfig:
    """One wheel station's own Table 1 values; null takes ``plant.*``."""

    m2: float | None = _check(_positive)
    k1: float | None = _check(_positive)
    c1: float | None = _check(_positive)
    k2: float | None = _check(_positive)
    c2: float | None = _check(_positive)


@dataclass(frozen=True)
class BusCornersConfig:
    """Per-corner overrides: front left, front right, rear left, rear right."""

    fl: CornerConfig
    fr: CornerConfig
    rl: CornerConfig
    rr: CornerConfig


@dataclass(frozen=True)
class SeatConfig:
    """A passenger's seat (``sim.analysis.seats``): its place on the floor from the wheelbase and track
    midpoint, x forward, y left, m; it must lie inside the body (``SEAT_BODY_HALF_SIZE_M``)."""

    name: str = _check(lambda v: None if v.isidentifier() else "must be a word of letters, digits and _")
    x_m: float
    y_m: float


# Half the length and width of the bus body (models.bus.BOX_SIZE_M: 12 m x 2.55 m), m.
SEAT_BODY_HALF_SIZE_M = (6.0, 1.275)


@dataclass(frozen=True)
class BusConfig:
    """The full bus (``models.bus.BusParameters``); the half bus is its left half (mass and inertias / 2).

    ``cg_x_m`` and ``cg_y_m`` place the centre of mass from the wheelbase and track
    midpoint (x forward, y left); it must lie inside the wheelbase and the track.
    """

    mass_kg: float = _check(_positive)
    pitch_inertia_kg_m2: float = _check(_positive)
    roll_inertia_kg_m2: float = _check(_positive)
    yaw_inertia_kg_m2: float = _check(_positive)
    wheelbase_m: float = _check(_positive)
    track_m: float = _check(_positive)
    cg_x_m: float
    cg_y_m: float
    corners: BusCornersConfig
    seats: list[SeatConfig]  # the passengers' seats (sim.analysis.seats, docs/ride.md)


@dataclass(frozen=True)
class RewardConfig:
    """Weights and references of the Gymnasium environments' reward (``sim.envs``, docs/rl.md):
    r = -(comfort (Y1''/acc_ref)^2 + travel ((Y1-Y2)/travel_ref)^2 + tyre ((Y2-W)/tyre_ref)^2
    + force (F/force_ref)^2) per step; a diverged episode ends with -divergence_penalty."""

    comfort: float = _check(_non_negative)
    travel: float = _check(_non_negative)
    tyre: float = _check(_non_negative)
    force: float = _check(_non_negative)
    acc_ref_m_s2: float = _check(_positive)
    travel_ref_m: float = _check(_positive)
    tyre_ref_m: float = _check(_positive)
    force_ref_n: float = _check(_positive)
    divergence_penalty: float = _check(_non_negative)


@dataclass(frozen=True)
class NonlinearConfig:
    """The plant beyond the paper's linear one (docs/nonlinear.md); all off: the paper's plant."""

    tyre_liftoff: bool  # the tyre pushes but cannot pull (models.quarter_bus.make_tyre_one_sided)
    bump_stops: bool    # the suspension travel ends in progressive rubber stops (models.quarter_bus.add_bump_stops)
    compression_travel_m: float = _check(lambda v: None if v > 0 else (
        "must be > 0: the compression stop lies inside the static deflection, the suspension would rest on it "
        "(travel is measured from the rest state)"))
    rebound_travel_m: float = _check(lambda v: None if v > 0 else (
        "must be > 0: the rest state already violates this rebound limit (travel is measured from the rest state)"))
    stop_stiffness_n_m: list[float] = _check(lambda v: None if v and all(k > 0 for k in v) else (
        "must be a non-empty list of rates > 0 (N/m), one per stage"))
    stop_stage_spacing_m: float = _check(_positive)
    stop_stiffness_source: str  # where the rates come from (cite it)
    spring_hardening: bool      # the suspension spring k1 (s + eps s^3), tabled (models.quarter_bus.SuspensionNonlinearity)
    spring_epsilon_1_m2: float = _check(_positive)
    spring_table_start_m: float = _check(_positive)
    spring_table_step_m: float = _check(_positive)
    spring_table_stages: int = _check(lambda v: None if 1 <= v <= 1000 else "must be in 1..1000")
    damper_asymmetric: bool     # rebound damping damper_rebound_ratio x c1, compression c1
    damper_rebound_ratio: float = _check(lambda v: None if v >= 1 else (
        "must be >= 1: rebound damping is at least the compression damping c1 (an asymmetric damper)"))
    # -- issue 14 items 3 and 4 (docs/nonlinear.md): the quadratic damper, the semi-active damper --
    damper_quadratic: bool      # true: the damper adds c_q s'|s'| to c1 s' (orifice flow), tabled inside the model
    damper_quadratic_n_s2_m2: float = _check(_positive)
    damper_quadratic_table_step_m_s: float = _check(_positive)
    damper_quadratic_table_stages: int = _check(lambda v: None if 1 <= v <= 200 else "must be in 1..200")
    semi_active: bool           # true: the actuator is a continuously variable damper, F = -c s', c in [c_min, c_max]
    semi_active_c_min_n_s_m: float = _check(_non_negative)
    semi_active_c_max_n_s_m: float = _check(_positive)
    semi_active_response_time_s: float = _check(_positive)


@dataclass(frozen=True)
class RlConfig:
    """The Gymnasium environments (``sim.envs``): the policy's period, its frames of history, the reward."""

    control_period_s: float = _check(_positive)
    history: int = _check(lambda v: None if 1 <= v <= 100 else "must be in 1..100")
    reward: RewardConfig


@dataclass(frozen=True)
class Config:
    """The whole resolved configuration of a run.

    ``controllers`` maps a controller name to its raw parameters; they are
    validated by the controller's own ``Params`` when it is built, so that
    building one controller never imports another's dependencies.
    """

    run: RunConfig
    simulation: SimulationConfig
    plant: PlantConfig
    actuator: ActuatorConfig
    sensors: SensorsConfig
    preview: PreviewConfig  # the road-preview sensor (docs/preview.md)
    roads: RoadsConfig
    controllers: Mapping[str, Mapping[str, Any]]
    rl: RlConfig
    bus: BusConfig
    nonlinear: NonlinearConfig
    source: str = field(default="<defaults>", compare=False)
    overrides: tuple[str, ...] = field(default=(), compare=False)  # the --set options applied

    def to_dict(self) -> dict[str, Any]:
        """Returns the config as plain data, as YAML would hold it."""
        data = dataclasses.asdict(self)
        data.pop("source")
        data.pop("overrides")
        return data

    def replace(self, **changes: Any) -> "Config":
        return dataclasses.replace(self, **changes)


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
    if dataclasses.is_dataclass(kind):
        if not isinstance(value, Mapping):
            raise fail("is not a mapping of keys")
        return _build(kind, value, key, source)
    if origin is list:
        if not isinstance(value, list):
            raise fail("is not a list")
        inner = typing.get_args(kind)[0]
        return [_convert(inner, item, f"{key}[{i}]", source) for i, item in enumerate(value)]
    if origin in (Mapping, dict, typing.Mapping):
        if not isinstance(value, Mapping):
            raise fail("is not a mapping of keys")
        return {k: _copy_free_form(v, f"{key}.{k}", source) for k, v in value.items()}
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
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise fail(f"must be {_type_name(kind)}")
        return value
    if kind is str:
        if not isinstance(value, str):
            raise fail(f"must be {_type_name(kind)}")
        return value
    if kind is bool:
        if not isinstance(value, bool):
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


def _build(cls: type, data: Mapping[str, Any], prefix: str, source: str) -> Any:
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


def _merge(base: Mapping[str, Any], override: Mapping[str, Any], prefix: str, source: str) -> dict:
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
            merged[key] = _merge(base[key], value, dotted, source)
        else:
            merged[key] = value
    return merged


def resolve_path(path: str | pathlib.Path, written_in: str | pathlib.Path | None = None) -> pathlib.Path:
    """A relative path is taken from the working folder if it exists there, else from the
    package data it names (``configs/paper.yaml``, ``configs/roads/example_profile.csv``,
    ``controllers/weights/nn_default.pt``: the first part is a package of ``DATA_PACKAGES``),
    so that shipped files are found from any folder, in a checkout or an installed wheel.

    ``written_in``: the file that names ``path``. A path written in a shipped file (the
    ``base_config: configs/default.yaml`` of a shipped sweep) means the shipped file it names,
    first: a user's own ``configs/default.yaml`` in the working folder does not replace it."""
    given = pathlib.Path(path)
    shipped = _shipped(given)
    if shipped is not None and written_in is not None and _is_package_data(pathlib.Path(written_in)):
        return shipped
    try:
        if given.is_absolute() or given.exists():
            return given
    except (OSError, ValueError):  # a name too long, a NUL: the reader says so in one line
        return given
    return given if shipped is None else shipped


def _shipped(given: pathlib.Path) -> pathlib.Path | None:
    """The package data file a relative path names (``configs/...``), if there is one."""
    parts = given.parts
    if given.is_absolute() or len(parts) < 2 or parts[0] not in DATA_PACKAGES:
        return None
    try:
        shipped = pathlib.Path(str(importlib.resources.files(parts[0]).joinpath(*parts[1:])))
        return shipped if shipped.exists() else None
    except (OSError, ValueError):
        return None


def _is_package_data(path: pathlib.Path) -> bool:
    """Whether ``path`` is a file of the installed (or checked-out) data packages."""
    try:
        where = path.resolve()
        return any(where.is_relative_to(pathlib.Path(str(importlib.resources.files(name))).resolve())
                   for name in DATA_PACKAGES)
    except (OSError, ValueError):
        return False


def _read_yaml(path: pathlib.Path) -> Mapping[str, Any]:
    # A regular file of at most 1 MiB; YAML without what no config can use (sim.inputs).
    text = inputs.read_text(path, "config", limits.MAX_CONFIG_BYTES)
    data = inputs.load_yaml(text, str(path))
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path}: top level must be a mapping of keys, not {type(data).__name__}")
    return data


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
    data: Mapping[str, Any] = _read_yaml(DEFAULT_CONFIG_PATH)
    source = str(DEFAULT_CONFIG_PATH)
    if path is not None:
        source = str(path)
        data = _merge(data, _read_yaml(resolve_path(path)), "", source)
    # The file alone: its own errors name it; a key of another vehicle waits for --set run.vehicle.
    config = from_mapping(data, source, vehicle_keys=vehicle_keys and not overrides)
    if not overrides:
        return config
    for text in overrides:
        keys, value = parse_set_option(text)
        data = _merge(data, _nest(keys, value), "", f"--set {text}")
    try:
        config = from_mapping(data, "--set", vehicle_keys=vehicle_keys)
    except ConfigError as error:
        raise blame_option(error, overrides, source) from None
    return dataclasses.replace(config, source=source, overrides=tuple(overrides))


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


def nonlinear_switches(config: Config) -> list[str]:
    """The ``nonlinear.*`` switches of the config that are on (the plant beyond the paper's linear one)."""
    section = getattr(config, "nonlinear", None)
    if section is None:
        return []
    return [f.name for f in dataclasses.fields(section) if getattr(section, f.name) is True]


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


def from_mapping(data: Mapping[str, Any], source: str = "<mapping>", vehicle_keys: bool = True) -> Config:
    """Builds a validated Config from plain data (every key required); ``vehicle_keys``: refuse a key
    the vehicle does not read (``VEHICLE_ONLY_KEYS``)."""
    config = _build(Config, data, "", source)
    config = dataclasses.replace(config, source=source)
    _check_sizes(config, source)  # first: the time base's rounding would overflow on a duration of 1e308
    _check_time_base(config.simulation, source)
    _check_roads(config.roads, source)
    _check_preview(config, source)
    _check_vehicle(config, source)
    if vehicle_keys:
        _check_vehicle_keys(config, source)
    _check_semi_active(config, source)
    return config


def _check_semi_active(config: Config, source: str) -> None:
    """The semi-active damper's range is ordered and its valve is not faster than the ECU commands it;
    its own response time replaces the actuator's lag and rate limit, which must then be null."""
    n = config.nonlinear
    if not n.semi_active:
        return
    if n.semi_active_c_min_n_s_m > n.semi_active_c_max_n_s_m:
        raise ConfigError(f"{source}: nonlinear.semi_active_c_min_n_s_m: {n.semi_active_c_min_n_s_m!r} must be "
                          f"<= nonlinear.semi_active_c_max_n_s_m ({n.semi_active_c_max_n_s_m!r})")
    period = config.simulation.control_period_s
    if n.semi_active_response_time_s < period * (1 - 1e-9):
        raise ConfigError(f"{source}: nonlinear.semi_active_response_time_s: {n.semi_active_response_time_s!r} "
                          f"must be >= simulation.control_period_s ({period!r}): the coefficient is commanded "
                          "once a period, a faster valve is not resolved")
    for key in ("bandwidth_hz", "rate_limit_n_s"):
        if getattr(config.actuator, key) is not None:
            raise ConfigError(f"{source}: actuator.{key}: {getattr(config.actuator, key)!r} must be null with "
                              "nonlinear.semi_active on: the damper's response time is its lag "
                              f"(--set actuator.{key}=null)")


def _check_vehicle(config: Config, source: str) -> None:
    """The road is one of the vehicle's; the bus's centre of mass lies inside its wheelbase and track."""
    run, bus = config.run, config.bus
    roads = VEHICLE_ROADS[run.vehicle]
    if run.road not in roads:
        raise ConfigError(f"{source}: run.road: {run.road!r} is not a road of run.vehicle {run.vehicle}; "
                          f"choose one of {', '.join(roads)}")
    for key, value, span, name in (("cg_x_m", bus.cg_x_m, bus.wheelbase_m, "wheelbase_m"),
                                   ("cg_y_m", bus.cg_y_m, bus.track_m, "track_m")):
        if not abs(value) < span / 2:
            raise ConfigError(f"{source}: bus.{key}: {value!r} must lie inside the bus: "
                              f"|{key}| < bus.{name} / 2 = {span / 2:g} m")
    if run.vehicle == "half_bus":
        if bus.cg_y_m != 0:
            raise ConfigError(f"{source}: bus.cg_y_m: {bus.cg_y_m!r} must be 0 for run.vehicle half_bus "
                              "(the half bus has no roll: run the full_bus for a one-sided load)")
        for corner in ("fr", "rr"):
            values = dataclasses.asdict(getattr(bus.corners, corner))
            for key, value in values.items():
                if value is not None:
                    raise ConfigError(f"{source}: bus.corners.{corner}.{key}: {value!r} must be null for "
                                      f"run.vehicle half_bus (its corners are fl and rl)")
    names = [seat.name for seat in bus.seats]
    for i, seat in enumerate(bus.seats):
        if names.index(seat.name) != i:
            raise ConfigError(f"{source}: bus.seats[{i}].name: {seat.name!r} is the name of bus.seats"
                              f"[{names.index(seat.name)}] too; every seat needs its own name")
        for key, value, half in (("x_m", seat.x_m, SEAT_BODY_HALF_SIZE_M[0]), ("y_m", seat.y_m,
                                                                             SEAT_BODY_HALF_SIZE_M[1])):
            if not abs(value) < half:
                raise ConfigError(f"{source}: bus.seats[{i}].{key}: {value!r} puts seat {seat.name} outside the "
                                  f"body: |{key}| < {half:g} m (the body is 12 m x 2.55 m about the wheelbase "
                                  "and track midpoint)")
    if run.road == "kerb" and run.vehicle == "half_bus" and config.roads.kerb.side != "left":
        raise ConfigError(f"{source}: roads.kerb.side: {config.roads.kerb.side!r} must be left for run.vehicle "
                          "half_bus (the half bus stands on the left track only)")


# Keys (or sections) that only some vehicles read: set to anything but their default on another
# vehicle, they would do nothing, so they are refused. The road sections of roads not run are not
# here: a config holds every road, and only the one run is read, whatever the vehicle.
VEHICLE_ONLY_KEYS = {
    "bus": ("half_bus", "full_bus"),                      # the quarter bus is plant.* alone
    "bus.roll_inertia_kg_m2": ("full_bus",),              # the half bus has no roll
    "bus.yaw_inertia_kg_m2": ("full_bus",),               # enters through the roll (docs/bus.md)
    "bus.track_m": ("full_bus",),                         # the half bus's wheels lie in one plane
    "roads.step.speed_m_s": ("half_bus", "full_bus"),     # the rear wheels' delay; the quarter bus has one wheel
    "roads.iso.coherence_model": ("full_bus",),           # two tracks; the half bus runs on the left one
    "roads.iso.coherence_separation_m": ("full_bus",),
    "preview.rear": ("half_bus", "full_bus"),             # a bus's rear wheels
}


@functools.lru_cache(maxsize=1)
def _default_data() -> dict:
    return dict(_read_yaml(DEFAULT_CONFIG_PATH))


def _check_vehicle_keys(config: "Config", source: str) -> None:
    """Refuses a key of ``VEHICLE_ONLY_KEYS`` set to other than its default on a vehicle that does not read it."""
    data, defaults = config.to_dict(), _default_data()
    for dotted, vehicles in VEHICLE_ONLY_KEYS.items():
        if config.run.vehicle in vehicles:
            continue
        for key, value, default in _differences(_at(data, dotted), _at(defaults, dotted), dotted):
            raise ConfigError(f"{source}: {key}: {value!r} does nothing for run.vehicle {config.run.vehicle} "
                              f"(it is read by the {' and '.join(vehicles)} only); allowed: its default "
                              f"{default!r}, or run.vehicle {' or '.join(vehicles)}")


def _at(data, dotted: str):
    for part in dotted.split("."):
        data = data[part]
    return data


def _differences(value, default, key: str):
    """(dotted key, value, default) of each leaf of ``value`` that differs from ``default``."""
    if isinstance(value, Mapping) and isinstance(default, Mapping):
        for name in value:
            yield from _differences(value[name], default.get(name), f"{key}.{name}")
    elif isinstance(value, list) and isinstance(default, list) and len(value) == len(default):
        for i, (item, base) in enumerate(zip(value, default)):
            yield from _differences(item, base, f"{key}[{i}]")
    elif value != default:
        yield key, value, default


def _check_roads(roads: RoadsConfig, source: str) -> None:
    if roads.iso.n_min_cycles_m >= roads.iso.n_max_cycles_m:
        raise ConfigError(f"{source}: roads.iso.n_min_cycles_m: {roads.iso.n_min_cycles_m!r} must be < "
                          f"roads.iso.n_max_cycles_m ({roads.iso.n_max_cycles_m!r})")
    if roads.iso.length_m is not None and roads.iso.length_m * roads.iso.n_min_cycles_m < 1:
        raise ConfigError(f"{source}: roads.iso.length_m: {roads.iso.length_m!r} must be at least "
                          f"1 / roads.iso.n_min_cycles_m ({1 / roads.iso.n_min_cycles_m:g} m)")
    if roads.iso.length_m is not None and roads.iso.fade_in_m >= roads.iso.length_m:
        raise ConfigError(f"{source}: roads.iso.fade_in_m: {roads.iso.fade_in_m!r} must be shorter than "
                          f"roads.iso.length_m ({roads.iso.length_m!r})")
    if roads.bumps.spacing_m < roads.bumps.length_m:
        raise ConfigError(f"{source}: roads.bumps.spacing_m: {roads.bumps.spacing_m!r} must be at least "
                          f"roads.bumps.length_m ({roads.bumps.length_m!r}): bumps must not overlap")


def _check_sizes(config: Config, source: str) -> None:
    """Bounds what one episode of ``config`` would hold and take (``sim.limits``), before any work."""
    simulation = config.simulation
    rows = simulation.duration_s / simulation.control_period_s
    memory, time_s = limits.episode_estimate(simulation.duration_s, simulation.timestep_s,
                                             simulation.control_period_s)
    limits.check(f"{source}: simulation.duration_s: {simulation.duration_s!r} s ({rows:,.0f} trace rows at "
                 f"{simulation.timestep_s:g}-s steps)", memory, time_s)
    limits.check_count(f"{source}: roads.bumps.count: {config.roads.bumps.count!r}", config.roads.bumps.count,
                       limits.MAX_BUMPS, "bumps")
    iso = config.roads.iso
    iso_length_m = iso.length_m if iso.length_m is not None else (
        iso.speed_m_s * simulation.duration_s + iso.fade_in_m)  # sim.roads.iso8608.road_length_m
    points = iso_length_m / 0.01  # sim.roads.iso8608's 1 cm grid
    # The full bus makes two tracks (sim.roads.two_track), the others one.
    point_bytes = limits.TWO_TRACK_POINT_BYTES if config.run.vehicle == "full_bus" else limits.ROAD_POINT_BYTES
    limits.check_count(f"{source}: roads.iso.length_m: {iso_length_m!r} m", points,
                       limits.MAX_ROAD_POINTS, "profile points", point_bytes)
    limits.check(f"{source}: roads.iso.length_m: {iso_length_m!r} m ({points:,.0f} profile points of "
                 f"{point_bytes} bytes, run.vehicle {config.run.vehicle})", points * point_bytes, 0.0)


def _check_time_base(simulation: SimulationConfig, source: str) -> None:
    ratio = simulation.control_period_s / simulation.timestep_s
    if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
        raise ConfigError(
            f"{source}: simulation.control_period_s: {simulation.control_period_s!r} must be a whole "
            f"multiple of simulation.timestep_s ({simulation.timestep_s!r})"
        )
    periods = simulation.duration_s / simulation.control_period_s
    if periods >= 1 and abs(periods - round(periods)) > 1e-9 * periods:
        raise ConfigError(
            f"{source}: simulation.duration_s: {simulation.duration_s!r} must be a whole multiple of "
            f"simulation.control_period_s ({simulation.control_period_s!r})"
        )
    check_enough_periods(simulation.duration_s, simulation.control_period_s, f"{source}: simulation.duration_s")


# Fewer rows than this and the metrics are artefacts of the sampling, not the response: one row
# has zero RMS values, "perfect" overshoot and settling and no actuator energy; the energy needs
# two rows; peaks and settling need rows on both sides of the event. Ten periods (10 ms at the
# 1 kHz control rate) is a floor against meaningless runs, not a recommendation.
MIN_CONTROL_PERIODS = 10


def check_enough_periods(duration_s: float, control_period_s: float, where: str) -> None:
    """Raises ConfigError when an episode of ``duration_s`` has fewer than MIN_CONTROL_PERIODS
    control periods of ``control_period_s``; ``where`` names the setting."""
    if duration_s < MIN_CONTROL_PERIODS * control_period_s * (1 - 1e-9):
        raise ConfigError(
            f"{where}: {duration_s!r} must be at least {MIN_CONTROL_PERIODS} control periods "
            f"({MIN_CONTROL_PERIODS} x {control_period_s!r} s = {MIN_CONTROL_PERIODS * control_period_s:g} s): "
            "fewer rows give metrics that mean nothing"
        )


def dump_config(config: Config) -> str:
    """Returns the config as YAML text that ``load_config`` reads back to the same config."""
    return yaml.safe_dump(config.to_dict(), sort_keys=False)
