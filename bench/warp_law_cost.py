"""The cost of the control law per control step on Warp's default device: the Warp kernel against numpy.

    python bench/warp_law_cost.py

For 1,000, 10,000 and 100,000 worlds (Monte Carlo plants, bench_warp.py's): the PID as
``sim.batch.warp_kernels.control`` (law, clip, trace row), as the same arithmetic in numpy on the
fetched state (``wp.array.numpy()``: views on the CPU device, copies on a GPU) with the force
written back, and one ``mujoco_warp.step`` of the same worlds, for scale (docs/warp.md).
"""
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import time

import numpy as np

from bench_warp import _plants

REPEATS = 200


def _numpy_pid(data, buses, gains, limit, force_limit, integral, record):
    """The PID of ``warp_kernels.control`` in numpy on the fetched state; returns the I term now."""
    qpos, qvel, ctrl = data.qpos.numpy(), data.qvel.numpy(), data.ctrl.numpy()
    y1, y2 = qpos[:, buses.body].astype(float), qpos[:, buses.wheel].astype(float)
    v1, v2 = qvel[:, buses.body].astype(float), qvel[:, buses.wheel].astype(float)
    kp, ki, kd, period, setpoint = gains
    error = setpoint - (y1 - y2)
    proportional, derivative = kp * error, kd * -(v1 - v2)
    integral_now = np.clip(integral + ki * error * period, -limit, limit)
    unclamped = proportional + integral_now + derivative
    integral_now = np.where((np.abs(unclamped) > limit) & (np.sign(error) == np.sign(unclamped)), integral,
                            integral_now)
    force = np.clip(np.clip(proportional + integral_now + derivative, -limit, limit), -force_limit, force_limit)
    ctrl[:, buses.force_actuator] = force
    record[:] = (force, y1, v1, y2, v2)
    return integral_now


def main() -> int:
    from sim.batch import warp_kernels
    from sim.batch.warp_backend import WarpBuses, law_and_limit, require_warp
    from sim.config import load_config
    from sim.suite.episode import build_controller

    wp, mjw = require_warp()
    config = load_config()
    force_limit = float(config.actuator.force_limit_n)
    code, gains, limit = law_and_limit(build_controller(config, "pid"))
    print(f"device {wp.get_device()}: the PID per control step, ms")
    for n in (1000, 10_000, 100_000):
        buses = WarpBuses(_plants(config.plant, n), config.simulation.timestep_s, config.simulation.integrator)
        buses.reset()
        data = buses.data
        inputs = [code, wp.array(gains, dtype=wp.float64), limit, force_limit, 1e9, data.qpos, data.qvel, data.ctrl,
                  buses.body, buses.wheel, buses.force_actuator, wp.zeros(n, dtype=wp.float64),
                  wp.ones(n, dtype=wp.int32), wp.zeros(2, dtype=wp.int32), wp.zeros((1, 5, n), dtype=float)]
        wp.launch(warp_kernels.control, dim=n, inputs=inputs)
        wp.synchronize()
        started = time.perf_counter()
        for _ in range(REPEATS):
            wp.launch(warp_kernels.control, dim=n, inputs=inputs)
        wp.synchronize()
        kernel = (time.perf_counter() - started) / REPEATS
        integral, record = np.zeros(n), np.zeros((5, n))
        started = time.perf_counter()
        for _ in range(REPEATS):
            integral = _numpy_pid(data, buses, gains, limit, force_limit, integral, record)
        in_numpy = (time.perf_counter() - started) / REPEATS
        started = time.perf_counter()
        for _ in range(20):
            mjw.step(buses.model, data)
        wp.synchronize()
        step = (time.perf_counter() - started) / 20
        print(f"{n:,} worlds: Warp kernel {kernel * 1e3:.3f}, numpy on the fetched state {in_numpy * 1e3:.3f}, "
              f"one mujoco_warp.step {step * 1e3:.1f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
