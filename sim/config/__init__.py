"""Typed, frozen configuration read from YAML with ``yaml.safe_load``.

A config file is merged over ``configs/default.yaml``: it may leave keys out,
but every key it gives must exist there. Every error names the file (or
option), the dotted key, the value and what is allowed.

One module per section (``run``, ``simulation``, ``plant``, ``actuator``, ``sensors``, ``preview``,
``roads``, ``rl``, ``bus``, ``nonlinear``) holds its dataclass, which is its schema (a sweep's run
id hashes ``Config.to_dict``: sim.batch.sweep.decisive), and its checks; ``schema`` reads plain
data into them, ``root`` joins them into ``Config``, ``files`` and ``load`` read files and
``--set`` options. The names imported here are the public face: import them from ``sim.config``.
"""

from sim.config.actuator import ActuatorConfig
from sim.config.bus import SEAT_BODY_HALF_SIZE_M, BusConfig, BusCornersConfig, CornerConfig, SeatConfig
from sim.config.files import CONFIG_DIR, DATA_PACKAGES, DEFAULT_CONFIG_PATH, read_yaml, resolve_path
from sim.config.load import (blame_option, check_quarter_bus, dump_config, load_config, merge, origin,
                             parse_set_option)
from sim.config.nonlinear import NonlinearConfig, nonlinear_switches
from sim.config.plant import PlantConfig
from sim.config.preview import PREVIEW_REAR_SOURCES, PreviewConfig
from sim.config.rl import RewardConfig, RlConfig
from sim.config.roads import (BumpRoadConfig, BumpsRoadConfig, ChirpRoadConfig, CsvRoadConfig, IsoRoadConfig,
                              KerbRoadConfig, PotholeRoadConfig, RigRoadConfig, RoadsConfig, SineRoadConfig,
                              StepRoadConfig)
from sim.config.root import VEHICLE_ONLY_KEYS, Config, from_mapping
from sim.config.run import BUS_ROAD_NAMES, RIG_ROAD_NAMES, ROAD_NAMES, VEHICLE_NAMES, VEHICLE_ROADS, RunConfig
from sim.config.sensors import SensorsConfig
from sim.config.simulation import MIN_CONTROL_PERIODS, SimulationConfig, check_enough_periods
