"""A copy's observation source read column by column from compiled code: the (qpos, qvel, qacc, sensordata,
0, 1) row that ``sim.suite.layout.StationLayout``'s gathers index, read in place from MuJoCo's arrays of a
model of equal copies (``sim.batch.copies``) instead of copied into one row. Used by the bus's compiled
loop (``sim.batch.compiled_loop``) and the vector env's frames (``sim.envs.compiled_period``); kept apart
from both so that the vector env does not import the batched loop's laws.
"""

from __future__ import annotations

from controllers.numba_cache import cached_njit


@cached_njit
def source(i, column, q, s, qpos, qvel, qacc, sensordata):  # pragma: no cover - compiled
    """Column ``column`` of copy i's (qpos, qvel, qacc, sensordata, 0, 1) row."""
    if column < q:
        return qpos[i * q + column]
    if column < 2 * q:
        return qvel[i * q + column - q]
    if column < 3 * q:
        return qacc[i * q + column - 2 * q]
    if column < 3 * q + s:
        return sensordata[i * s + column - 3 * q]
    return 0.0 if column == 3 * q + s else 1.0
