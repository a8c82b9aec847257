"""Frames of recorded episodes: the trace is replayed into the model, never re-simulated.

Each frame sets the joint positions road_heave, wheel_heave and body_heave to
W, Y2 and Y1 of the trace row nearest the frame's time, so a video shows
exactly the motion that was simulated (and recorded at the control rate).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from models import quarter_bus as qb
from render import backend
from render.overlay import Overlay, plot_strip_height, shared_ranges
from render.scene import HIDDEN_GROUP, Animator, build_render_model

_MAX_GEOMS = 200


def frame_count(duration_s: float, fps: float) -> int:
    """Frames of a video of ``duration_s`` at ``fps``: round(duration * fps), at least 1."""
    return max(1, int(round(duration_s * fps)))


def frame_times(duration_s: float, fps: float) -> np.ndarray:
    """Times of the frames, s: k / fps for k = 0 .. frame_count - 1."""
    return np.arange(frame_count(duration_s, fps)) / fps


def episode_road(config, road_name: str):
    """The ``sim.roads.base.Road`` of task ``road_name``, built by the task itself from the run's
    seed (an ISO road's phases come from it: the road drawn is the one the episode drove)."""
    from sim.suite.tasks import load_task as load

    return load(road_name, {"config": config, "random": config.run.seed}).task.road


def scroll_speed_m_s(config, road) -> float:
    """Forward speed, m/s: the bump's own; a step road is driven at the bump's speed."""
    return float(getattr(road, "speed_m_s", config.roads.bump.speed_m_s))


class Episode:
    """One recorded episode as the renderer needs it.

    Args:
        result: a ``sim.suite.episode.EpisodeResult`` (its ``trace``, ``controller`` and ``road``).
        config: the config it was run with.
    """

    def __init__(self, result, config):
        self.trace = result.trace
        self.label = result.controller
        self.road_name, self.seed = result.road, config.run.seed
        self.road = episode_road(config, result.road)
        self.speed_m_s = scroll_speed_m_s(config, self.road)
        self.caption = _caption(result.road, config, self.speed_m_s)
        if len(self.trace) == 0:
            raise ValueError(f"{result.controller} on {result.road}: the trace is empty")
        self.period_s = float(self.trace.t[1] - self.trace.t[0]) if len(self.trace) > 1 else 1.0
        self.duration_s = len(self.trace) * self.period_s

    def row(self, t: float) -> int:
        """Index of the trace row at time ``t`` in s (the last row after the end)."""
        return min(max(int(round(t / self.period_s)), 0), len(self.trace) - 1)


def _caption(road_name: str, config, speed_m_s: float) -> str:
    if road_name == "bump":
        bump = config.roads.bump
        return f"bump {bump.height_m * 100:g} cm x {bump.length_m:g} m at {speed_m_s * 3.6:.0f} km/h"
    if road_name == "step":
        return f"road step {config.roads.step.height_m * 100:g} cm at {speed_m_s * 3.6:.0f} km/h"
    return road_name


class OffscreenRenderer:
    """What every renderer shares: one OpenGL context, the scene, a fixed camera and the plot strip.

    A subclass sets the model's state for a frame and calls ``_draw``. Use as a context
    manager, or call ``close``.

    Raises:
        render.backend.RenderBackendError: no usable OpenGL backend.
    """

    def __init__(self, model: mujoco.MjModel, width: int, height: int, camera: str, max_geoms: int):
        self.width, self.height = width, height
        self._camera_name, self._max_geoms = camera, max_geoms
        self._context = backend.create_context(width, height)
        self._mjr = None
        self._option = mujoco.MjvOption()
        self._option.sitegroup[:] = 0
        self._option.geomgroup[HIDDEN_GROUP] = 0
        self._viewport = mujoco.MjrRect(0, 0, width, height)
        self._pixels = np.empty((height, width, 3), dtype=np.uint8)
        self.use_model(model)

    def use_model(self, model: mujoco.MjModel) -> None:
        """Draws ``model`` from now on, in the same OpenGL context (a new road is a new render model).

        The first ``MjrContext`` of a process costs about 0.5 s on Mesa (shader set-up), a later one
        about 40 ms: keeping the context makes a new episode of a live renderer cheap.
        """
        if self._mjr is not None:
            self._mjr.free()
            self._mjr = None
        self.model = model
        self.data = mujoco.MjData(model)
        font = mujoco.mjtFontScale.mjFONTSCALE_150 if self.height >= 540 else mujoco.mjtFontScale.mjFONTSCALE_100
        try:
            self._mjr = backend.make_render_context(self._context, model, font)
        except backend.RenderBackendError:
            self._context = None  # make_render_context freed it
            raise
        self._scene = mujoco.MjvScene(model, maxgeom=self._max_geoms)
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera.fixedcamid = model.camera(self._camera_name).id

    def _draw(self, animator, animate_at, overlay: Overlay | None, t_s: float) -> np.ndarray:
        """Draws the model's current state (kinematics done), animated by ``animator.animate(scene,
        data, animate_at)``, with ``overlay``'s plot strip at time ``t_s`` (None: no strip)."""
        mujoco.mj_camlight(self.model, self.data)
        mujoco.mjv_updateScene(self.model, self.data, self._option, None, self._camera,
                               mujoco.mjtCatBit.mjCAT_ALL, self._scene)
        animator.animate(self._scene, self.data, animate_at)
        if overlay is not None:
            # Draw the scene only above the plot strip, through the part of the camera's
            # frustum that the full frame would show there (the picture above is unchanged).
            strip = plot_strip_height(self.height)
            for camera in self._scene.camera:
                span = camera.frustum_top - camera.frustum_bottom
                camera.frustum_bottom += span * strip / self.height
            viewport = mujoco.MjrRect(0, strip, self.width, self.height - strip)
        else:
            viewport = self._viewport
        mujoco.mjr_render(viewport, self._scene, self._mjr)
        if overlay is not None:
            overlay.draw(self._mjr, self.width, self.height, t_s)
        mujoco.mjr_readPixels(self._pixels, None, self._viewport, self._mjr)
        return np.flipud(self._pixels)

    def close(self) -> None:
        if self._context is not None:
            if self._mjr is not None:
                self._mjr.free()
                self._mjr = None
            self._context.free()
            self._context = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class FrameRenderer(OffscreenRenderer):
    """Renders frames of episodes offscreen, each ``width`` x ``height`` pixels.

    One OpenGL context serves every episode given, so the tiles of a comparison
    share it. Use as a context manager, or call ``close``.

    Args:
        config: the config the episodes ran with (its plant sizes nothing, but is compiled).
        episodes: the ``Episode`` objects to draw; their plots share their y ranges.
        width, height: frame size, pixels.
        camera: name of a camera of the scene.

    Raises:
        render.backend.RenderBackendError: no usable OpenGL backend.
    """

    def __init__(self, config, episodes, width: int, height: int, camera: str):
        self.episodes = list(episodes)
        first = self.episodes[0]
        if any((e.road_name, e.seed, e.speed_m_s) != (first.road_name, first.seed, first.speed_m_s)
               for e in self.episodes):
            raise ValueError("episodes drawn together must share their road and speed")
        duration = max(episode.duration_s for episode in self.episodes)
        model, rest_length = build_render_model(config.plant, width, height, first.road,
                                                first.speed_m_s, first.speed_m_s * duration)
        self._animator = Animator(model, rest_length)
        super().__init__(model, width, height, camera, _MAX_GEOMS)
        self._qpos = {name: self.model.joint(name).qposadr[0]
                      for name in (qb.ROAD_JOINT, qb.WHEEL_JOINT, qb.BODY_JOINT)}
        ranges = shared_ranges([episode.trace for episode in self.episodes])
        self._overlays = [Overlay(e.label, e.caption, e.trace, duration, ranges) for e in self.episodes]

    def render(self, index: int, t: float, overlay: bool = True) -> np.ndarray:
        """Returns the frame of episode ``index`` at time ``t`` in s, (height, width, 3) uint8.

        The array is reused by the next call: copy it to keep it.
        """
        episode = self.episodes[index]
        row = episode.row(t)
        trace = episode.trace
        driven_m = episode.speed_m_s * float(trace.t[row])
        self.data.qpos[self._qpos[qb.ROAD_JOINT]] = trace.W[row]
        self.data.qpos[self._qpos[qb.WHEEL_JOINT]] = trace.Y2[row]
        self.data.qpos[self._qpos[qb.BODY_JOINT]] = trace.Y1[row]
        mujoco.mj_kinematics(self.model, self.data)
        return self._draw(self._animator, driven_m, self._overlays[index] if overlay else None,
                          float(trace.t[row]))


def tile(frames, columns: int) -> np.ndarray:
    """Lays equal-size frames out row by row, ``columns`` per row (black where none)."""
    rows = math.ceil(len(frames) / columns)
    height, width, _ = frames[0].shape
    canvas = np.zeros((rows * height, columns * width, 3), dtype=np.uint8)
    for k, frame in enumerate(frames):
        r, c = divmod(k, columns)
        canvas[r * height:(r + 1) * height, c * width:(c + 1) * width] = frame
    return canvas
