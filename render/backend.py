"""The offscreen OpenGL context, chosen from ``MUJOCO_GL`` when it is created.

``mujoco.GLContext`` is fixed when ``mujoco`` is first imported, which may be
before an entry point sets ``MUJOCO_GL``; the backend module is therefore picked
here, from the environment at the time of the call. A failure is a
``RenderBackendError``: one line that names the backend tried and what to install.
"""

from __future__ import annotations

import gc
import importlib
import sys
import warnings
import os

from sim.errors import UserError

DEFAULT_BACKEND = "egl"

# MUJOCO_GL value -> (module holding GLContext, what to install when it fails).
_BACKENDS = {
    "egl": ("mujoco.egl", "install libegl1 and libgl1-mesa-dri (Mesa, CPU) or an NVIDIA driver, "
                          "or set MUJOCO_GL=osmesa (libosmesa6)"),
    "osmesa": ("mujoco.osmesa", "install libosmesa6, or set MUJOCO_GL=egl (libegl1, libgl1-mesa-dri)"),
    "glfw": ("mujoco.glfw", "needs a display (DISPLAY) and libglfw3; offscreen, set MUJOCO_GL=egl"),
}


class RenderBackendError(UserError):
    """No usable OpenGL backend: the message names the backend and what to install."""


def backend_name() -> str:
    """The backend that ``create_context`` will try: ``MUJOCO_GL``, or egl when unset."""
    return os.environ.get("MUJOCO_GL", "").strip().lower() or DEFAULT_BACKEND


def create_context(width: int, height: int):
    """Returns a current offscreen ``GLContext`` of the backend of ``backend_name()``.

    Args:
        width: framebuffer width, pixels.
        height: framebuffer height, pixels.

    Raises:
        RenderBackendError: unknown backend, or its libraries are missing or fail.
    """
    name = backend_name()
    if name not in _BACKENDS:
        raise RenderBackendError(f"MUJOCO_GL={name!r} is not an offscreen backend; "
                                 f"use one of: {', '.join(_BACKENDS)}")
    module_name, advice = _BACKENDS[name]
    failure = None
    # A GLContext whose __init__ failed (no libOSMesa, no EGL) fails again in its __del__ when the
    # error that holds it is dropped; Python prints that as "Exception ignored in ...". It is the
    # same failure, already said in our one line: it is dropped under a silent unraisable hook.
    hook, sys.unraisablehook = sys.unraisablehook, lambda unraisable: None
    try:
        try:
            with warnings.catch_warnings():  # glfw warns for each failed call: our one line says it all
                warnings.simplefilter("ignore")
                module = importlib.import_module(module_name)
                context = module.GLContext(width, height)
                context.make_current()
        except Exception as error:  # ImportError, OSError, RuntimeError, GLError: all mean "not usable"
            failure = " ".join(str(error).split())[:160] or type(error).__name__
        if failure is not None:
            gc.collect()  # the half-made context, should a cycle still hold it
    finally:
        sys.unraisablehook = hook
    if failure is not None:
        raise RenderBackendError(f"MUJOCO_GL={name}: cannot create an OpenGL context ({failure}); {advice}")
    return context


def import_mujoco():
    """Imports mujoco, turning a broken ``MUJOCO_GL`` backend into a ``RenderBackendError``.

    ``import mujoco`` itself loads the backend named by ``MUJOCO_GL`` and fails
    with a traceback (not always an ImportError) when its libraries are missing:
    entry points call this first, before anything else imports mujoco.
    """
    try:
        with warnings.catch_warnings():  # MUJOCO_GL=glfw without a display warns here already
            warnings.simplefilter("ignore")
            import mujoco

            # dm_control picks its renderer at import too, from MUJOCO_GL and PYOPENGL_PLATFORM
            # (MUJOCO_GL=osmesa with PYOPENGL_PLATFORM=egl is an ImportError there).
            import dm_control.mujoco  # noqa: F401
    except Exception as error:
        name = backend_name()
        advice = _BACKENDS.get(name, (None, "unset MUJOCO_GL or set it to egl"))[1]
        platform = os.environ.get("PYOPENGL_PLATFORM")
        if platform and platform.strip().lower() != name:
            advice = f"PYOPENGL_PLATFORM={platform} disagrees with it: unset PYOPENGL_PLATFORM; {advice}"
        detail = " ".join(str(error).split())[:160] or type(error).__name__
        raise RenderBackendError(f"MUJOCO_GL={name}: importing mujoco failed ({detail}); {advice}") from None
    return mujoco


def make_render_context(context, model, font_scale):
    """Returns ``mujoco.MjrContext(model, font_scale)`` on the current ``context``.

    Raises:
        RenderBackendError: the backend gave a context that OpenGL cannot use (the
            glfw backend without a display does so); ``context`` is freed.
    """
    import mujoco

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            render_context = mujoco.MjrContext(model, font_scale)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, render_context)
    except Exception as error:
        context.free()
        name = backend_name()
        advice = _BACKENDS.get(name, (None, "set MUJOCO_GL=egl"))[1]
        detail = " ".join(str(error).split())[:160] or type(error).__name__
        raise RenderBackendError(f"MUJOCO_GL={name}: OpenGL is not usable ({detail}); {advice}") from None
    return render_context


def probe(model) -> None:
    """Makes and frees a small context for ``model``: fails now rather than after a simulation."""
    import mujoco

    context = create_context(64, 64)
    render_context = make_render_context(context, model, mujoco.mjtFontScale.mjFONTSCALE_100)
    render_context.free()
    context.free()
