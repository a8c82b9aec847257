"""The record of an episode: one row per control step, in SI units."""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

# Column order of trace.csv. F is the force applied during the interval that
# starts at t; body_acc is Y1'' at t with that force applied.
COLUMNS = ("t", "W", "W_dot", "Y1", "Y1_dot", "Y2", "Y2_dot", "F", "body_acc")
UNITS = ("s", "m", "m/s", "m", "m/s", "m", "m/s", "N", "m/s^2")


@dataclass
class Trace:
    """Columns of an episode as arrays of equal length (see ``COLUMNS``)."""

    t: np.ndarray
    W: np.ndarray
    W_dot: np.ndarray
    Y1: np.ndarray
    Y1_dot: np.ndarray
    Y2: np.ndarray
    Y2_dot: np.ndarray
    F: np.ndarray
    body_acc: np.ndarray

    def __len__(self) -> int:
        return len(self.t)

    @property
    def deflection(self) -> np.ndarray:
        """Y1 - Y2, m."""
        return self.Y1 - self.Y2

    def to_array(self) -> np.ndarray:
        """Returns the rows as an (n, len(COLUMNS)) array."""
        return np.column_stack([getattr(self, name) for name in COLUMNS])

    def to_csv(self) -> str:
        """Returns the trace as CSV text with a header row, full float precision."""
        table = self.to_array()
        buffer = io.StringIO()
        np.savetxt(buffer, table, delimiter=",", header=",".join(COLUMNS), comments="", fmt="%.17g")
        return buffer.getvalue()

    @classmethod
    def from_csv(cls, path) -> "Trace":
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        return cls(**{name: table[:, i].copy() for i, name in enumerate(COLUMNS)})


class TraceRecorder:
    """Collects rows into preallocated arrays; ``trace()`` returns those recorded so far."""

    def __init__(self, capacity: int):
        self._table = np.full((capacity, len(COLUMNS)), np.nan)
        self._rows = 0

    def clear(self) -> None:
        self._rows = 0

    def record(self, physics, force_n: float) -> None:
        if self._rows == len(self._table):  # longer than planned: grow rather than lose rows
            self._table = np.vstack([self._table, np.full_like(self._table, np.nan)])
        self._table[self._rows] = (
            physics.data.time,
            physics.road_height(),
            physics.road_rate(),
            physics.body_displacement(),
            physics.body_velocity(),
            physics.wheel_displacement(),
            physics.wheel_velocity(),
            force_n,
            physics.body_acceleration(),
        )
        self._rows += 1

    def trace(self) -> Trace:
        rows = self._table[: self._rows]
        return Trace(**{name: rows[:, i].copy() for i, name in enumerate(COLUMNS)})
