"""The environments' roads of every vehicle: the suite's tasks, and the training roads of ``random``.

The quarter bus's training road (``random_road``) is one ``sim.roads.base.Road``; a bus's
(``random_tracks``) is that same draw under both tracks, the front wheels meeting it first
and the rear ones ``wheelbase / speed`` later (``sim.roads.tracks.track_road``), so that one
seed gives the same road profile on every vehicle. ``episode_road`` is the road of any task.
"""

from __future__ import annotations

import math

import numpy as np

from sim.config import Config
from sim.roads.base import BumpRoad, Road, StepRoad

# Training roads: each episode draws its kind first, then its parameters, from the episode's random state.
RANDOM_ROAD_KINDS = ("step", "bump", "iso")
_ISO_CLASSES = ("B", "C", "D")
RANDOM_ISO_SPEEDS_M_S = (5.0, 25.0)


def random_iso_length_m(speed_m_s: float, config: Config, episode_s: float) -> float:
    """The length of a training ISO road (``random_road``): the distance of the episode and 10 m, at least 100 m."""
    return max(100.0, 1.0 / config.roads.iso.n_min_cycles_m, math.ceil(speed_m_s * episode_s + 10.0))


def random_road(random: np.random.RandomState, config: Config, episode_s: float) -> Road:
    """One training road (task ``random``), drawn in this order from ``random``:

    * the kind, uniform among step, bump and ISO;
    * a step: height uniform in +/-[0.02, 0.12] m, rise time [0.01, 0.05] s, start [0, 1] s;
    * a (1 - cos) bump or pothole: height +/-[0.02, 0.12] m, length [1, 5] m, speed [5, 20] m/s,
      start [0, 10] m;
    * an ISO 8608 road of class B, C or D (equally likely) at a speed uniform in [5, 25] m/s, the
      other keys of ``roads.iso``, long enough for the episode (at least 100 m).
    """
    from sim.roads.iso8608 import iso_road

    kind = RANDOM_ROAD_KINDS[random.randint(len(RANDOM_ROAD_KINDS))]
    if kind in ("step", "bump"):
        sign = 1.0 if random.uniform() < 0.5 else -1.0
        height = sign * random.uniform(0.02, 0.12)
        if kind == "step":
            return StepRoad(height, random.uniform(0.01, 0.05), random.uniform(0.0, 1.0))
        return BumpRoad(height, random.uniform(1.0, 5.0), random.uniform(5.0, 20.0), random.uniform(0.0, 10.0))
    road_class = _ISO_CLASSES[random.randint(len(_ISO_CLASSES))]
    speed = random.uniform(*RANDOM_ISO_SPEEDS_M_S)
    iso = config.roads.iso
    length = random_iso_length_m(speed, config, episode_s)
    return iso_road(road_class, speed, random, length, iso.waviness, (iso.n_min_cycles_m, iso.n_max_cycles_m),
                    iso.fade_in_m)


def random_tracks(random: np.random.RandomState, config: Config, episode_s: float, vehicle: str):
    """A bus's training road (task ``random``): ``random_road``'s draw under both tracks of ``vehicle``,
    travelled at the road's own speed (a step: ``roads.step.speed_m_s``), the rear wheels delayed."""
    from models import bus as mb
    from sim.roads.tracks import track_road

    road = random_road(random, config, episode_s)
    speed = float(getattr(road, "speed_m_s", config.roads.step.speed_m_s))
    # the wheelbase as sim.suite.vehicles.bus_parameters gives it (the config's, checked when the env was
    # built); not rebuilding the bus's parameters per episode saves 0.16 ms a draw
    return track_road(mb.CORNERS[vehicle], {"left": road, "right": road}, config.bus.wheelbase_m, speed, "random")


def episode_road(task: str, config: Config, vehicle: str, random: np.random.RandomState, episode_s: float):
    """The road of ``task`` on ``vehicle``, drawn from ``random`` (``sim.run``'s road for the same seed):
    a ``Road`` on the quarter bus, a ``sim.roads.tracks.VehicleRoad`` on the bus."""
    from sim.suite.roads import ROADS, vehicle_road

    if vehicle == "quarter_bus":
        return random_road(random, config, episode_s) if task == "random" else ROADS[task](config, random)
    if task == "random":
        return random_tracks(random, config, episode_s, vehicle)
    return vehicle_road(config, task, vehicle, random)
