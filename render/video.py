"""Writes MP4 videos and PNG stills atomically: a temporary file in the same folder, then a rename.

A failure at any point (the renderer, the encoder, Ctrl-C) removes the temporary
file, so a path holds either the complete new file or what it held before.
Videos are H.264 (yuv420p) written by the ffmpeg binary of ``imageio-ffmpeg``.
"""

from __future__ import annotations

import contextlib
import os
import pathlib
import tempfile

from sim.errors import UserError

# libx264 "ultrafast" encodes a 1280x720 frame in about 7 ms of one core
# ("veryfast": 18 ms, a third of the file size); at crf 23 (its default) the
# overlay's text stays sharp. Rendering leaves no time for a slower preset.
_ENCODER_ARGS = ("-preset", "ultrafast")
_CRF = 23


def check_writable(path: pathlib.Path, option: str) -> None:
    """Fails now, before any rendering, when ``path`` could not be written.

    Raises:
        UserError: names ``option``, the path and why.
    """
    path = pathlib.Path(path)
    if path.is_dir():
        raise UserError(f"{option} {str(path)!r}: is a folder; give a file name")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, prefix=f".{path.name}.", suffix=".probe"):
            pass
    except OSError as error:
        raise UserError(f"{option} {str(path)!r}: cannot write there: {error.strerror or error}") from None


@contextlib.contextmanager
def _atomic_path(path: pathlib.Path):
    """Yields a temporary path beside ``path`` (same suffix) that replaces it when the block succeeds."""
    path = pathlib.Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
        os.close(handle)
    except OSError as error:
        raise UserError(f"{str(path)!r}: cannot write there: {error.strerror or error}") from None
    temporary = pathlib.Path(name)
    try:
        yield temporary
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)  # mkstemp makes it private; a result is not
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def _mediapy():
    import imageio_ffmpeg
    import mediapy

    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    return mediapy


def write_video(path: pathlib.Path, frames, width: int, height: int, fps: float) -> int:
    """Encodes ``frames`` (an iterable of (height, width, 3) uint8 arrays) into the MP4 ``path``.

    Args:
        path: the .mp4 file to write.
        frames: the frames, in order; each is encoded as soon as it is given.
        width, height: frame size, pixels (even numbers: yuv420p halves the colour planes).
        fps: frames per second.

    Returns:
        The number of frames written.
    """
    mediapy = _mediapy()
    count = 0
    with _atomic_path(path) as temporary:
        with mediapy.VideoWriter(temporary, (height, width), fps=fps, crf=_CRF,
                                 ffmpeg_args=list(_ENCODER_ARGS)) as writer:
            for frame in frames:
                writer.add_image(frame)
                count += 1
    return count


def write_png(path: pathlib.Path, image) -> None:
    """Writes ``image`` ((height, width, 3) uint8) as the PNG ``path``."""
    mediapy = _mediapy()
    with _atomic_path(path) as temporary:
        mediapy.write_image(temporary, image)


def write_text(path: pathlib.Path, text: str) -> None:
    """Writes ``text`` to ``path`` atomically."""
    with _atomic_path(path) as temporary:
        temporary.write_text(text)


def read_video(path: pathlib.Path):
    """Decodes the video ``path`` into a (frames, height, width, 3) uint8 array.

    ``mediapy.read_video`` (1.2.7) passes ffmpeg the option -vsync, which the
    ffmpeg 9 of imageio-ffmpeg no longer has; imageio-ffmpeg's own reader is used.
    """
    import imageio_ffmpeg
    import numpy as np

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    width, height = meta["size"]
    frames = [np.frombuffer(data, dtype=np.uint8).reshape(height, width, 3) for data in reader]
    return np.stack(frames) if frames else np.zeros((0, height, width, 3), np.uint8)
