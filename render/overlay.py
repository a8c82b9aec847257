"""What is drawn over a frame: the controller's name, the time, and live traces.

Drawn in OpenGL by MuJoCo itself (``mjr_overlay`` for text, ``mjr_figure`` for
the plots), after the scene and before the pixels are read, so it costs about a
millisecond a frame. The plots fill a strip along the bottom of the frame
(``plot_strip_height``) on a panel of their own, and the scene is drawn only
above it: on a CPU renderer every pixel the scene would draw under the plots
costs time. The plot axes are fixed for the whole episode (and shared
by every tile of a comparison), so only the trace grows as time passes.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

_MAX_POINTS = mujoco.mjMAXLINEPNT - 1
_LINE_RGB = np.array([1.0, 0.55, 0.1], np.float32)


@dataclass(frozen=True)
class Channel:
    """One live plot: a trace column scaled to its display unit.

    Attributes:
        title: the plot's title, with its unit.
        column: name of a ``sim.suite.trace.Trace`` attribute (``deflection`` is Y1 - Y2).
        scale: display value per SI value (1000 for m -> mm).
    """

    title: str
    column: str
    scale: float

    def values(self, trace) -> np.ndarray:
        return self.scale * np.asarray(column(trace, self.column), dtype=float)


def column(trace, name: str) -> np.ndarray:
    """Column ``name`` of a trace: its attribute, or its item (a trace kept as a mapping of columns)."""
    if hasattr(trace, name):
        return getattr(trace, name)
    return trace[name]


CHANNELS = (
    Channel("Y1-Y2, mm", "deflection", 1000.0),
    Channel("body accel., m/s^2", "body_acc", 1.0),
)

# A body with pitch (and roll): its heave at the centre of mass, pitch (nose down > 0), roll (left side up > 0).
BODY_CHANNELS = {"heave": Channel("heave Z, mm", "Z", 1000.0), "pitch": Channel("pitch, deg", "pitch", 180.0 / np.pi),
                 "roll": Channel("roll, deg", "roll", 180.0 / np.pi)}
_MIN_PLOT_PX_FOR_6_TICKS = 280


def plots(body_dofs, width: int, duration_s: float) -> tuple:
    """(channels, xformat, xticks) of the plot strip of a vehicle with ``body_dofs`` in a ``width``-pixel view.

    A body in heave only (the quarter bus): its suspension's deflection and the body's acceleration,
    the time axis as ``Overlay``'s default. A body that pitches: its heave, pitch (and roll), with
    exact tick labels, fewer where a plot is narrow.
    """
    if tuple(body_dofs) == ("heave",):
        return CHANNELS, None, 6
    channels = tuple(BODY_CHANNELS[dof] for dof in body_dofs)
    xticks = 6 if width / len(channels) >= _MIN_PLOT_PX_FOR_6_TICKS else 3
    return channels, exact_xformat(duration_s, xticks), xticks


def shared_ranges(traces, channels=CHANNELS) -> list[tuple[float, float]]:
    """y ranges of each channel covering every trace, with a 10 % margin (symmetric about 0)."""
    ranges = []
    for channel in channels:
        peak = max(float(np.max(np.abs(channel.values(trace)))) for trace in traces)
        peak = 1.1 * peak if peak > 0 else 1.0
        ranges.append((-peak, peak))
    return ranges


class Overlay:
    """Text and live plots of one episode, drawn into the current viewport.

    Args:
        label: headline, e.g. the controller's name.
        caption: a second line, e.g. the road.
        trace: the episode's ``sim.suite.trace.Trace``.
        duration_s: the time axis spans [0, duration_s].
        ranges: y range of each channel (``shared_ranges``).
        channels: the plots, in order (the quarter bus's ``CHANNELS`` by default).
        xformat: the time axis's tick format; None: whole seconds from 3 s on, else tenths.
        xticks: ticks on the time axis (narrow plots: fewer, so that their labels do not run together).
    """

    def __init__(self, label: str, caption: str, trace, duration_s: float, ranges, channels=CHANNELS,
                 xformat: str | None = None, xticks: int = 6):
        self.label = label
        self.caption = caption
        stride = max(1, int(np.ceil(len(column(trace, "t")) / _MAX_POINTS)))
        self._t = np.asarray(column(trace, "t"), dtype=float)[::stride]
        self._figures = []
        for channel, (low, high) in zip(channels, ranges):
            figure = mujoco.MjvFigure()
            mujoco.mjv_defaultFigure(figure)
            figure.title = channel.title
            figure.flg_extend = 0
            figure.flg_ticklabel = [1, 1]
            figure.range = [[0.0, duration_s], [low, high]]
            figure.gridsize = [xticks, 3]
            figure.figurergba = [0.0, 0.0, 0.0, 0.0]
            figure.panergba = [0.05, 0.05, 0.08, 0.6]
            figure.gridrgb = [0.45, 0.45, 0.45]
            figure.textrgb = [1.0, 1.0, 1.0]
            figure.linergb[0] = _LINE_RGB
            figure.linewidth = 2.0
            if xformat is None:
                xformat = "%.0f" if duration_s >= 3 else "%.1f"  # 1-s clips would read 0 0 0 1 1 1
            figure.xformat = xformat
            figure.yformat = "%.3g"
            values = channel.values(trace)[::stride]
            figure.linedata[0, 0:2 * len(values):2] = self._t
            figure.linedata[0, 1:2 * len(values):2] = values
            self._figures.append(figure)

    def draw(self, context: mujoco.MjrContext, width: int, height: int, t: float) -> None:
        """Draws the overlay for time ``t`` in s into the viewport (0, 0, width, height)."""
        strip = plot_strip_height(height)
        scene = mujoco.MjrRect(0, strip, width, height - strip)
        mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_BIG, mujoco.mjtGridPos.mjGRID_TOPLEFT, scene,
                           self.label, "", context)
        mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_NORMAL, mujoco.mjtGridPos.mjGRID_TOPRIGHT, scene,
                           "t", f"{t:5.2f} s", context)
        if width >= 1.2 * height:  # a tall tile has no room for it beside the time
            mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_NORMAL, mujoco.mjtGridPos.mjGRID_BOTTOMRIGHT, scene,
                               self.caption, "", context)
        mujoco.mjr_rectangle(mujoco.MjrRect(0, 0, width, strip), *_STRIP_RGBA)
        points = int(np.searchsorted(self._t, t, side="right"))
        for figure, rect in zip(self._figures, _plot_rects(width, height, len(self._figures))):
            figure.linepnt[0] = points
            mujoco.mjr_figure(rect, figure, context)


_STRIP_RGBA = (0.09, 0.10, 0.12, 1.0)


def exact_xformat(duration_s: float, xticks: int = 6) -> str:
    """A tick format with as many decimals as the ticks k duration / (xticks - 1) need (3 s, 6 ticks: 0.6 s)."""
    spacing = duration_s / (xticks - 1)
    for decimals in range(3):
        if abs(spacing * 10**decimals - round(spacing * 10**decimals)) < 1e-9:
            return f"%.{decimals}f"
    return "%.2f"


def plot_strip_height(height: int) -> int:
    """Height in pixels of the plot strip along the bottom of a frame ``height`` pixels high."""
    return max(height * 3 // 10, 80)


def _plot_rects(width: int, height: int, count: int) -> list:
    """The plots side by side across the strip, each an equal share of the width."""
    plot_w = width // count
    return [mujoco.MjrRect(k * plot_w, 0, plot_w, plot_strip_height(height)) for k in range(count)]
