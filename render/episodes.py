"""Recorded episodes as the renderer needs them: the trace replayed into the model, never re-simulated.

A frame sets the body's joints (body_heave, body_pitch, body_roll: the vehicle's body dofs) to the
trace's Z, pitch and roll, and each station's road_heave and wheel_heave to its W and Y2, at the
trace row nearest the frame's time, so a video shows exactly the motion that was simulated (and
recorded at the control rate); the body point above station s then moves by
Y1_s = Z - x_s pitch + y_s roll, as the physics has it. A one-station vehicle's names are
unsuffixed (``models.vehicle``) and its trace has no Z: its body's heave is the station's Y1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models import bus
from models import quarter_bus as qb
from models import vehicle as mv
from render.overlay import column
from render.road_meshes import TravelledRoad
from render.scene import element

_BODY_JOINTS = {"heave": bus.HEAVE_JOINT, "pitch": bus.PITCH_JOINT, "roll": bus.ROLL_JOINT}
_BODY_COLUMNS = {"heave": "Z", "pitch": "pitch", "roll": "roll"}


@dataclass(frozen=True)
class Stage:
    """What every view of one picture shares.

    Attributes:
        vehicle: the ``models.vehicle.Vehicle``.
        params: what its render model is built from (``render.scene.vehicle_spec``).
        road_name: the road task.
        road: the ``render.road_meshes.TravelledRoad`` drawn, or None (the rig: each plate moves with its W).
        caption: the views' second line (the vehicle and its road).
    """

    vehicle: mv.Vehicle
    params: object
    road_name: str
    road: TravelledRoad | None
    caption: str


def episode_road(config, road_name: str):
    """The ``sim.roads.base.Road`` of quarter-bus task ``road_name``, built by the task itself from the run's
    seed (an ISO road's phases come from it: the road drawn is the one the episode drove)."""
    from sim.suite.tasks import load_task as load

    return load(road_name, {"config": config, "random": config.run.seed}).task.road


def scroll_speed_m_s(config, road) -> float:
    """Forward speed of a quarter-bus road, m/s: the road's own; a step road is driven at the bump's speed."""
    return float(getattr(road, "speed_m_s", config.roads.bump.speed_m_s))


def stage(config, road_name: str, vehicle_name: str) -> Stage:
    """The ``Stage`` of ``vehicle_name`` on road task ``road_name`` of ``config`` (its seed's road)."""
    if vehicle_name not in bus.CORNERS:  # the quarter bus
        params, road = config.plant, episode_road(config, road_name)
        vehicle, speed = mv.from_plant(params), scroll_speed_m_s(config, road)
    else:
        from sim.suite.roads import vehicle_road
        from sim.suite.vehicles import bus_parameters

        params = bus_parameters(config, vehicle_name)
        road = vehicle_road(config, road_name, vehicle_name, config.run.seed)
        vehicle, speed = mv.from_bus(params), getattr(getattr(config.roads, road_name, None), "speed_m_s", None)
    return Stage(vehicle, params, road_name, drawn_road(config, params, road),
                 caption(road_name, config, vehicle, speed))


def drawn_road(config, params, road) -> TravelledRoad | None:
    """How ``road`` is drawn under the vehicle of ``params`` (``render.scene.vehicle_spec``).

    The quarter bus's ``sim.roads.base.Road`` lies under its one wheel at x = 0; a bus's
    ``sim.roads.tracks.VehicleRoad`` is drawn as its tracks when it is travelled, else (the rig) None.
    """
    if not isinstance(params, bus.BusParameters):
        return TravelledRoad(scroll_speed_m_s(config, road), {"left": road})
    geometry = bus.corner_geometry_m(params)
    travelled = travelled_road(road, bus.CORNERS[params.vehicle], geometry)
    if travelled is None:
        return None
    half_track = params.track_m / 2 if params.vehicle == "full_bus" else 0.0
    return TravelledRoad(travelled[0], travelled[1], max(x for x, _ in geometry.values()), half_track)


def travelled_road(road, corners, geometry):
    """The road's speed and its tracks' front-wheel roads, or None when it is not a travelled road.

    A travelled road: the front corners carry each track's road and every rear
    corner that same road ``wheelbase / speed`` later (``sim.roads.tracks.DelayedRoad``).

    Args:
        road: a ``sim.roads.tracks.VehicleRoad``.
        corners: the vehicle's corners, in order.
        geometry: {c: (x, y)} of each wheel, m (``models.bus.corner_geometry_m``).

    Returns:
        (speed m/s, {track: Road}) or None.
    """
    from sim.roads.tracks import FRONT_CORNERS, TRACK_OF_CORNER, DelayedRoad

    fronts = {TRACK_OF_CORNER[c]: road.corner(c) for c in corners if c in FRONT_CORNERS}
    speeds = []
    for c in corners:
        if c in FRONT_CORNERS:
            continue
        rear = road.corner(c)
        front = fronts.get(TRACK_OF_CORNER[c])
        if not isinstance(rear, DelayedRoad) or front is None or rear.road is not front:
            return None
        front_x = max(x for k, (x, _) in geometry.items() if k in FRONT_CORNERS)
        speeds.append((front_x - geometry[c][0]) / rear.delay_s)
    if not speeds or max(speeds) - min(speeds) > 1e-9 * max(speeds):
        return None
    return speeds[0], fronts


def caption(road_name: str, config, vehicle: mv.Vehicle, speed_m_s: float | None) -> str:
    """The second line of a view: the road (a one-station vehicle: today's quarter-bus wording, without
    the vehicle's name; several stations: the vehicle's name first)."""
    roads = config.roads
    at = f"at {speed_m_s * 3.6:.0f} km/h" if speed_m_s is not None else ""
    if len(vehicle.stations) == 1:
        if road_name == "bump":
            return f"bump {roads.bump.height_m * 100:g} cm x {roads.bump.length_m:g} m {at}"
        if road_name == "step":
            return f"road step {roads.step.height_m * 100:g} cm {at}"
        return road_name
    name = vehicle.name.replace("_", " ")
    r = getattr(roads, road_name, None)
    texts = {
        "bump": lambda: f"hump {r.height_m * 100:g} cm x {r.length_m:g} m {at}",
        "bumps": lambda: f"{r.count} humps {r.height_m * 100:g} cm x {r.length_m:g} m, {r.spacing_m:g} m apart {at}",
        "pothole": lambda: f"pothole {r.depth_m * 100:g} cm x {r.length_m:g} m under the left wheels {at}",
        "kerb": lambda: f"kerb {r.height_m * 100:g} cm under the {r.side} wheels {at}",
        "step": lambda: f"road step {r.height_m * 100:g} cm {at}",
        "iso": lambda: f"ISO 8608 class {r.road_class} road, two tracks, {at}",
        "rig": lambda: f"four-post rig: {r.road} under every wheel",
    }
    return f"{name}, {texts[road_name]() if road_name in texts else road_name}"


class Episode:
    """One recorded episode on its ``Stage``.

    Args:
        stage: the vehicle and road it ran on (shared by the episodes drawn together).
        trace: its trace: ``t`` and the columns of ``coordinates`` (attributes or items).
        label: the headline of its view (the controller's name).

    Attributes:
        coordinates: [(joint name, values)] of every joint set from the trace.
    """

    def __init__(self, stage: Stage, trace, label: str):
        self.stage, self.trace, self.label = stage, trace, label
        vehicle = stage.vehicle
        self.t = np.asarray(column(trace, "t"), dtype=float)
        if len(self.t) == 0:
            raise ValueError(f"{label} on {stage.road_name}: the trace is empty")
        self.period_s = float(self.t[1] - self.t[0]) if len(self.t) > 1 else 1.0
        self.duration_s = len(self.t) * self.period_s
        self.coordinates = []
        for dof in vehicle.body_dofs:
            name = _BODY_COLUMNS[dof]
            if len(vehicle.stations) == 1 and dof == "heave":
                name = vehicle.column("Y1", vehicle.stations[0].name)  # the body above its one station
            self.coordinates.append((_BODY_JOINTS[dof], np.asarray(column(trace, name), dtype=float)))
        for s in vehicle.station_names:
            for joint, base in ((qb.ROAD_JOINT, "W"), (qb.WHEEL_JOINT, "Y2")):
                self.coordinates.append((element(s, joint), np.asarray(column(trace, vehicle.column(base, s)), float)))

    @classmethod
    def from_results(cls, results, config) -> list["Episode"]:
        """The episodes of ``sim.suite.episode.EpisodeResult`` s of one vehicle on one road, on one ``Stage``."""
        first = results[0]
        vehicle = _vehicle_name(first)
        if any(r.road != first.road or _vehicle_name(r) != vehicle for r in results):
            raise ValueError("episodes drawn together must share their vehicle and road")
        shared = stage(config, first.road, vehicle)
        return [cls(shared, r.trace, r.controller) for r in results]

    def row(self, t: float) -> int:
        """Index of the trace row at time ``t`` in s (the last row after the end)."""
        return min(max(int(round(t / self.period_s)), 0), len(self.t) - 1)


def _vehicle_name(result) -> str:
    """The vehicle of a result: a bus's trace knows it; the quarter bus's trace is its own."""
    return getattr(result.trace, "vehicle", None) or "quarter_bus"
