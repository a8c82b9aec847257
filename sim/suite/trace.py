"""The record of an episode of any vehicle: one row per control step, SI units, angles in rad.

Columns of ``trace.csv``: ``t``; per station s (the vehicle's order), named by
``models.vehicle.Vehicle.column``, ``W, W_dot, Y1, Y1_dot, Y2, Y2_dot, F, body_acc``
(``W`` on the quarter bus, ``W_fl`` on the bus); then, on a vehicle of several stations, the
body: ``Z, Z_dot, Z_acc`` and per further body dof ``pitch, pitch_dot, pitch_acc``,
``roll, roll_dot, roll_acc``. A one-station body moves in heave alone and its Y1 is the heave,
so it has no body columns (the quarter bus's trace keeps its nine columns).

Y1 is the body point above the station, Z - x theta + y phi (ISO 8855: pitch positive nose
down, roll positive left side up), body_acc its acceleration; F is the force applied during
the interval that starts at t, and the accelerations are those at t with it applied.
``Trace.station(s)`` is station s as a one-station trace, so every one-station metric applies
to it unchanged.
"""

from __future__ import annotations

import io
from collections.abc import Sequence

import numpy as np

STATION_COLUMNS = ("W", "W_dot", "Y1", "Y1_dot", "Y2", "Y2_dot", "F", "body_acc")
STATION_UNITS = ("m", "m/s", "m", "m/s", "m", "m/s", "N", "m/s^2")
BODY_COLUMNS = {"heave": ("Z", "Z_dot", "Z_acc"), "pitch": ("pitch", "pitch_dot", "pitch_acc"),
                "roll": ("roll", "roll_dot", "roll_acc")}
BODY_UNITS = {"heave": ("m", "m/s", "m/s^2"), "pitch": ("rad", "rad/s", "rad/s^2"),
              "roll": ("rad", "rad/s", "rad/s^2")}
# The quarter bus's columns (one station, unsuffixed), the default of ``Trace``'s array form.
COLUMNS = ("t", *STATION_COLUMNS)


def columns(vehicle) -> tuple[str, ...]:
    """Every column of ``vehicle``'s trace (a ``models.vehicle.Vehicle``), in ``trace.csv`` order."""
    per_station = tuple(vehicle.column(base, s) for s in vehicle.station_names for base in STATION_COLUMNS)
    return ("t", *per_station, *_body(vehicle, BODY_COLUMNS))


def units(vehicle) -> tuple[str, ...]:
    """The unit of each of ``columns(vehicle)``."""
    return ("s", *(STATION_UNITS * len(vehicle.stations)), *_body(vehicle, BODY_UNITS))


def _body(vehicle, table: dict) -> tuple[str, ...]:
    if len(vehicle.stations) == 1:  # its one body point is the heave: Y1 already holds it
        return ()
    return tuple(entry for dof in vehicle.body_dofs for entry in table[dof])


def stations_of(names: Sequence[str]) -> tuple[str, ...]:
    """The stations named by a trace's columns (``W`` -> "", ``W_fl`` -> "fl"), in column order."""
    return tuple("" if name == "W" else name.removeprefix("W_") for name in names
                 if name == "W" or (name.startswith("W_") and not name.startswith("W_dot")))


class _Names:
    """The column names of a vehicle known by its station names alone (``bus_columns``)."""

    def __init__(self, stations: Sequence[str]):
        self.station_names = self.stations = tuple(stations)
        self.body_dofs = ("heave", "pitch", "roll")[:{1: 1, 2: 2}.get(len(self.stations), 3)]

    @staticmethod
    def column(base: str, station: str) -> str:  # models.vehicle.Vehicle.column's rule
        return f"{base}_{station}" if station else base


def bus_columns(corners: Sequence[str]) -> tuple[str, ...]:
    """``columns`` of the quarter bus (one station ""), the half (two corners) or full bus (four),
    from the station names alone: for the callers that know no ``Vehicle`` (the task's recorder,
    ``sim.batch``'s, while they move to ``columns(vehicle)``)."""
    return columns(_Names(corners))


class Trace:
    """The columns of an episode as arrays of equal length.

    A column reads as an attribute or an item: ``trace.Y1``, ``trace["W_fl"]``, ``trace.Z``.

    ``Trace(t, W, W_dot, Y1, Y1_dot, Y2, Y2_dot, F, body_acc)`` (arrays, positional or by
    keyword) is the quarter bus's; ``Trace.from_table(columns, table)`` any vehicle's.
    """

    def __init__(self, *arrays, **named):
        if arrays and named:
            raise TypeError("Trace takes the quarter bus's columns either by position or by keyword, not both")
        if named:
            if tuple(named) != COLUMNS:
                raise TypeError(f"Trace columns {tuple(named)}: expected {COLUMNS} (Trace.from_table for others)")
            arrays = tuple(named.values())
        if len(arrays) != len(COLUMNS):
            raise TypeError(f"Trace takes the {len(COLUMNS)} columns {COLUMNS}, got {len(arrays)} arrays")
        self._set(COLUMNS, [np.asarray(a) for a in arrays])

    @classmethod
    def from_table(cls, names: Sequence[str], table: np.ndarray) -> "Trace":
        """A trace with columns ``names`` (``columns(vehicle)``) from the rows of ``table``."""
        names = tuple(names)
        table = np.asarray(table, dtype=float).reshape(-1, len(names))
        trace = cls.__new__(cls)
        trace._set(names, [table[:, i].copy() for i in range(len(names))])
        return trace

    @classmethod
    def from_columns(cls, names: Sequence[str], arrays: Sequence[np.ndarray]) -> "Trace":
        """A trace with columns ``names`` holding ``arrays`` themselves, not copies (``sim.batch``'s traces:
        each copy's columns are its own rows of one table, which no other copy shares)."""
        names = tuple(names)
        if len(arrays) != len(names) or len({len(a) for a in arrays}) > 1:
            raise ValueError(f"{len(names)} columns need as many arrays of one length, got {len(arrays)}")
        trace = cls.__new__(cls)
        trace._set(names, list(arrays))
        return trace

    def _set(self, names: tuple[str, ...], arrays: list) -> None:
        self.__dict__.update(columns=names, _arrays=dict(zip(names, arrays)), stations=stations_of(names))

    def __len__(self) -> int:
        return len(self._arrays["t"])

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self._arrays[name]
        except KeyError:
            raise KeyError(f"{name!r} is not a column; columns: {', '.join(self.columns)}") from None

    def __getattr__(self, name: str) -> np.ndarray:
        arrays = self.__dict__.get("_arrays")
        if arrays is not None and name in arrays:
            return arrays[name]
        raise AttributeError(f"{type(self).__name__} has no column {name!r}")

    @property
    def corners(self) -> tuple[str, ...]:
        """The stations (the bus's name for them)."""
        return self.stations

    @property
    def vehicle(self) -> str:
        """The vehicle's name, known by its stations (render's callers, while they move to a Vehicle)."""
        return {1: "quarter_bus", 2: "half_bus"}.get(len(self.stations), "full_bus")

    def station(self, station: str) -> "Trace":
        """Station ``station`` as a one-station trace (t, W, W_dot, Y1, ..., F, body_acc)."""
        if station not in self.stations:
            raise KeyError(f"station {station!r}: the trace has {', '.join(map(repr, self.stations))}")
        return Trace(self.t.copy(), *(self[f"{b}_{station}" if station else b].copy() for b in STATION_COLUMNS))

    corner = station  # the bus's name, while its callers move

    @property
    def deflection(self) -> np.ndarray:
        """Y1 - Y2, m, of a one-station trace (``station(s).deflection`` of the others)."""
        if len(self.stations) != 1:
            raise ValueError(f"a trace of stations {self.stations} has a deflection per station: "
                                 "use trace.station(s).deflection")
        station = self.stations[0]
        return self[f"Y1_{station}" if station else "Y1"] - self[f"Y2_{station}" if station else "Y2"]

    def all_finite(self) -> bool:
        """Whether every value of every column is finite (``np.isfinite(to_array()).all()``, with no table
        built: the episodes' failure check)."""
        return all(bool(np.isfinite(array).all()) for array in self._arrays.values())

    def to_array(self) -> np.ndarray:
        """The rows as an (n, len(columns)) array."""
        return np.column_stack([self._arrays[name] for name in self.columns])

    def to_csv(self) -> str:
        """The trace as CSV text with a header row, full float precision."""
        buffer = io.StringIO()
        np.savetxt(buffer, self.to_array(), delimiter=",", header=",".join(self.columns), comments="", fmt="%.17g")
        return buffer.getvalue()

    @classmethod
    def from_csv(cls, path) -> "Trace":
        """Reads any vehicle's ``trace.csv``; its header names the columns."""
        with open(path) as handle:
            header = tuple(handle.readline().strip().split(","))
        stations = stations_of(header)
        if not stations or header not in {COLUMNS, bus_columns(stations)}:
            raise ValueError(f"{path}: header {', '.join(header[:4])}... is not a trace's")
        return cls.from_table(header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2))


def BusTrace(corners: Sequence[str], table: np.ndarray) -> Trace:  # noqa: N802 - the old class's name
    """A bus's trace from its corner names and rows (``sim.batch``'s callers, while they move)."""
    return Trace.from_table(bus_columns(corners), table)



class TraceRecorder:
    """Collects rows into a preallocated table; ``trace()`` returns those recorded so far.

    Args:
        capacity: rows to preallocate (more grow the table).
        names: the columns (``columns(vehicle)``); the quarter bus's by default.
    """

    def __init__(self, capacity: int, names: Sequence[str] = COLUMNS):
        self.columns = tuple(names)
        self._table = np.full((max(capacity, 1), len(self.columns)), np.nan)
        self._rows = 0

    def clear(self) -> None:
        self._rows = 0

    def record_row(self, row) -> None:
        if self._rows == len(self._table):  # longer than planned: grow rather than lose rows
            self._table = np.vstack([self._table, np.full_like(self._table, np.nan)])
        self._table[self._rows] = row
        self._rows += 1

    def record(self, physics, forces_n) -> None:
        """A row of ``physics.trace_row(forces_n)`` (``sim.suite.physics``)."""
        self.record_row(physics.trace_row(forces_n))

    def trace(self) -> Trace:
        return Trace.from_table(self.columns, self._table[: self._rows])
