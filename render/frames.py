"""Frames of recorded episodes of any vehicle: the trace replayed into the render model (``render.episodes``)."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from render.offscreen import OffscreenRenderer
from render.overlay import Overlay, plots, shared_ranges
from render.scene import Scene


def frame_count(duration_s: float, fps: float) -> int:
    """Frames of a video of ``duration_s`` at ``fps``: round(duration * fps), at least 1."""
    return max(1, int(round(duration_s * fps)))


def frame_times(duration_s: float, fps: float) -> np.ndarray:
    """Times of the frames, s: k / fps for k = 0 .. frame_count - 1."""
    return np.arange(frame_count(duration_s, fps)) / fps


class FrameRenderer(OffscreenRenderer):
    """Renders frames of episodes offscreen, each ``width`` x ``height`` pixels.

    One OpenGL context serves every episode given, so the tiles of a comparison share it. Use as a
    context manager, or call ``close``.

    Args:
        episodes: ``render.episodes.Episode`` objects of one ``Stage``; their plots share their y ranges.
        width, height: frame size, pixels.
        camera: name of a camera of the vehicle's scene (``side``, ``three_quarter``).

    Raises:
        render.backend.RenderBackendError: no usable OpenGL backend.
    """

    def __init__(self, episodes, width: int, height: int, camera: str):
        self.episodes = list(episodes)
        stage = self.episodes[0].stage
        if any(e.stage is not stage for e in self.episodes):
            raise ValueError("episodes drawn together must share their vehicle and road")
        duration = max(episode.duration_s for episode in self.episodes)
        self.scene = Scene(stage.params, width, height, stage.road, duration)
        super().__init__(self.scene.model, width, height, camera)
        framed = self.scene.world.framed_aspect
        aspect = width / height
        if framed is not None and aspect < framed:
            # The cameras are framed for ``framed``; a narrower tile (a comparison's) widens the vertical
            # field of view so that it still holds the whole 12 m bus.
            camera_id = self.model.camera(camera).id
            half = math.radians(self.model.cam_fovy[camera_id]) / 2
            self.model.cam_fovy[camera_id] = math.degrees(2 * math.atan(math.tan(half) * framed / aspect))
        self._addresses = [[self.model.joint(joint).qposadr[0] for joint, _ in e.coordinates] for e in self.episodes]
        channels, xformat, xticks = plots(stage.vehicle.body_dofs, width, duration)
        ranges = shared_ranges([episode.trace for episode in self.episodes], channels)
        self._overlays = [Overlay(e.label, stage.caption, e.trace, duration, ranges, channels, xformat, xticks)
                          for e in self.episodes]

    def set_state(self, index: int, t: float) -> float:
        """Sets the model to episode ``index``'s trace row at time ``t`` in s; returns that row's time."""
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
        driven_m = 0.0 if self.scene.speed_m_s is None else self.scene.speed_m_s * t_row
        return self._draw(self.scene.animator, driven_m, self._overlays[index] if overlay else None, t_row)
