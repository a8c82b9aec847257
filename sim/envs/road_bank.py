"""Every copy's road at every physics step of its episode: what the batched environment drives its plates with.

A copy's road (a ``sim.roads.base.Road`` on the quarter bus, a ``sim.roads.tracks.VehicleRoad`` of one
road per station on the bus) is tabulated once when its episode starts, at the episode's physics
times, by the roads' array functions: one vectorised evaluation per station instead of a Python
call per station, copy and physics step. ``now()`` then gives every copy's W, W' and plate drive at
its own step with three gathers (while every copy is at the same step, as when all started together:
three views of one block each); ``advance()`` moves every copy one physics step on. A copy
stepped past its episode (the step before a NEXT_STEP autoreset) holds its road's last value.

The times are the episode's clock as MuJoCo keeps it (0, h, h + h, ...: each step adds h, a
sequential ``cumsum``), the times at which the single environment asks each station's ``at(t)``;
the road's array functions (``Road.heights_and_rates``) and its scalar ``at`` do the same operations
on an ISO or CSV road (bit for bit); a closed-form road's (``np.cos`` against ``math.cos``) agree to
an ulp or so.
"""

from __future__ import annotations

import numpy as np

from controllers.numba_cache import cached_njit
from sim.roads.tracks import DelayedRoad

BYTES_PER_VALUE = 24  # per copy, station and physics step: the road's height, rate and plate drive, float64
STAGING_BYTES = 8 << 20  # set_many's buffer of a few copies' tables: in cache, beside the tables


@cached_njit
def _write_tables(tables, staging, part, h):  # pragma: no cover - compiled
    """Copies ``part``'s heights and rates (``staging[j, 0]``, ``staging[j, 1]``, each (columns, stations)) into
    the step-major ``tables`` (3, columns, n, stations) at copy ``part[j]``, with each step's plate drive
    2 (W(k + 1) - W(k) - W'(k) h) / h^2 (the last step's W(k + 1) its own W: it holds its end), the
    operations of numpy's ``2.0 * (ahead - heights - rates * h) / (h * h)`` in its order: the same numbers.
    Step by step, the copies within (the tables' order), so that the writes of a step are one run."""
    hh = h * h
    columns, stations = staging.shape[2], staging.shape[3]
    for k in range(columns):
        ahead = k + 1 if k + 1 < columns else k
        for j in range(part.shape[0]):
            i = part[j]
            for s in range(stations):
                w, r = staging[j, 0, k, s], staging[j, 1, k, s]
                tables[0, k, i, s] = w
                tables[1, k, i, s] = r
                tables[2, k, i, s] = 2.0 * ((staging[j, 0, ahead, s] - w) - r * h) / hh


class RoadBank:
    """The roads of ``n`` copies of a vehicle of ``stations`` stations, ``columns`` physics steps of
    ``timestep_s`` each (module text). Flat arrays, step-major, then copy, then station: copies at the
    same step (all of them, unless some restarted alone) are read from one contiguous block.

    Beside W and W' each step holds the road plate's drive, 2 (W(k + 1) - W(k) - W'(k) h) / h^2: the
    constant acceleration that takes the plate from W(k) to W(k + 1) over the step
    (``sim.suite.layout.drive_road_plates``, the same operations on the same numbers).
    """

    def __init__(self, n: int, columns: int, stations: int, timestep_s: float):
        self.columns, self.stations, self.h = columns, stations, float(timestep_s)
        self._tables = np.zeros((3, columns, n, stations))
        self.heights, self.rates, self.drives = (table.reshape(-1) for table in self._tables)
        self.times = np.concatenate([[0.0], np.cumsum(np.full(columns - 1, timestep_s))])  # the clock, s
        first = np.arange(n * stations).reshape(n, stations)  # (n, stations): step 0
        self._step, self._first = n * stations, first
        self._end = first + (columns - 1) * self._step
        self._index = first.copy()  # each copy's (and station's) entry at its step now (_indices)
        self._out = tuple(np.empty((n, stations)) for _ in range(3))
        self._step_now = 0  # the step of every copy while they are all at the same one (None: they are not)
        # set_many's buffer: up to STAGING_BYTES of copies (at least one: no more than one copy's own
        # temporaries once were), made when first needed.
        self._chunk = max(1, min(n, STAGING_BYTES // (BYTES_PER_VALUE * columns * stations)))
        self._buffer = None

    def set(self, i: int, road) -> None:
        """Copy ``i``'s episode starts on ``road`` (its step back to 0)."""
        self.set_many([i], [road])

    def set_many(self, index, roads) -> None:
        """Copies ``index`` (distinct) start their episodes on ``roads``, one each (their steps back to 0).
        A few copies at a time are tabulated copy by copy into a small buffer, then written into the
        step-major tables with their drives in one compiled pass (``_write_tables``): written one copy at a
        time, each value would be a cache line of its own."""
        index = np.asarray(index, dtype=int)
        for start in range(0, len(index), self._chunk):
            part = index[start:start + self._chunk]
            staging = self._staging(len(part))
            for j, road in enumerate(roads[start:start + len(part)]):
                self._tabulate(road, staging[j, 0], staging[j, 1])
            _write_tables(self._tables, staging, part, self.h)
        self._indices()[index] = self._first[index]
        self._step_now = 0 if (self._index == self._first).all() else None  # a restart of all copies aligns them

    def _staging(self, copies: int) -> np.ndarray:
        """The buffer of ``copies`` copies' (height, rate, drive) tables, (copies, 3, columns, stations)."""
        if self._buffer is None or len(self._buffer) < copies:
            self._buffer = np.empty((copies, 3, self.columns, self.stations))
        return self._buffer[:copies]

    def _tabulate(self, road, heights: np.ndarray, rates: np.ndarray) -> None:
        """Each station's W and W' of ``road`` at the clock into ``heights``, ``rates``, each (columns, stations)."""
        roads = getattr(road, "roads", (road,))  # a VehicleRoad's stations, or the quarter bus's one road
        done = {}  # stations on the same road (both tracks of a one-track road, a rig) are tabulated once
        for s, station_road in enumerate(roads):
            key = (id(station_road.road), station_road.delay_s) if isinstance(station_road, DelayedRoad) else id(
                station_road)
            if key in done:
                heights[:, s], rates[:, s] = heights[:, done[key]], rates[:, done[key]]
                continue
            heights[:, s], rates[:, s] = station_road.heights_and_rates(self.times)
            done[key] = s

    def _indices(self) -> np.ndarray:
        """Each copy's and station's entry in the flat tables, brought up to date (while the copies are at
        the same step, ``advance`` moves only ``_step_now``)."""
        if self._step_now is not None:
            np.add(self._first, self._step_now * self._step, out=self._index)
        return self._index

    def now(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every copy's W, W' and plate drive at its step, each (n, stations), m, m/s and m/s^2 (views of the
        tables or buffers that the next call overwrites: read them, do not write them)."""
        if self._step_now is not None:  # every copy at the same step: one contiguous block of each table
            return tuple(self._tables[:, self._step_now])
        height, rate, drive = self._out
        self.heights.take(self._index, out=height)
        self.rates.take(self._index, out=rate)
        self.drives.take(self._index, out=drive)
        return height, rate, drive

    def entries(self) -> np.ndarray:
        """Each copy's and station's entry in the flat tables at its step, flat (copy-major): the bank's own
        array, which compiled code moves on as ``advance`` does (``min(entry + stride, last)`` per physics
        step, ``last_entries``), then tells the bank with ``moved``."""
        return self._indices().reshape(-1)

    @property
    def stride(self) -> int:
        """How far one physics step moves an entry."""
        return self._step

    def last_entries(self) -> np.ndarray:
        """Each copy's and station's entry at its episode's last step, flat (copy-major)."""
        return self._end.reshape(-1)

    def moved(self, steps: int) -> None:
        """``entries()`` were moved ``steps`` physics steps on (``advance`` that many times)."""
        if self._step_now is not None:
            self._step_now = min(self._step_now + steps, self.columns - 1)

    def advance(self) -> None:
        """Every copy one physics step on (a copy at its episode's last step stays there)."""
        if self._step_now is not None:
            self._step_now = min(self._step_now + 1, self.columns - 1)
            return
        self._index += self._step
        np.minimum(self._index, self._end, out=self._index)
