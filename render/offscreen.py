"""The offscreen drawing every renderer shares: one OpenGL context, a render model, a fixed camera, a plot strip.

``render.frames`` replays recorded episodes through it, ``render.live`` draws the Gymnasium
environments' live state.
"""

from __future__ import annotations

import mujoco
import numpy as np

from render import backend
from render.meshes import HIDDEN_GROUP
from render.overlay import Overlay, plot_strip_height

MAX_GEOMS = 400  # an MjvScene's room: the full bus's render model has 65 geoms


class OffscreenRenderer:
    """What every renderer shares: one OpenGL context, the scene, a fixed camera and the plot strip.

    A subclass sets the model's state for a frame and calls ``_draw``. Use as a context
    manager, or call ``close``.

    Raises:
        render.backend.RenderBackendError: no usable OpenGL backend.
    """

    def __init__(self, model: mujoco.MjModel, width: int, height: int, camera: str, max_geoms: int = MAX_GEOMS):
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
