"""The roads of the tasks: one ``Road`` under the quarter bus's one station, one per station on the bus.

``ROADS`` builds the quarter bus's road of each task (``config``, random state) -> ``Road``;
``TRACK_ROADS`` the half and full bus's (``config``, ``BusParameters``, random state) ->
``sim.roads.tracks.VehicleRoad``: the road on each track, each station reading its track at
its own delay (a rear wheel wheelbase / speed after the front one). The bus's step, bump,
bumps, sine, chirp and rig are the quarter bus's roads, their checks included.
"""

from __future__ import annotations

import collections

import numpy as np

from models import bus as mb
from sim.config import Config, resolve_path
from sim.errors import ConfigError, UserError
from sim.roads.base import BumpRoad, Road, StepRoad, check_reached, check_rise
from sim.roads.tracks import LevelRoad, VehicleRoad, csv_tracks, rig_road, track_road
from sim.suite.vehicles import bus_parameters


def random_state(random) -> np.random.RandomState:
    return random if isinstance(random, np.random.RandomState) else np.random.RandomState(random)


# The quarter bus's road builders: (config, random state) -> the Road of that task.
def step_road(config: Config, random: np.random.RandomState) -> Road:
    road = config.roads.step
    check_rise(road.rise_time_s, config.simulation.timestep_s, "roads.step.rise_time_s", config.source,
               config.overrides, ("roads.step.rise_time_s",))
    check_reached(road.start_s, config.simulation.duration_s, "roads.step.start_s", "the step", config.source,
                  config.overrides, ("roads.step.start_s",))
    return StepRoad(road.height_m, road.rise_time_s, road.start_s)


def _crossed_bump(config: Config, key: str, height_m: float) -> BumpRoad:
    """The (1 - cos) bump of section ``roads.<key>`` (bump, pothole, kerb), ``height_m`` high (< 0: a
    dip), its rise and its start checked."""
    road = getattr(config.roads, key)
    check_rise(road.length_m / road.speed_m_s / 2, config.simulation.timestep_s,
               f"roads.{key}.length_m / speed_m_s / 2", config.source,  # a (1 - cos) bump rises over half its length
               config.overrides, (f"roads.{key}.length_m", f"roads.{key}.speed_m_s"))
    check_reached(road.start_m / road.speed_m_s, config.simulation.duration_s, f"roads.{key}.start_m / speed_m_s",
                  f"the {key}", config.source, config.overrides, (f"roads.{key}.start_m", f"roads.{key}.speed_m_s"))
    return BumpRoad(height_m, road.length_m, road.speed_m_s, road.start_m)


def bump_road(config: Config, random: np.random.RandomState) -> Road:
    return _crossed_bump(config, "bump", config.roads.bump.height_m)


def iso_length_m(config: Config) -> float:
    """The ISO profile's length, m (``sim.roads.iso8608.road_length_m``), every vehicle's."""
    from sim.roads.iso8608 import road_length_m

    road = config.roads.iso
    driven_m = road.speed_m_s * config.simulation.duration_s
    if road.length_m is not None and driven_m > road.length_m:
        # A given length must hold the drive: past its end the profile would start again, with
        # its fade-in and a jump. Unset (null), the length follows the run (road_length_m).
        raise ConfigError(f"{config.source}: roads.iso.length_m: {road.length_m!r} m is shorter than the "
                          f"distance driven, speed x duration = {driven_m:g} m; make it at least that long, "
                          "or null to follow the run")
    return road_length_m(road.speed_m_s, config.simulation.duration_s, road.fade_in_m, road.n_min_cycles_m,
                         road.length_m)


def iso_road(config: Config, random: np.random.RandomState) -> Road:
    from sim.roads.iso8608 import iso_road as generate

    road, length_m = config.roads.iso, iso_length_m(config)
    return generate(road.road_class, road.speed_m_s, random, length_m, road.waviness,
                    (road.n_min_cycles_m, road.n_max_cycles_m), road.fade_in_m)


def sine_road(config: Config, random: np.random.RandomState) -> Road:
    from sim.roads.profiles import SineRoad

    road = config.roads.sine
    return SineRoad(road.amplitude_m, road.frequency_hz)


def chirp_road(config: Config, random: np.random.RandomState) -> Road:
    from sim.roads.profiles import ChirpRoad

    road = config.roads.chirp
    return ChirpRoad(road.amplitude_m, road.start_hz, road.end_hz, road.sweep_s)


def bumps_road(config: Config, random: np.random.RandomState) -> Road:
    from sim.roads.profiles import BumpsRoad

    road = config.roads.bumps
    check_rise(road.length_m / road.speed_m_s / 2, config.simulation.timestep_s,
               "roads.bumps.length_m / speed_m_s / 2", config.source, config.overrides,
               ("roads.bumps.length_m", "roads.bumps.speed_m_s"))
    starts = tuple(road.start_m + i * road.spacing_m for i in range(road.count))
    # The first bump: a run that meets some of the bumps measures those (a short run of a long
    # sequence is a common, meaningful choice); one that meets none measures level road.
    check_reached(road.start_m / road.speed_m_s, config.simulation.duration_s, "roads.bumps.start_m / speed_m_s",
                  "the first bump", config.source, config.overrides, ("roads.bumps.start_m", "roads.bumps.speed_m_s"))
    return BumpsRoad(starts, (road.height_m,) * road.count, (road.length_m,) * road.count, road.speed_m_s)


def csv_road(config: Config, random: np.random.RandomState) -> Road:
    from sim.roads.profiles import csv_road as read

    road = config.roads.csv
    return read(resolve_path(road.path), road.speed_m_s, road.start_m, config.simulation.duration_s)


def pothole_road(config: Config, random: np.random.RandomState) -> Road:
    """The (1 - cos) dip of ``roads.pothole`` under the left track: the quarter bus stands on it."""
    return _crossed_bump(config, "pothole", -config.roads.pothole.depth_m)


def kerb_road(config: Config, random: np.random.RandomState) -> Road:
    """The (1 - cos) kerb of ``roads.kerb``: the quarter bus stands on the left track, so only a left kerb
    (``roads.kerb.side``; the config refuses a right one for the quarter bus)."""
    if config.roads.kerb.side != "left":
        raise ConfigError(f"{config.source}: roads.kerb.side: {config.roads.kerb.side!r} must be left for the "
                          "quarter_bus (the quarter bus stands on the left track only)")
    return _crossed_bump(config, "kerb", config.roads.kerb.height_m)


ROADS = collections.OrderedDict(step=step_road, bump=bump_road, iso=iso_road, sine=sine_road, chirp=chirp_road,
                                bumps=bumps_road, csv=csv_road, pothole=pothole_road, kerb=kerb_road)


# The bus's: (config, parameters, random state) -> the VehicleRoad of that task.
def _across_the_width(name: str):
    """The bus task that lays the quarter bus's road ``name`` (its checks included) under both tracks, crossed at
    ``roads.<name>.speed_m_s``: the rear wheels meet it wheelbase / speed later."""
    def tracks(config: Config, params, random) -> VehicleRoad:
        road = ROADS[name](config, random)
        return track_road(mb.CORNERS[params.vehicle], {"left": road, "right": road}, params.wheelbase_m,
                          getattr(config.roads, name).speed_m_s, name)
    tracks.__name__ = f"_{name}_tracks"
    return tracks


def _pothole_tracks(config: Config, params, random) -> VehicleRoad:
    dip = pothole_road(config, random)  # the quarter bus's dip, its checks included, under the left track only
    return track_road(mb.CORNERS[params.vehicle], {"left": dip, "right": LevelRoad()}, params.wheelbase_m,
                      config.roads.pothole.speed_m_s, "pothole")


def _kerb_tracks(config: Config, params, random) -> VehicleRoad:
    road = config.roads.kerb
    corners = mb.CORNERS[params.vehicle]
    if road.side == "right" and "fr" not in corners:
        raise ConfigError(f"{config.source}: roads.kerb.side: 'right' must be left for the {params.vehicle} "
                          "(the half bus stands on the left track only)")
    kerb = _crossed_bump(config, "kerb", road.height_m)
    other = "left" if road.side == "right" else "right"
    return track_road(corners, {road.side: kerb, other: LevelRoad()}, params.wheelbase_m, road.speed_m_s, "kerb",
                      reference_height_m=kerb.height_m)


def _rig_tracks(config: Config, params, random) -> VehicleRoad:
    name = config.roads.rig.road  # one of sim.config.RIG_ROAD_NAMES
    return rig_road(mb.CORNERS[params.vehicle], ROADS[name](config, random), "rig")


def _iso_tracks(config: Config, params, random) -> VehicleRoad:
    from sim.roads.two_track import two_track_roads

    road, length_m = config.roads.iso, iso_length_m(config)
    if params.wheelbase_m >= length_m:
        raise ConfigError(f"{config.source}: bus.wheelbase_m: {params.wheelbase_m!r} m makes the rear wheels' delay "
                          f"({params.wheelbase_m / road.speed_m_s:g} s) longer than the generated profile "
                          f"({length_m:g} m, {length_m / road.speed_m_s:g} s at roads.iso.speed_m_s); "
                          "make roads.iso.length_m longer than the wheelbase")
    separation_m = road.coherence_separation_m if road.coherence_separation_m is not None else params.track_m
    corners = mb.CORNERS[params.vehicle]
    tracks = two_track_roads(road.road_class, road.speed_m_s, random, length_m, road.waviness,
                             (road.n_min_cycles_m, road.n_max_cycles_m), road.fade_in_m, road.coherence_model,
                             separation_m, right="fr" in corners)
    return track_road(corners, tracks, params.wheelbase_m, road.speed_m_s, "iso")


def _csv_tracks(config: Config, params, random) -> VehicleRoad:
    road = config.roads.csv
    path = road.two_track_path if params.vehicle == "full_bus" else road.path
    return csv_tracks(resolve_path(path), mb.CORNERS[params.vehicle], road.speed_m_s, road.start_m,
                      params.wheelbase_m, config.simulation.duration_s)


TRACK_ROADS = collections.OrderedDict(step=_across_the_width("step"), bump=_across_the_width("bump"),
                                      bumps=_across_the_width("bumps"), pothole=_pothole_tracks, kerb=_kerb_tracks,
                                      rig=_rig_tracks, iso=_iso_tracks, sine=_across_the_width("sine"),
                                      chirp=_across_the_width("chirp"), csv=_csv_tracks)


def vehicle_road(config: Config, task_name: str, vehicle: str | None = None, random=None) -> VehicleRoad:
    """The road of bus task ``task_name`` (no model is built: the CLI checks a road before any work).

    Raises:
        UserError: unknown task, or the road's file or values are not allowed (one line).
    """
    if task_name not in TRACK_ROADS:
        raise UserError(f"unknown task {task_name!r} of the {vehicle or config.run.vehicle}; "
                        f"choose one of: {', '.join(TRACK_ROADS)}")
    return TRACK_ROADS[task_name](config, bus_parameters(config, vehicle), random_state(random))


