"""Frames of a bus environment's live state: the videos' scene (``render.scene``) posed from the physics.

``render.live`` draws the quarter bus's three coordinates; a bus has a body in heave, pitch (and
roll) on N stations, so its frame sets every joint of the render model by name from the live
physics (the render model is ``models.bus.build_spec`` of the same parameters: the same joints,
the same rest state), the road drawn and scrolled as ``render.frames`` draws a recorded episode
(``render.episodes.drawn_road``; the rig's plates move with their W). Nothing is imported until
an environment first renders, so environments that never render need no OpenGL.
"""

from __future__ import annotations

import mujoco
import numpy as np

from render.episodes import drawn_road
from render.offscreen import OffscreenRenderer
from render.options import DEFAULT_CAMERA
from render.scene import Scene


class VehicleFrames(OffscreenRenderer):
    """Draws the bus of ``config`` (``vehicle``) on ``road`` from its joint positions, ``width`` x ``height``.

    Raises:
        render.backend.RenderBackendError: no usable OpenGL backend.
    """

    def __init__(self, config, vehicle: str, road, duration_s: float, width: int, height: int,
                 camera: str = DEFAULT_CAMERA):
        from sim.suite.vehicles import bus_parameters

        self._params = bus_parameters(config, vehicle)
        self._config = config
        super().__init__(self._compile(road, duration_s, width, height), width, height, camera)

    def new_episode(self, road, duration_s: float) -> None:
        """Draws the next episode's ``road`` in the same OpenGL context."""
        self.use_model(self._compile(road, duration_s, self.width, self.height))

    def _compile(self, road, duration_s: float, width: int, height: int) -> mujoco.MjModel:
        self.scene = Scene(self._params, width, height, drawn_road(self._config, self._params, road), duration_s)
        return self.scene.model

    def render(self, joints: dict[str, float], t_s: float) -> np.ndarray:
        """The frame at episode time ``t_s`` with the joints at ``joints`` (name -> position, m or rad):
        a new (height, width, 3) uint8 array."""
        for name, value in joints.items():
            self.data.qpos[self.model.joint(name).qposadr[0]] = value
        mujoco.mj_kinematics(self.model, self.data)
        driven_m = 0.0 if self.scene.speed_m_s is None else self.scene.speed_m_s * t_s
        return self._draw(self.scene.animator, driven_m, None, t_s).copy()
