"""``Config``, one field per section, and ``from_mapping``: built from plain data, then checked across sections."""

import dataclasses
import functools
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from sim.config.actuator import ActuatorConfig
from sim.config.bus import BusConfig, check_bus
from sim.config.files import DEFAULT_CONFIG_PATH, read_yaml
from sim.config.nonlinear import NonlinearConfig, check_semi_active
from sim.config.plant import PlantConfig
from sim.config.preview import PreviewConfig, check_preview
from sim.config.rl import RlConfig
from sim.config.roads import RoadsConfig, check_kerb_side, check_road_sizes, check_roads
from sim.config.run import RunConfig, check_road_of_vehicle
from sim.config.schema import build
from sim.config.sensors import SensorsConfig
from sim.config.simulation import SimulationConfig, check_size, check_time_base
from sim.config.vehicle_weights import resolve_vehicle_weights
from sim.errors import ConfigError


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


def from_mapping(data: Mapping[str, Any], source: str = "<mapping>", vehicle_keys: bool = True) -> Config:
    """Builds a validated Config from plain data (every key required); ``vehicle_keys``: refuse a key
    the vehicle does not read (``VEHICLE_ONLY_KEYS``)."""
    config = build(Config, data, "", source)
    config = dataclasses.replace(config, source=source)
    config = config.replace(controllers=resolve_vehicle_weights(config.controllers, config.run.vehicle, source))
    # The sizes first: the time base's rounding would overflow on a duration of 1e308.
    check_size(config.simulation, source)
    check_road_sizes(config, source)
    check_time_base(config.simulation, source)
    check_roads(config.roads, source)
    check_preview(config, source)
    check_road_of_vehicle(config.run, source)
    check_bus(config.bus, config.run.vehicle, source)
    check_kerb_side(config, source)
    if vehicle_keys:
        _check_vehicle_keys(config, source)
    check_semi_active(config, source)
    return config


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
    return dict(read_yaml(DEFAULT_CONFIG_PATH))


def _check_vehicle_keys(config: Config, source: str) -> None:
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
