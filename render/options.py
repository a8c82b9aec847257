"""Video options of the command-line entry points (``sim.run``, ``render.compare``, ``render.still``).

Wiring into an entry point::

    parser = ...; options.add_video_arguments(parser)
    args = parser.parse_args(argv)
    model = models.quarter_bus.compile_model(config.plant, ...)     # any compiled scene
    options.check_video_arguments(args, model, config.simulation.duration_s)  # before simulating
    ...
    options.write_video_outputs(args, config, results, staging_folder)

Importing this module imports neither mujoco nor an OpenGL backend, so an
entry point may import it before it sets ``MUJOCO_GL``.
"""

from __future__ import annotations

import math
import pathlib
import re

from sim.errors import UserError

DEFAULT_SIZE = (1280, 720)
DEFAULT_FPS = 30.0
DEFAULT_CAMERA = "side"
MAX_SIZE = (3840, 2160)
MIN_SIDE = 32
MAX_FPS = 240.0
VIDEO_NAME = "video.mp4"

_SIZE = re.compile(r"^\s*(\d+)\s*[xX]\s*(\d+)\s*$")


def add_video_arguments(parser, video_flag: bool = True) -> None:
    """Adds --video (when ``video_flag``), --video-fps, --video-size, --camera and --still."""
    if video_flag:
        parser.add_argument("--video", action="store_true",
                            help=f"also write {VIDEO_NAME} beside each trace (offscreen, MUJOCO_GL=egl)")
    parser.add_argument("--video-fps", type=float, default=DEFAULT_FPS, metavar="FPS",
                        help=f"video frame rate (default {DEFAULT_FPS:g})")
    parser.add_argument("--video-size", default=f"{DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]}", metavar="WxH",
                        help="frame size in pixels, even numbers (default %(default)s)")
    parser.add_argument("--camera", default=DEFAULT_CAMERA, metavar="NAME",
                        help="camera of models/scene.xml (default %(default)s)")
    parser.add_argument("--still", action="append", type=float, default=[], metavar="T",
                        help="also write still-<T>s.png, the frame at time T in s (repeatable)")


def parse_size(text: str) -> tuple[int, int]:
    """Parses ``WxH`` into (width, height) in pixels.

    Raises:
        UserError: not WxH, odd, or outside [MIN_SIDE, MAX_SIZE].
    """
    match = _SIZE.match(str(text))
    if not match:
        raise UserError(f"--video-size {text!r}: expected WxH in pixels, e.g. 1280x720")
    width, height = int(match.group(1)), int(match.group(2))
    if not (MIN_SIDE <= width <= MAX_SIZE[0] and MIN_SIDE <= height <= MAX_SIZE[1]):
        raise UserError(f"--video-size {text!r}: width must be {MIN_SIDE}..{MAX_SIZE[0]} and "
                        f"height {MIN_SIDE}..{MAX_SIZE[1]} pixels")
    if width % 2 or height % 2:
        raise UserError(f"--video-size {text!r}: width and height must be even (H.264 yuv420p)")
    return width, height


def check_video_arguments(args, model, duration_s: float | None = None) -> None:
    """Checks the video options before any simulation; also sets ``args.video_size_px``.

    Args:
        args: parsed arguments (``add_video_arguments``).
        model: a compiled scene (``mujoco.MjModel``), for its camera names.
        duration_s: episode length in s; --still times must lie in [0, duration_s).

    Raises:
        UserError: one line naming the option, the value and what is allowed; or
            ``render.backend.RenderBackendError`` when no OpenGL context can be made.
    """
    args.video_size_px = parse_size(args.video_size)
    fps = args.video_fps
    if not (math.isfinite(fps) and 0 < fps <= MAX_FPS):
        raise UserError(f"--video-fps {fps:g}: must be > 0 and <= {MAX_FPS:g} frames per second")
    cameras = [model.camera(k).name for k in range(model.ncam)]
    if args.camera not in cameras:
        raise UserError(f"--camera {args.camera!r}: unknown camera; choose one of: {', '.join(cameras)}")
    for t in args.still:
        if not math.isfinite(t) or t < 0 or (duration_s is not None and t >= duration_s):
            limit = f"[0, {duration_s:g})" if duration_s is not None else ">= 0"
            raise UserError(f"--still {t:g}: the time must be in {limit} s")
    if wants_rendering(args):
        from render import backend

        backend.probe(model)  # no usable OpenGL: fail now, not after simulating


def wants_rendering(args) -> bool:
    return bool(getattr(args, "video", False) or args.still)


def still_name(t: float) -> str:
    return f"still-{t:g}s.png"


def write_video_outputs(args, config, results, out_dir: pathlib.Path,
                        nested: bool | None = None) -> list[pathlib.Path]:
    """Writes video.mp4 and the stills of each result beside its trace, in ``out_dir``.

    Into ``out_dir/<controller>`` when ``nested`` (``--ctrl all``), else into
    ``out_dir``; ``nested=None`` means "more than one result". Pass it when the
    results given are a subset (e.g. only those that did not diverge).
    Returns the files written.
    """
    if not wants_rendering(args):
        return []
    from render import movie

    width, height = getattr(args, "video_size_px", None) or parse_size(args.video_size)
    out_dir = pathlib.Path(out_dir)
    written = []
    for result in results:
        folder = out_dir / result.controller if (len(results) > 1 if nested is None else nested) else out_dir
        folder.mkdir(parents=True, exist_ok=True)
        if getattr(args, "video", False):
            movie.render_video(config, [result], folder / VIDEO_NAME, width, height, args.video_fps, args.camera)
            written.append(folder / VIDEO_NAME)
        if args.still:
            paths = {t: folder / still_name(t) for t in args.still}
            movie.render_stills(config, [result], paths, width, height, args.camera)
            written.extend(paths.values())
    return written
