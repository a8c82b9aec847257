"""Frames of recorded half- and full-bus episodes: the trace is replayed into the model, never re-simulated.

Each frame sets the body's joints body_heave, body_pitch (and body_roll) to Z,
pitch (and roll) of the trace row nearest the frame's time, and each corner's
c_road_heave and c_wheel_heave to W_c and Y2_c, so a video shows exactly the
motion that was simulated; the body points above the wheels then move by
Y1_c = Z - x_c pitch + y_c roll, as the physics has them.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from models import bus
from models import quarter_bus as qb
from render.bus_scene import BusScene
from render.frames import OffscreenRenderer
from render.overlay import BUS_CHANNELS, Overlay, column, exact_xformat, shared_ranges

_MAX_BUS_GEOMS = 400
_FRAMED_ASPECT = 16 / 9
_MIN_PLOT_PX_FOR_6_TICKS = 280


class BusEpisode:
    """One recorded bus episode as the renderer needs it.

    Args:
        trace: the episode's trace: columns ``t``, ``Z``, ``pitch``, ``roll`` (full bus) and, per
            corner c, ``W_c`` and ``Y2_c`` (attributes or items).
        label: the headline of its view (the controller's name).
        params: the bus (``models.bus.BusParameters``).
        road: the ``sim.roads.tracks.VehicleRoad`` it ran on.
        caption: a second line (the road).
    """

    def __init__(self, trace, label: str, params, road, caption: str = ""):
        self.trace, self.label, self.params, self.road, self.caption = trace, label, params, road, caption
        self.vehicle = params.vehicle
        self.corners = bus.CORNERS[params.vehicle]
        self.t = np.asarray(column(trace, "t"), dtype=float)
        if len(self.t) == 0:
            raise ValueError(f"{label}: the trace is empty")
        self.period_s = float(self.t[1] - self.t[0]) if len(self.t) > 1 else 1.0
        self.duration_s = len(self.t) * self.period_s
        body = [("Z", bus.HEAVE_JOINT), ("pitch", bus.PITCH_JOINT)]
        if self.vehicle == "full_bus":
            body.append(("roll", bus.ROLL_JOINT))
        # (joint, values) for every coordinate set from the trace.
        self.coordinates = [(joint, np.asarray(column(trace, name), dtype=float)) for name, joint in body]
        for c in self.corners:
            self.coordinates.append((bus.corner_name(c, qb.ROAD_JOINT), np.asarray(column(trace, f"W_{c}"), float)))
            self.coordinates.append((bus.corner_name(c, qb.WHEEL_JOINT), np.asarray(column(trace, f"Y2_{c}"), float)))

    @classmethod
    def from_results(cls, results, config) -> list["BusEpisode"]:
        """The episodes of ``sim.suite.episode.EpisodeResult`` s of one bus on one road (traces: ``BusTrace``)."""
        from sim.suite.roads import vehicle_road
        from sim.suite.vehicles import bus_parameters

        first = results[0]
        vehicle = first.trace.vehicle
        if any(r.road != first.road or getattr(r.trace, "vehicle", None) != vehicle for r in results):
            raise ValueError("episodes drawn together must share their vehicle and road")
        params = bus_parameters(config, vehicle)
        road = vehicle_road(config, first.road, vehicle, config.run.seed)
        text = caption(first.road, config, vehicle)
        return [cls(r.trace, r.controller, params, road, text) for r in results]

    def row(self, t: float) -> int:
        """Index of the trace row at time ``t`` in s (the last row after the end)."""
        return min(max(int(round(t / self.period_s)), 0), len(self.t) - 1)


def is_bus_result(result) -> bool:
    """Whether ``result`` is an episode of a half or full bus (its trace knows its vehicle)."""
    return getattr(result.trace, "vehicle", None) in bus.CORNERS


def caption(road_name: str, config, vehicle: str) -> str:
    """The second line of a view: the vehicle and its road."""
    name = vehicle.replace("_", " ")
    roads = config.roads
    if road_name == "bump":
        r = roads.bump
        return f"{name}, hump {r.height_m * 100:g} cm x {r.length_m:g} m at {r.speed_m_s * 3.6:.0f} km/h"
    if road_name == "pothole":
        r = roads.pothole
        return (f"{name}, pothole {r.depth_m * 100:g} cm x {r.length_m:g} m under the left wheels "
                f"at {r.speed_m_s * 3.6:.0f} km/h")
    if road_name == "kerb":
        r = roads.kerb
        return (f"{name}, kerb {r.height_m * 100:g} cm under the {r.side} wheels "
                f"at {r.speed_m_s * 3.6:.0f} km/h")
    if road_name == "step":
        r = roads.step
        return f"{name}, road step {r.height_m * 100:g} cm at {r.speed_m_s * 3.6:.0f} km/h"
    if road_name == "iso":
        r = roads.iso
        return f"{name}, ISO 8608 class {r.road_class} road, two tracks, at {r.speed_m_s * 3.6:.0f} km/h"
    if road_name == "rig":
        return f"{name}, four-post rig: {roads.rig.road} under every wheel"
    return f"{name}, {road_name}"


class BusFrameRenderer(OffscreenRenderer):
    """Renders frames of bus episodes offscreen, each ``width`` x ``height`` pixels (as ``FrameRenderer``).

    Args:
        episodes: ``BusEpisode`` objects of one vehicle and road; their plots share their y ranges.
        width, height: frame size, pixels.
        camera: ``side`` or ``three_quarter``.
    """

    def __init__(self, episodes, width: int, height: int, camera: str):
        self.episodes = list(episodes)
        first = self.episodes[0]
        if any(e.road is not first.road or e.params != first.params for e in self.episodes):
            raise ValueError("episodes drawn together must share their bus and road")
        duration = max(episode.duration_s for episode in self.episodes)
        self.scene = BusScene(first.params, width, height, first.road, duration)
        super().__init__(self.scene.model, width, height, camera, _MAX_BUS_GEOMS)
        # The cameras are framed for 16:9; a narrower tile (a comparison's) widens the vertical field of
        # view so that it still holds the whole 12 m bus.
        camera_id = self.model.camera(camera).id
        aspect = width / height
        if aspect < _FRAMED_ASPECT:
            half = math.radians(self.model.cam_fovy[camera_id]) / 2
            self.model.cam_fovy[camera_id] = math.degrees(2 * math.atan(math.tan(half) * _FRAMED_ASPECT / aspect))
        self._addresses = [[self.model.joint(joint).qposadr[0] for joint, _ in e.coordinates]
                           for e in self.episodes]
        channels = BUS_CHANNELS[first.vehicle]
        ranges = shared_ranges([episode.trace for episode in self.episodes], channels)
        xticks = 6 if width / len(channels) >= _MIN_PLOT_PX_FOR_6_TICKS else 3
        self._overlays = [Overlay(e.label, e.caption, e.trace, duration, ranges, channels,
                                  exact_xformat(duration, xticks), xticks) for e in self.episodes]

    def set_state(self, index: int, t: float) -> float:
        """Sets the model to episode ``index``'s trace row at time ``t``; returns that row's time."""
        episode = self.episodes[index]
        row = episode.row(t)
        for address, (_, values) in zip(self._addresses[index], episode.coordinates):
            self.data.qpos[address] = values[row]
        mujoco.mj_kinematics(self.model, self.data)
        return float(episode.t[row])

    def render(self, index: int, t: float, overlay: bool = True) -> np.ndarray:
        """Returns the frame of episode ``index`` at time ``t`` in s, (height, width, 3) uint8.

        The array is reused by the next call: copy it to keep it.
        """
        t_row = self.set_state(index, t)
        return self._draw(self.scene.animator, t_row, self._overlays[index] if overlay else None, t_row)
