"""The vector env's step around its physics in compiled calls (``BatchedVehicleEnv._core``).

``CopiesEnv._core_python``'s numpy operations are about 60 calls per env step, each a few microseconds on
256 copies but more with the caches cold from the physics (the quarter bus's 8-9 % of an env step); here
they are element loops in one numba call on the quarter bus (``whole``), three on the bus:

* ``advance``: the action checked finite (nothing written if not: Python then raises check_action's
  error), clipped to [-1, 1] as ``np.clip`` (max, then min) and scaled to newtons, the copies restarting
  now held at 0 N, ``sim.envs.compiled_period.period``, and the observation's ``mj_forward`` with the
  sensors on (the model's disable flags written in its own memory, ``disable_flags``);
* ``observe``: the frames and the divergence bound (``compiled_period.frames``), each copy's own bound
  when one is broken, a MuJoCo warning's every copy diverged, and the reward's terms
  (``compiled_period.reward_terms``; one station: its terms + 0.0, numpy's mean of one value; more:
  the caller's numpy mean between ``observe`` and ``settle``);
* ``settle``: the reward (the terms summed in order from 0.0, as numpy's sum over them), the divergence
  penalty and the diverged copies' zeros, the observation's history moved on, termination and truncation,
  the info's arrays, ``NEXT_STEP``'s zeros of the restarting copies, and the float32 observation.

The operations are ``_core_python``'s, element by element in its order: the same numbers bit for bit
(tests/test_envs_compiled.py holds the two rollouts equal, including -0.0 against 0.0).
"""

from __future__ import annotations

import ctypes

import numpy as np

from controllers.numba_cache import cached_njit
from sim.batch.mujoco_calls import FORWARD, call_model_data
from sim.envs.compiled_period import frames, period, reward_terms

_SCANNED = 64  # int32 words of mjOption read from its gravity on: its discrete settings lie within


def disable_flags(model) -> np.ndarray | None:
    """A (1,) int32 view of ``model.opt.disableflags`` in the model's own memory, so that compiled code can turn
    the sensors on for the observation's ``mj_forward`` as ``BatchedVehicleEnv._forward`` does; None unless
    exactly one word of the mjOption after its gravity follows the flags through three test values (the
    flags are left as they were)."""
    words = (ctypes.c_int32 * _SCANNED).from_address(model.opt.gravity.ctypes.data)
    view = np.frombuffer(words, dtype=np.int32)
    flags, found = int(model.opt.disableflags), None
    try:
        for value in (0x5A5A5, 0x12345, 0x2F0F1):
            model.opt.disableflags = value
            hits = set(np.flatnonzero(view == value).tolist())
            found = hits if found is None else found & hits
    finally:
        model.opt.disableflags = flags
    if found is None or len(found) != 1:
        return None
    return view[found.pop():][:1]


@cached_njit
def advance(values, resetting, index, scale, clip, force, mj, model_ptr, data_ptr, force_actuator, substeps, rk4, h,
            time, heights, rates, drives, step, end, road_dof, wheel_dof, road_actuator, length, minus_k, damping,
            mass, qpos, qvel, ctrl, warning_counts, disable_flags, sensor_bit):  # pragma: no cover - compiled
    """The forces of ``values`` (copies, stations) into ``force`` (module text; ``clip`` False: ``values`` are
    the forces already, the body's), one period, and the observation's ``mj_forward`` with the sensors on
    (``disable_flags``: the model's, without ``sensor_bit`` for it); False, with nothing written, if a value is
    not finite."""
    copies, stations = values.shape
    for i in range(copies):
        for s in range(stations):
            if not np.isfinite(values[i, s]):
                return False
    for i in range(copies):
        for s in range(stations):
            x = values[i, s]
            if clip:
                x = x if x > -1.0 else -1.0
                x = (x if x < 1.0 else 1.0) * scale
            force[i, s] = 0.0 if resetting[i] else x
    period(mj, model_ptr, data_ptr, force.reshape(-1), force_actuator, substeps, rk4, h, time, heights, rates, drives,
           index, step, end, road_dof, wheel_dof, road_actuator, length, minus_k, damping, mass, qpos, qvel, ctrl,
           warning_counts)
    flags = disable_flags[0]
    disable_flags[0] = flags & ~sensor_bit
    call_model_data(mj[FORWARD], model_ptr, data_ptr)
    disable_flags[0] = flags
    return True


@cached_njit
def observe(frame, a, b, x, c, y, q, s, qpos, qvel, qacc, sensordata, limit, diverged, warning_counts,
            warnings_before, buffer, body_acc, deflection, wheel_dof, road_dof, force, weights, references,
            terms):  # pragma: no cover - compiled
    """Every copy's frame, whether it diverged, and the reward's terms into ``buffer`` (terms, copies,
    stations); with one station also into ``terms`` (terms, copies) as buffer + 0.0 (module text)."""
    if frames(frame, a, b, x, c, y, q, s, qpos, qvel, qacc, sensordata, limit):
        diverged[:] = False
    else:  # then per copy
        for i in range(diverged.shape[0]):
            inside = True
            for k in range(i * q, (i + 1) * q):
                inside = inside and abs(qpos[k]) < limit
            for k in range(i * q, (i + 1) * q):
                inside = inside and abs(qvel[k]) < limit
            diverged[i] = not inside
    warnings = warning_counts.sum()
    if warnings > warnings_before[0]:
        diverged[:] = True
        warnings_before[0] = warnings
    reward_terms(buffer, frame, body_acc, deflection, qpos, wheel_dof, road_dof, force.reshape(-1), weights,
                 references)
    if buffer.shape[2] == 1:
        for j in range(buffer.shape[0]):
            for i in range(buffer.shape[1]):
                terms[j, i] = buffer[j, i, 0] + 0.0


@cached_njit
def settle(terms, diverged, resetting, next_step, penalty, steps, episode_steps, history, frame, force, time,
           info, force_n, flags, observation):  # pragma: no cover - compiled
    """The step's outcome (module text): ``info`` (terms, copies: the reward's terms, the divergence's, the
    time, then the reward), ``force_n`` (copies, stations), ``flags`` (terminated, truncated, done; copies) and
    the float32 ``observation`` of ``history`` (copies, frames, entries) moved on by ``frame``. Returns whether
    a copy restarts now (``resetting``)."""
    copies, frames_held, entries = history.shape
    terms_count, stations = terms.shape[0], force.shape[1]
    any_resetting = False
    for i in range(copies):
        steps[i] += 1
        restarting = resetting[i]
        any_resetting = any_resetting or restarting
        gone = diverged[i] and not restarting
        r = 0.0
        for j in range(terms_count):
            r += terms[j, i]
        if gone:
            r = -penalty
            for j in range(terms_count):
                info[j, i] = 0.0
            info[terms_count, i] = r
            for e in range(entries):
                frame[i, e] = 0.0
        else:
            for j in range(terms_count):
                info[j, i] = terms[j, i]
            info[terms_count, i] = 0.0
        info[terms_count + 1, i] = time[i]
        for s in range(stations):
            force_n[i, s] = force[i, s]
        for k in range(frames_held - 1):
            for e in range(entries):
                history[i, k, e] = history[i, k + 1, e]
        for e in range(entries):
            history[i, frames_held - 1, e] = frame[i, e]
        if gone:
            for k in range(frames_held):
                for e in range(entries):
                    history[i, k, e] = 0.0
        flags[0, i] = gone
        flags[1, i] = (not gone) and steps[i] >= episode_steps and not restarting
        flags[2, i] = flags[0, i] or flags[1, i]
        if next_step and restarting:
            r = 0.0
            for j in range(terms_count + 2):
                info[j, i] = 0.0
            for s in range(stations):
                force_n[i, s] = 0.0
        info[terms_count + 2, i] = r
        for k in range(frames_held):
            for e in range(entries):
                observation[i, k * entries + e] = np.float32(history[i, k, e])
    return any_resetting


@cached_njit
def whole(values, resetting, index, next_step, info, force_n, flags, observation, scale, clip, force, mj, model_ptr,
          data_ptr, force_actuator, substeps, rk4, h, time, heights, rates, drives, step, end, road_dof, wheel_dof,
          road_actuator, length, minus_k, damping, mass, qpos, qvel, ctrl, warning_counts, disable_flags, sensor_bit,
          frame, a, b, x, c, y, q, s, qacc, sensordata, limit, diverged, warnings_before, buffer, body_acc, deflection,
          weights, references, terms, penalty, steps, episode_steps, history):  # pragma: no cover - compiled
    """``advance``, ``observe`` and ``settle`` in one call (one station, whose terms are ``observe``'s): -1 if a
    value is not finite (nothing written), else whether a copy restarts now."""
    if not advance(values, resetting, index, scale, clip, force, mj, model_ptr, data_ptr, force_actuator, substeps,
                   rk4, h, time, heights, rates, drives, step, end, road_dof, wheel_dof, road_actuator, length,
                   minus_k, damping, mass, qpos, qvel, ctrl, warning_counts, disable_flags, sensor_bit):
        return -1
    observe(frame, a, b, x, c, y, q, s, qpos, qvel, qacc, sensordata, limit, diverged, warning_counts,
            warnings_before, buffer, body_acc, deflection, wheel_dof, road_dof, force, weights, references, terms)
    return 1 if settle(terms, diverged, resetting, next_step, penalty, steps, episode_steps, history, frame, force,
                       time, info, force_n, flags, observation) else 0
