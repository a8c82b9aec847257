"""The ``run`` section: what to run (controller, road, seed, vehicle), and the vehicles' roads."""

from dataclasses import dataclass

from sim.config.schema import checked, in_range, one_of
from sim.errors import ConfigError

ROAD_NAMES = ("step", "bump", "iso", "sine", "chirp", "bumps", "csv", "pothole", "kerb")  # the quarter bus's roads
# The roads the bus's in-phase rig carries under every wheel (roads.rig.road): a one-sided road has no meaning there.
RIG_ROAD_NAMES = ("step", "bump", "iso", "sine", "chirp", "bumps", "csv")
# The vehicles (models.bus.VEHICLES) and the roads of the half and full bus (sim.suite.roads).
VEHICLE_NAMES = ("quarter_bus", "half_bus", "full_bus")
BUS_ROAD_NAMES = ("step", "bump", "bumps", "pothole", "kerb", "rig", "iso", "sine", "chirp", "csv")
VEHICLE_ROADS = {"quarter_bus": ROAD_NAMES, "half_bus": BUS_ROAD_NAMES, "full_bus": BUS_ROAD_NAMES}
_ALL_ROADS = tuple(dict.fromkeys(ROAD_NAMES + BUS_ROAD_NAMES))
_MAX_SEED = 2**32 - 1  # numpy's RandomState seeds


@dataclass(frozen=True)
class RunConfig:
    """What to run: controller (a registered name or ``all``), road, seed and vehicle.

    The road must be one of the vehicle's (``VEHICLE_ROADS``; checked in ``from_mapping``).
    """

    controller: str
    road: str = checked(one_of(_ALL_ROADS))
    seed: int = checked(in_range(0, _MAX_SEED))
    vehicle: str = checked(one_of(VEHICLE_NAMES))


def check_road_of_vehicle(run: RunConfig, source: str) -> None:
    """The road is one of the vehicle's."""
    roads = VEHICLE_ROADS[run.vehicle]
    if run.road not in roads:
        raise ConfigError(f"{source}: run.road: {run.road!r} is not a road of run.vehicle {run.vehicle}; "
                          f"choose one of {', '.join(roads)}")

