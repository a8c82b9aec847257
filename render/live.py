"""Frames of an episode while it runs: the Gymnasium environments' ``render()`` (sim.envs).

The recorded videos (``render.frames``) replay a trace; here the state is the live one, given
frame by frame as the road height W, the wheel's Y2 and the body's Y1 (m, from rest) at time t.
The scene is the videos' own (``render.scene``: the road scrolls past the bus at its speed),
without the plot strip. One OpenGL context serves every episode; each new road compiles a new
render model into it (``OffscreenRenderer.use_model``). Nothing is imported or created until an
environment first renders (``sim.envs.quarter`` imports this module then), so environments
that never render need no OpenGL at all.
"""

from __future__ import annotations

import mujoco
import numpy as np

from models import quarter_bus as qb
from render.episodes import drawn_road
from render.offscreen import OffscreenRenderer
from render.options import DEFAULT_CAMERA
from render.scene import Scene

DEFAULT_RENDER_SIZE = (480, 270)  # pixels: small frames, ~70 ms each on a CPU (Mesa llvmpipe)


class LiveRenderer(OffscreenRenderer):
    """Draws a quarter bus on ``road`` from its live state, ``width`` x ``height`` pixels.

    Args:
        config: the episode's config (the plant is compiled; the bump's speed scrolls a step road).
        plant: the episode's plant (``sim.config.PlantConfig``).
        road: the episode's ``sim.roads.base.Road``.
        duration_s: the episode's length, s: the road is built that far ahead.
        width, height: frame size, pixels.
        camera: a camera of models/scene.xml.

    Raises:
        render.backend.RenderBackendError: no usable OpenGL backend.
    """

    def __init__(self, config, plant, road, duration_s: float, width: int, height: int,
                 camera: str = DEFAULT_CAMERA):
        self._config = config
        model = self._compile(plant, road, duration_s, width, height)
        super().__init__(model, width, height, camera)
        self._index()

    def new_episode(self, plant, road, duration_s: float) -> None:
        """Draws the next episode's ``road`` (and ``plant``) in the same context."""
        self.use_model(self._compile(plant, road, duration_s, self.width, self.height))
        self._index()

    def render(self, road_m: float, wheel_m: float, body_m: float, t_s: float) -> np.ndarray:
        """The frame at episode time ``t_s`` with W, Y2, Y1 (m, from rest): a new (height, width, 3) uint8 array."""
        qpos = self.data.qpos
        qpos[self._qpos[0]], qpos[self._qpos[1]], qpos[self._qpos[2]] = road_m, wheel_m, body_m
        mujoco.mj_kinematics(self.model, self.data)
        return self._draw(self.scene.animator, self.scene.speed_m_s * t_s, None, t_s).copy()

    def _compile(self, plant, road, duration_s, width, height):
        self.scene = Scene(plant, width, height, drawn_road(self._config, plant, road), duration_s)
        return self.scene.model

    def _index(self) -> None:
        self._qpos = [int(self.model.joint(name).qposadr[0]) for name in (qb.ROAD_JOINT, qb.WHEEL_JOINT, qb.BODY_JOINT)]
