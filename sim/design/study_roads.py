"""The roads of a design study file (``roads:``, docs/design.md; ``sim.design.study``), and the
one-line checks every section of the file uses (``sim.errors.KeyCheck``).

A road is an ISO 8608 road, ``{road_class, speed_m_s, waviness, band_cycles_m}`` (``sim.design.exact.Road``),
or a deterministic one, ``{road: bump, duration_s: 5.0}`` (``sim.design.transient.TransientRoad``).
"""

from __future__ import annotations

from sim.design import exact as ex
from sim.design import transient as tr
from sim.errors import ConfigError, KeyCheck
from sim.roads.iso8608 import ISO_BAND_CYCLES_M, ROAD_CLASSES

ROAD_KEYS = ("road_class", "speed_m_s", "waviness", "band_cycles_m")
TRANSIENT_ROAD_KEYS = ("road", "duration_s")


def study_roads(check: KeyCheck, value, config) -> tuple[tuple[ex.Road, ...], tuple[tr.TransientRoad, ...]]:
    """(the ISO roads, the deterministic roads) of ``roads``, in the file's order within each."""
    if not isinstance(value, list) or not value:
        raise check.fail("roads", value, "must be a non-empty list of {road_class, speed_m_s, ...} or {road: bump}")
    roads, transient = [], []
    for i, road in enumerate(value):
        key = f"roads[{i}]"
        if isinstance(road, dict) and "road" in road:
            transient.append(_transient_road(check, key, road, config))
            continue
        road = check.mapping(key, road, ROAD_KEYS)
        road_class = road.get("road_class")
        if road_class not in tuple(ROAD_CLASSES):
            raise check.fail(f"{key}.road_class", road_class, f"must be one of {', '.join(ROAD_CLASSES)}")
        if "speed_m_s" not in road:
            raise ConfigError(f"{check.source}: {key}.speed_m_s: missing")
        speed = check.number(f"{key}.speed_m_s", road["speed_m_s"], positive=True)
        waviness = check.number(f"{key}.waviness", road.get("waviness", 2.0), positive=True)
        band = road.get("band_cycles_m", list(ISO_BAND_CYCLES_M))
        if band is not None:
            if not isinstance(band, list) or len(band) != 2:
                raise check.fail(f"{key}.band_cycles_m", band, "must be [n_min, n_max] (cycles/m) or null")
            low, high = (check.number(f"{key}.band_cycles_m", b, positive=True) for b in band)
            if not low < high:
                raise check.fail(f"{key}.band_cycles_m", band, "is empty or inverted: needs n_min < n_max")
            band = (float(low), float(high))
        elif waviness != 2.0:
            raise check.fail(f"{key}.waviness", waviness, "must be 2 without band limits (the white-velocity road)")
        roads.append(ex.Road(road_class, float(speed), float(waviness), band))
    return tuple(roads), tuple(transient)


def _transient_road(check: KeyCheck, key: str, road: dict, config) -> tr.TransientRoad:
    road = check.mapping(key, road, TRANSIENT_ROAD_KEYS)
    if road["road"] not in tr.ROADS:
        raise check.fail(f"{key}.road", road["road"], f"is not a deterministic road; allowed: {', '.join(tr.ROADS)} "
                                                      "(an ISO road is {road_class, speed_m_s, ...})")
    duration = check.number(f"{key}.duration_s", road.get("duration_s", config.simulation.duration_s), positive=True)
    return tr.TransientRoad(road["road"], float(duration))
