"""The ``roads`` section: one subsection per road (only ``run.road``'s is read), and their checks."""

from dataclasses import dataclass

from sim import limits
from sim.config.schema import checked, non_negative, nonzero, one_of, positive
from sim.config.run import RIG_ROAD_NAMES
from sim.errors import ConfigError


@dataclass(frozen=True)
class StepRoadConfig:
    """Road step (the bus leaving a pothole): W rises by ``height_m`` in ``rise_time_s``."""

    height_m: float = checked(nonzero)
    rise_time_s: float = checked(positive)
    start_s: float = checked(non_negative)
    speed_m_s: float = checked(positive)  # bus vehicles: the rear wheels meet the step wheelbase / speed later


@dataclass(frozen=True)
class BumpRoadConfig:
    """A (1 - cos) bump ``length_m`` long crossed at ``speed_m_s``, starting ``start_m`` ahead."""

    height_m: float = checked(nonzero)
    length_m: float = checked(positive)
    speed_m_s: float = checked(positive)
    start_m: float = checked(non_negative)


@dataclass(frozen=True)
class IsoRoadConfig:
    """ISO 8608 random road (``sim.roads.iso8608``): class A-H crossed at ``speed_m_s``, from the run's seed."""

    road_class: str = checked(one_of(tuple("ABCDEFGH")))
    speed_m_s: float = checked(positive)
    length_m: float | None = checked(positive)  # null: the run's distance plus the fade-in (iso8608.road_length_m)
    waviness: float = checked(positive)
    n_min_cycles_m: float = checked(positive)
    n_max_cycles_m: float = checked(lambda v: None if 0 < v < 25 else "must be > 0 and < 25 (the 1 cm grid)")
    fade_in_m: float = checked(non_negative)
    # half/full bus: the coherence of the left and right tracks (sim.roads.two_track)
    coherence_model: str = checked(one_of(("isotropic", "independent", "identical")))
    coherence_separation_m: float | None = checked(positive)  # null: bus.track_m


@dataclass(frozen=True)
class SineRoadConfig:
    """W = amplitude_m sin(2 pi frequency_hz t)."""

    amplitude_m: float = checked(nonzero)
    frequency_hz: float = checked(positive)
    speed_m_s: float = checked(positive)  # the wavelength's speed: the bus's rear wheels, the preview's look-ahead


@dataclass(frozen=True)
class ChirpRoadConfig:
    """W = amplitude_m sin(phi), a linear sweep from start_hz to end_hz over sweep_s."""

    amplitude_m: float = checked(nonzero)
    start_hz: float = checked(positive)
    end_hz: float = checked(positive)
    sweep_s: float = checked(positive)
    speed_m_s: float = checked(positive)  # as the sine's


@dataclass(frozen=True)
class BumpsRoadConfig:
    """``count`` (1 - cos) bumps, ``spacing_m`` apart start to start, the first ``start_m`` ahead."""

    count: int = checked(lambda v: None if v >= 1 else "must be >= 1")
    height_m: float = checked(nonzero)
    length_m: float = checked(positive)
    spacing_m: float = checked(positive)
    speed_m_s: float = checked(positive)
    start_m: float = checked(non_negative)


@dataclass(frozen=True)
class CsvRoadConfig:
    """A measured profile: CSV rows of distance_m,height_m (``sim.roads.profiles.read_profile_csv``).

    ``path`` serves the quarter bus and the half bus (one track); ``two_track_path``, rows of
    distance_m,left_m,right_m, the full bus (``sim.roads.tracks.csv_tracks``).
    """

    path: str
    speed_m_s: float = checked(positive)
    start_m: float = checked(non_negative)
    two_track_path: str


@dataclass(frozen=True)
class PotholeRoadConfig:
    """Bus vehicles: a (1 - cos) dip ``depth_m`` deep and ``length_m`` long under the left track only."""

    depth_m: float = checked(positive)
    length_m: float = checked(positive)
    speed_m_s: float = checked(positive)
    start_m: float = checked(non_negative)


@dataclass(frozen=True)
class KerbRoadConfig:
    """Bus vehicles: a (1 - cos) bump under one track (``side``) only."""

    height_m: float = checked(nonzero)
    length_m: float = checked(positive)
    speed_m_s: float = checked(positive)
    start_m: float = checked(non_negative)
    side: str = checked(one_of(("left", "right")))


@dataclass(frozen=True)
class RigRoadConfig:
    """Bus vehicles: the in-phase four-post rig, the quarter-bus road ``road`` under every wheel at once."""

    road: str = checked(one_of(RIG_ROAD_NAMES))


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


def check_road_sizes(config: "Config", source: str) -> None:
    """Bounds the bumps and the ISO profile, whose length follows the duration (``sim.limits``)."""
    simulation = config.simulation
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


def check_roads(roads: RoadsConfig, source: str) -> None:
    """The ISO road's band and length agree; the bumps do not overlap."""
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


def check_kerb_side(config: "Config", source: str) -> None:
    """The quarter and the half bus meet a kerb on their own (left) track only."""
    vehicle = config.run.vehicle
    if config.run.road == "kerb" and vehicle in ("quarter_bus", "half_bus") and config.roads.kerb.side != "left":
        raise ConfigError(f"{source}: roads.kerb.side: {config.roads.kerb.side!r} must be left for run.vehicle "
                          f"{vehicle} (the {vehicle.replace('_', ' ')} stands on the left track only)")
