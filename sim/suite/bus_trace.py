"""The record of a half- or full-bus episode: one row per control step, SI units, angles in rad.

Columns of ``trace.csv``: ``t``; per corner c (``models.bus.CORNERS`` order)
``W_c, W_dot_c, Y1_c, Y1_dot_c, Y2_c, Y2_dot_c, F_c, body_acc_c``; then the
body: ``Z, Z_dot, Z_acc, pitch, pitch_dot, pitch_acc`` and, for the full bus,
``roll, roll_dot, roll_acc``. Y1_c is the body point above corner c,
Z - x_c theta + y_c phi (ISO 8855: pitch positive nose down, roll positive left
side up), body_acc_c its acceleration; F_c is the force applied during the
interval that starts at t, and the accelerations are those at t with it applied.
``BusTrace.corner(c)`` is corner c as a quarter-bus ``sim.suite.trace.Trace``,
so every quarter-bus metric applies to it unchanged.
"""

from __future__ import annotations

import io
from collections.abc import Sequence

import numpy as np

from sim.suite.trace import COLUMNS as QUARTER_COLUMNS
from sim.suite.trace import Trace

CORNER_COLUMNS = ("W", "W_dot", "Y1", "Y1_dot", "Y2", "Y2_dot", "F", "body_acc")
CORNER_UNITS = ("m", "m/s", "m", "m/s", "m", "m/s", "N", "m/s^2")
BODY_COLUMNS = ("Z", "Z_dot", "Z_acc", "pitch", "pitch_dot", "pitch_acc", "roll", "roll_dot", "roll_acc")
BODY_UNITS = ("m", "m/s", "m/s^2", "rad", "rad/s", "rad/s^2", "rad", "rad/s", "rad/s^2")
_ROLL_COLUMNS = ("roll", "roll_dot", "roll_acc")


def body_columns(corners: Sequence[str]) -> tuple[str, ...]:
    """The body's columns: no roll for the half bus (two corners, one plane)."""
    return BODY_COLUMNS if len(corners) == 4 else tuple(c for c in BODY_COLUMNS if c not in _ROLL_COLUMNS)


def columns(corners: Sequence[str]) -> tuple[str, ...]:
    """Every column of a vehicle's trace, in ``trace.csv`` order."""
    per_corner = tuple(f"{name}_{corner}" for corner in corners for name in CORNER_COLUMNS)
    return ("t", *per_corner, *body_columns(corners))


def units(corners: Sequence[str]) -> tuple[str, ...]:
    body = dict(zip(BODY_COLUMNS, BODY_UNITS))
    return ("s", *(CORNER_UNITS * len(corners)), *(body[name] for name in body_columns(corners)))


def corners_of(names: Sequence[str]) -> tuple[str, ...]:
    """The corners named by a trace's columns (``W_fl`` ... ), in column order."""
    return tuple(name.removeprefix("W_") for name in names if name.startswith("W_") and not name.startswith("W_dot"))


class BusTrace:
    """The columns of a bus episode as arrays of equal length.

    A column reads as an attribute or an item: ``trace.Z``, ``trace["W_fl"]``.

    Args:
        corners: the vehicle's corners, in order.
        table: array (rows, len(columns(corners))).
    """

    def __init__(self, corners: Sequence[str], table: np.ndarray):
        self.corners = tuple(corners)
        self.columns = columns(self.corners)
        table = np.asarray(table, dtype=float).reshape(-1, len(self.columns))
        self._table = table
        self._index = {name: i for i, name in enumerate(self.columns)}

    def __len__(self) -> int:
        return len(self._table)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self._table[:, self._index[name]]
        except KeyError:
            raise KeyError(f"{name!r} is not a column; columns: {', '.join(self.columns)}") from None

    def __getattr__(self, name: str) -> np.ndarray:
        if name.startswith("_") or "_index" not in self.__dict__:
            raise AttributeError(name)
        if name in self._index:
            return self._table[:, self._index[name]]
        raise AttributeError(f"{type(self).__name__} has no column {name!r}")

    @property
    def vehicle(self) -> str:
        return "full_bus" if len(self.corners) == 4 else "half_bus"

    def corner(self, corner: str) -> Trace:
        """Corner ``corner`` as a quarter-bus trace (t, W, W_dot, Y1, ..., F, body_acc)."""
        if corner not in self.corners:
            raise KeyError(f"corner {corner!r}: the {self.vehicle} has {', '.join(self.corners)}")
        return Trace(t=self.t.copy(), **{name: self[f"{name}_{corner}"].copy() for name in QUARTER_COLUMNS[1:]})

    def deflection(self, corner: str) -> np.ndarray:
        """Y1_c - Y2_c, m."""
        return self[f"Y1_{corner}"] - self[f"Y2_{corner}"]

    def to_array(self) -> np.ndarray:
        return self._table.copy()

    def to_csv(self) -> str:
        """The trace as CSV text with a header row, full float precision."""
        buffer = io.StringIO()
        np.savetxt(buffer, self._table, delimiter=",", header=",".join(self.columns), comments="", fmt="%.17g")
        return buffer.getvalue()

    @classmethod
    def from_csv(cls, path) -> "BusTrace":
        """Reads a bus ``trace.csv``; its header names the corners."""
        with open(path) as handle:
            header = handle.readline().strip().split(",")
        corners = corners_of(header)
        if tuple(header) != columns(corners):
            raise ValueError(f"{path}: header {header[:4]}... is not a bus trace's ({', '.join(columns(corners))})")
        return cls(corners, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2))


class BusTraceRecorder:
    """Collects rows into a preallocated table; ``trace()`` returns those recorded so far."""

    def __init__(self, corners: Sequence[str], capacity: int):
        self.corners = tuple(corners)
        self._table = np.full((max(capacity, 1), len(columns(self.corners))), np.nan)
        self._rows = 0

    def clear(self) -> None:
        self._rows = 0

    def record_row(self, row: np.ndarray) -> None:
        if self._rows == len(self._table):  # longer than planned: grow rather than lose rows
            self._table = np.vstack([self._table, np.full_like(self._table, np.nan)])
        self._table[self._rows] = row
        self._rows += 1

    def record(self, physics, forces_n: np.ndarray) -> None:
        """A row from the accessors of ``sim.suite.bus_physics.BusPhysics``."""
        self.record_row(physics.trace_row(forces_n))

    def trace(self) -> BusTrace:
        return BusTrace(self.corners, self._table[: self._rows].copy())
