"""Videos and stills of one or several episodes: one view each, tiled when there are several."""

from __future__ import annotations

import math
import pathlib

import numpy as np

from render import video
from render.episodes import Episode
from render.frames import FrameRenderer, frame_times


def layout(count: int, width: int, height: int) -> tuple[int, int, int]:
    """Returns (columns, tile width, tile height) for ``count`` views in a ``width`` x ``height`` frame.

    Up to three views stand side by side (a tall view still holds the whole
    bus, with room for its plots below); more go in two rows. Tile sides are
    even, as H.264 needs; the frame is padded to size.
    """
    columns = count if count <= 3 else math.ceil(count / 2)
    rows = math.ceil(count / columns)
    return columns, (width // columns) // 2 * 2, (height // rows) // 2 * 2


def _compose(renderer: FrameRenderer, t: float, columns: int, width: int, height: int) -> np.ndarray:
    if len(renderer.episodes) == 1:
        return renderer.render(0, t)
    canvas = np.zeros((height, width, 3), dtype=np.uint8)
    for k in range(len(renderer.episodes)):
        r, c = divmod(k, columns)
        y, x = r * renderer.height, c * renderer.width
        canvas[y:y + renderer.height, x:x + renderer.width] = renderer.render(k, t)
    return canvas


def _renderer(config, results, width: int, height: int, camera: str) -> tuple[FrameRenderer, int]:
    columns, tile_w, tile_h = layout(len(results), width, height)
    return FrameRenderer(Episode.from_results(results, config), tile_w, tile_h, camera), columns


def render_video(config, results, path: pathlib.Path, width: int, height: int, fps: float,
                 camera: str) -> int:
    """Writes the MP4 ``path`` of ``results`` (``sim.suite.episode.EpisodeResult``) side by side.

    Returns:
        The number of frames: ``frames.frame_count(duration, fps)``.
    """
    with _renderer(config, results, width, height, camera)[0] as renderer:
        columns = layout(len(results), width, height)[0]
        duration = max(episode.duration_s for episode in renderer.episodes)
        frames = (_compose(renderer, t, columns, width, height) for t in frame_times(duration, fps))
        return video.write_video(path, frames, width, height, fps)


def render_stills(config, results, paths_by_time: dict, width: int, height: int, camera: str) -> None:
    """Writes one PNG per time: ``paths_by_time`` maps a time in s to its path."""
    renderer, columns = _renderer(config, results, width, height, camera)
    with renderer:
        for t, path in paths_by_time.items():
            video.write_png(path, _compose(renderer, float(t), columns, width, height))
