"""The vector env's physics of one policy period as compiled functions: the forces written, then per physics
step the road plates driven and MuJoCo stepped, the clocks and the road tables' entries moved on, and the
plates driven once more for the observation's forward; the frames' gather and the reward's terms after it.
``sim.envs.compiled_step`` calls them within its env step.

The Python period (``BatchedVehicleEnv._period_python``) makes about 30 numpy calls and ten MuJoCo calls per
period, each a few microseconds on 256 copies, around every copy's physics; here they are compiled code,
which calls MuJoCo's C functions (``sim.batch.mujoco_calls``) with the bindings' own model and data pointers.
The operations are the Python period's, element by element in its order: the drive's
((wheel - W) - length) (-k2) - (wheel' - W') c2, over the plate's mass, plus the table's drive
(``BatchedVehicleEnv._drive``); the first physics step as ``sim.envs.vector._step_forwarded`` with RK4
(checks, ``mj_forwardSkip`` from the velocity stage, or ``mj_forward`` after a warning's reset, the
acceleration check, ``mj_RungeKutta``), the others ``mj_step``. The same numbers bit for bit
(tests/test_envs_compiled.py holds the two periods' rollouts equal).
"""

from __future__ import annotations

import numpy as np

from controllers.numba_cache import cached_njit
from sim.batch.mujoco_calls import (CHECK_ACC, CHECK_POS, CHECK_VEL, FORWARD, FORWARD_SKIP, RUNGE_KUTTA, STEP,
                                     VELOCITY_STAGE, call_model_data, call_model_data_int, call_model_data_int_int)
from sim.batch.mujoco_calls import mujoco_functions  # noqa: F401 - the vector env reads it here
from sim.batch.source_columns import source



def check_dofs(model) -> None:
    """Raises ValueError unless ``model`` (one copy) has as many position as velocity coordinates: the period,
    the frames and the Python period read qvel and qacc at qpos's addresses (a ball or free joint breaks that)."""
    if model.nq != model.nv:
        raise ValueError(f"the vector env's vehicle has nq {model.nq} != nv {model.nv} (a ball or free joint): "
                         "its copies are read at one address for qpos, qvel and qacc")


def copy_addresses(offsets: np.ndarray, n: int, block: int) -> np.ndarray:
    """Flat addresses (copies x stations, copy-major) of a single vehicle's ``offsets`` in each of ``n``
    equal blocks of ``block`` entries (qpos, qvel, ctrl of ``sim.batch.copies``' models)."""
    return (np.arange(n)[:, None] * block + np.asarray(offsets, dtype=np.int64)[None, :]).reshape(-1)


@cached_njit
def _drive(heights, rates, drives, index, road_dof, wheel_dof, road_actuator, length, minus_k, damping, mass,
           qpos, qvel, ctrl):  # pragma: no cover - compiled
    """``BatchedVehicleEnv._drive`` of every plate f (copy-major): W, W' at the table's entry index[f]."""
    for f in range(index.shape[0]):
        e = index[f]
        w, w_dot = heights[e], rates[e]
        qpos[road_dof[f]] = w
        qvel[road_dof[f]] = w_dot
        force = ((qpos[wheel_dof[f]] - w) - length[f]) * minus_k[f]
        force = force - (qvel[wheel_dof[f]] - w_dot) * damping[f]
        ctrl[road_actuator[f]] = force / mass[f] + drives[e]


@cached_njit
def period(mj, model_ptr, data_ptr, forces, force_actuator, substeps, rk4, h, time, heights, rates, drives, index,
           step, end, road_dof, wheel_dof, road_actuator, length, minus_k, damping, mass, qpos, qvel, ctrl,
           warning_counts):  # pragma: no cover - compiled
    """One policy period of every copy (module text). ``forces``: (copies x stations) flat, at
    ``force_actuator``; ``index``: each plate's road entry now, moved on by ``step`` up to ``end`` per physics
    step (``sim.envs.road_bank.RoadBank.advance``), left at the period's end; ``time``: each copy's clock."""
    for f in range(forces.shape[0]):
        ctrl[force_actuator[f]] = forces[f]
    for sub in range(substeps):
        _drive(heights, rates, drives, index, road_dof, wheel_dof, road_actuator, length, minus_k, damping, mass,
               qpos, qvel, ctrl)
        if sub == 0 and rk4:  # sim.envs.vector._step_forwarded
            before = warning_counts.sum()
            call_model_data(mj[CHECK_POS], model_ptr, data_ptr)
            call_model_data(mj[CHECK_VEL], model_ptr, data_ptr)
            if warning_counts.sum() == before:
                call_model_data_int_int(mj[FORWARD_SKIP], model_ptr, data_ptr, VELOCITY_STAGE, 1)
            else:
                call_model_data(mj[FORWARD], model_ptr, data_ptr)
            call_model_data(mj[CHECK_ACC], model_ptr, data_ptr)
            call_model_data_int(mj[RUNGE_KUTTA], model_ptr, data_ptr, 4)
        else:
            call_model_data(mj[STEP], model_ptr, data_ptr)
        for i in range(time.shape[0]):
            time[i] += h
        for f in range(index.shape[0]):
            index[f] = min(index[f] + step, end[f])
    _drive(heights, rates, drives, index, road_dof, wheel_dof, road_actuator, length, minus_k, damping, mass,
           qpos, qvel, ctrl)


@cached_njit
def frames(out, a, b, x, c, y, q, s, qpos, qvel, qacc, sensordata, limit):  # pragma: no cover - compiled
    """Every copy's frame into ``out`` (copies, entries): ``StationLayout.observation_table``'s
    source[a] - x source[b] + y source[c] of each copy's (qpos, qvel, qacc, sensordata, 0, 1), read in
    place; returns whether every qpos and qvel is within ``limit`` (a NaN is not)."""
    for i in range(out.shape[0]):
        for e in range(a.shape[0]):
            value = (source(i, a[e], q, s, qpos, qvel, qacc, sensordata)
                     - x[e] * source(i, b[e], q, s, qpos, qvel, qacc, sensordata))
            out[i, e] = value + y[e] * source(i, c[e], q, s, qpos, qvel, qacc, sensordata)
    for k in range(qpos.shape[0]):
        if not (abs(qpos[k]) < limit and abs(qvel[k]) < limit):
            return False
    return True


@cached_njit
def reward_terms(out, frames, body_acc, deflection, qpos, wheel_dof, road_dof, forces, weights,
                 references):  # pragma: no cover - compiled
    """``sim.envs.setup.Setup.reward_terms`` of every copy and station into ``out`` (REWARD_TERMS, copies,
    stations): -w (v / ref)^2 of the body's acceleration above the station (frame column body_acc + s), the
    deflection (deflection + s), the tyre's (qpos of the wheel less the plate's) and the force, the same
    operations (numpy's square of a float64 is its product with itself)."""
    stations = out.shape[2]
    for i in range(out.shape[1]):
        for s in range(stations):
            f = i * stations + s
            values = (frames[i, body_acc + s], frames[i, deflection + s], qpos[wheel_dof[f]] - qpos[road_dof[f]],
                      forces[f])
            for j in range(4):
                ratio = values[j] / references[j]
                out[j, i, s] = -weights[j] * (ratio * ratio)
