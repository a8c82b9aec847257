"""The Warp kernels of ``sim.batch.warp_backend``: the road drive and the control laws, one thread per world.

They are ``sim.batch.compiled_loop``'s road drive and laws (passive, PID, sky/ground dampers)
written for MuJoCo Warp's batched state (``qpos``, ``qvel``, ``ctrl`` of shape (worlds, n)),
so that a control step never leaves the device. The state is float32 (MuJoCo Warp's);
the laws compute in float64 from it, as the C loop does from its float64 state.

The step counters live on the device (``counters``: [physics step, control step]), not in
kernel arguments, so that a control step is the same launches every time and can be
captured once as a CUDA graph.

Importing this module imports warp: only ``sim.batch.warp_backend`` does, once it knows
the package is there.
"""

from __future__ import annotations

import warp as wp

# Law codes: the same as sim.batch.compiled_loop's.
PASSIVE, PID, DAMPERS = 0, 1, 2


@wp.func
def _clip(value: wp.float64, limit: wp.float64) -> wp.float64:
    """``sim.batch.loop_kernels.clip``: comparisons, so a NaN passes and a NaN limit bounds nothing."""
    out = value
    if out < -limit:
        out = -limit
    if out > limit:
        out = limit
    return out


@wp.func
def _pid(kp: wp.float64, ki: wp.float64, kd: wp.float64, period: wp.float64, setpoint: wp.float64,
         limit: wp.float64, held: wp.float64, measured: wp.float64, measured_rate: wp.float64) -> wp.vec2d:
    """``controllers.pid.pid_law``, the same operations in the same order: (F, the I term now)."""
    error = setpoint - measured
    proportional = kp * error
    derivative = kd * (-measured_rate)
    integral = held + ki * error * period
    if limit == limit:
        if integral > limit:
            integral = limit
        elif integral < -limit:
            integral = -limit
        unclamped = proportional + integral + derivative
        if wp.abs(unclamped) > limit and (error > wp.float64(0.0)) == (unclamped > wp.float64(0.0)) \
                and (error < wp.float64(0.0)) == (unclamped < wp.float64(0.0)):
            integral = held
    return wp.vec2d(proportional + integral + derivative, integral)


@wp.kernel
def control(code: int, gains: wp.array(dtype=wp.float64), controller_limit: wp.float64,
            force_limit: wp.float64, diverged_force: wp.float64,
            qpos: wp.array2d(dtype=float), qvel: wp.array2d(dtype=float), ctrl: wp.array2d(dtype=float),
            body: int, wheel: int, force_actuator: int, memory: wp.array(dtype=wp.float64),
            running: wp.array(dtype=wp.int32), counters: wp.array(dtype=wp.int32),
            rows: wp.array3d(dtype=float)):
    """One control step of every world: the law, the divergence check and clip of
    ``loop_kernels.apply_and_record``, the force into ``ctrl`` and the trace's row
    ``counters[1]`` (F, Y1, Y1', Y2, Y2': ``rows[k, column, world]``)."""
    world = wp.tid()
    y1 = wp.float64(qpos[world, body])
    y2 = wp.float64(qpos[world, wheel])
    y1_dot = wp.float64(qvel[world, body])
    y2_dot = wp.float64(qvel[world, wheel])
    f = wp.float64(0.0)
    if code == PID:
        out = _pid(gains[0], gains[1], gains[2], gains[3], gains[4], controller_limit, memory[world],
                   y1 - y2, y1_dot - y2_dot)
        memory[world] = out[1]
        f = _clip(out[0], controller_limit)
    elif code == DAMPERS:
        f = _clip(-gains[0] * y1_dot + gains[1] * y2_dot, controller_limit)
    if not (wp.abs(f) < diverged_force):
        running[world] = 0
    if running[world] == 0:
        f = wp.float64(0.0)
    f = _clip(f, force_limit)
    ctrl[world, force_actuator] = float(f)
    k = counters[1]
    rows[k, 0, world] = float(f)
    rows[k, 1, world] = qpos[world, body]
    rows[k, 2, world] = qvel[world, body]
    rows[k, 3, world] = qpos[world, wheel]
    rows[k, 4, world] = qvel[world, wheel]


@wp.kernel
def drive_road(table: wp.array2d(dtype=wp.float64), counters: wp.array(dtype=wp.int32),
               qpos: wp.array2d(dtype=float), qvel: wp.array2d(dtype=float), ctrl: wp.array2d(dtype=float),
               road: int, wheel: int, road_actuator: int, tyre: wp.array2d(dtype=wp.float64),
               road_mass: wp.float64):
    """``sim.suite.physics.drive_road_plates`` for every world at physics step ``counters[0]``:
    the plate on W, W' and its drive (``table[j]``: W, W', the drive's acceleration, as
    ``compiled_loop.road_table``); ``tyre[world]``: the tyre's spring length, stiffness, damping."""
    world = wp.tid()
    j = counters[0]
    w = table[j, 0]
    w_rate = table[j, 1]
    qpos[world, road] = float(w)
    qvel[world, road] = float(w_rate)
    stretch = (wp.float64(qpos[world, wheel]) - w) - tyre[world, 0]
    tyre_force = -tyre[world, 1] * stretch - tyre[world, 2] * (wp.float64(qvel[world, wheel]) - w_rate)
    ctrl[world, road_actuator] = float(table[j, 2] + tyre_force / road_mass)


@wp.kernel
def advance(counters: wp.array(dtype=wp.int32), which: int):
    """``counters[which] += 1`` (one thread): the next physics or control step."""
    counters[which] = counters[which] + 1
