"""The Warp kernels of ``sim.batch.warp_backend``: the road drive and the control laws, one thread per world.

They are ``sim.batch.compiled_loop``'s road drive and laws (passive, PID, sky/ground dampers)
written for MuJoCo Warp's batched state (``qpos``, ``qvel``, ``ctrl`` of shape (worlds, n)),
so that a control step never leaves the device. The state is float32 (MuJoCo Warp's);
the laws compute in float64 from it, as the C loop does from its float64 state. One law
(``_law``) and one road drive (``drive_road``, N stations) serve the quarter bus (``control``,
``sim.batch.warp_loop``) and the half and full bus (``corner_control`` and ``record_state``,
a law per corner, ``sim.batch.warp_body_loop``).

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


@wp.func
def _law(code: int, gains: wp.array(dtype=wp.float64), controller_limit: wp.float64, held: wp.float64,
         deflection: wp.float64, deflection_rate: wp.float64, body_velocity: wp.float64,
         wheel_velocity: wp.float64) -> wp.vec2d:
    """``compiled_loop.law`` of one station (one copy, or one corner of a bus): (F, the law's memory now)."""
    f = wp.float64(0.0)
    memory = held
    if code == PID:
        out = _pid(gains[0], gains[1], gains[2], gains[3], gains[4], controller_limit, held, deflection,
                   deflection_rate)
        memory = out[1]
        f = _clip(out[0], controller_limit)
    elif code == DAMPERS:
        f = _clip(-gains[0] * body_velocity + gains[1] * wheel_velocity, controller_limit)
    return wp.vec2d(f, memory)


@wp.kernel
def control(code: int, gains: wp.array(dtype=wp.float64), controller_limit: wp.float64,
            force_limit: wp.float64, diverged_force: wp.float64,
            qpos: wp.array2d(dtype=float), qvel: wp.array2d(dtype=float), ctrl: wp.array2d(dtype=float),
            body: int, wheel: int, force_actuator: int, memory: wp.array(dtype=wp.float64),
            running: wp.array(dtype=wp.int32), counters: wp.array(dtype=wp.int32),
            rows: wp.array3d(dtype=float)):
    """One control step of every quarter bus: the law, the divergence check and clip of
    ``loop_kernels.apply_and_record``, the force into ``ctrl`` and the trace's row
    ``counters[1]`` (F, Y1, Y1', Y2, Y2': ``rows[k, column, world]``)."""
    world = wp.tid()
    y1 = wp.float64(qpos[world, body])
    y2 = wp.float64(qpos[world, wheel])
    y1_dot = wp.float64(qvel[world, body])
    y2_dot = wp.float64(qvel[world, wheel])
    out = _law(code, gains, controller_limit, memory[world], y1 - y2, y1_dot - y2_dot, y1_dot, y2_dot)
    memory[world] = out[1]
    f = out[0]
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


@wp.func
def _body_point(values: wp.array2d(dtype=float), world: int, heave: int, pitch: int, roll: int, x: wp.float64,
                y: wp.float64) -> wp.float64:
    """``StationLayout.body_points`` of one corner: Z - x theta (+ y phi; ``roll`` -1 on the half bus)."""
    point = wp.float64(values[world, heave]) - x * wp.float64(values[world, pitch])
    if roll >= 0:
        point = point + y * wp.float64(values[world, roll])
    return point


@wp.kernel
def corner_control(code: int, gains: wp.array(dtype=wp.float64), controller_limit: wp.float64,
                   force_limit: wp.float64, diverged_force: wp.float64,
                   qpos: wp.array2d(dtype=float), qvel: wp.array2d(dtype=float), ctrl: wp.array2d(dtype=float),
                   heave: int, pitch: int, roll: int, lever: wp.array3d(dtype=wp.float64),
                   wheel: wp.array(dtype=wp.int32), force_actuator: wp.array(dtype=wp.int32),
                   memory: wp.array2d(dtype=wp.float64), forces: wp.array2d(dtype=wp.float64),
                   running: wp.array(dtype=wp.int32)):
    """One control step of every bus, a law per corner (``compiled_loop._body_episode``'s): each corner's
    observations from the state (``lever[world, corner]``: its x, y from the centre of mass), the law,
    the divergence check of the quarter bus's ``control`` (a copy stops as a whole), the clip to the
    actuator's limit, the forces into ``ctrl`` and ``forces`` (the trace's, ``record_state``)."""
    world = wp.tid()
    corners = wheel.shape[0]
    for corner in range(corners):
        x = lever[world, corner, 0]
        y = lever[world, corner, 1]
        y1 = _body_point(qpos, world, heave, pitch, roll, x, y)
        y1_dot = _body_point(qvel, world, heave, pitch, roll, x, y)
        y2 = wp.float64(qpos[world, wheel[corner]])
        y2_dot = wp.float64(qvel[world, wheel[corner]])
        out = _law(code, gains, controller_limit, memory[world, corner], y1 - y2, y1_dot - y2_dot, y1_dot, y2_dot)
        memory[world, corner] = out[1]
        forces[world, corner] = out[0]
        if not (wp.abs(out[0]) < diverged_force):
            running[world] = 0
    for corner in range(corners):
        f = forces[world, corner]
        if running[world] == 0:
            f = wp.float64(0.0)
        f = _clip(f, force_limit)
        forces[world, corner] = f
        ctrl[world, force_actuator[corner]] = float(f)


@wp.kernel
def record_state(qpos: wp.array2d(dtype=float), qvel: wp.array2d(dtype=float), qacc: wp.array2d(dtype=float),
                 forces: wp.array2d(dtype=wp.float64), counters: wp.array(dtype=wp.int32),
                 rows: wp.array3d(dtype=float)):
    """Row ``counters[1]`` of every bus's trace sources (``StationLayout.trace_arrays``, then the forces):
    ``rows[k, world]`` = qpos, qvel, qacc, the corners' forces."""
    world = wp.tid()
    k = counters[1]
    nq = qpos.shape[1]
    for i in range(nq):
        rows[k, world, i] = qpos[world, i]
        rows[k, world, nq + i] = qvel[world, i]
        rows[k, world, 2 * nq + i] = qacc[world, i]
    for corner in range(forces.shape[1]):
        rows[k, world, 3 * nq + corner] = float(forces[world, corner])


@wp.kernel
def drive_road(table: wp.array3d(dtype=wp.float64), counters: wp.array(dtype=wp.int32),
               qpos: wp.array2d(dtype=float), qvel: wp.array2d(dtype=float), ctrl: wp.array2d(dtype=float),
               road: wp.array(dtype=wp.int32), wheel: wp.array(dtype=wp.int32),
               road_actuator: wp.array(dtype=wp.int32), group: wp.array(dtype=wp.int32),
               tyre: wp.array3d(dtype=wp.float64), road_mass: wp.array(dtype=wp.float64)):
    """``sim.suite.physics.drive_road_plates`` for every world and station at physics step ``counters[0]``
    (launched over (worlds, stations)): the plate on W, W' and its drive (``table[j, lane]``: W, W',
    the drive's acceleration, as ``compiled_loop.road_table``; lane = the world's road ``group`` x
    stations + the station); ``tyre[world, station]``: the tyre's spring length, stiffness, damping.
    The quarter bus is one station, one road."""
    world, station = wp.tid()
    j = counters[0]
    lane = group[world] * road.shape[0] + station
    w = table[j, lane, 0]
    w_rate = table[j, lane, 1]
    plate = road[station]
    wheel_dof = wheel[station]
    qpos[world, plate] = float(w)
    qvel[world, plate] = float(w_rate)
    stretch = (wp.float64(qpos[world, wheel_dof]) - w) - tyre[world, station, 0]
    tyre_force = -tyre[world, station, 1] * stretch - tyre[world, station, 2] * (
        wp.float64(qvel[world, wheel_dof]) - w_rate)
    ctrl[world, road_actuator[station]] = float(table[j, lane, 2] + tyre_force / road_mass[station])


@wp.kernel
def advance(counters: wp.array(dtype=wp.int32), which: int):
    """``counters[which] += 1`` (one thread): the next physics or control step."""
    counters[which] = counters[which] + 1
