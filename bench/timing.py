"""What the bench scripts share: the best time of repeated calls, and the bare ``mj_step`` loop they are
measured against (run as ``python bench/<script>.py``, this folder is on the path)."""

from __future__ import annotations

import time


def best_of(function, repeats: int) -> float:
    """The shortest wall time, s, of ``repeats`` calls of ``function()``: the least disturbed by the machine."""
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        function()
        times.append(time.perf_counter() - started)
    return min(times)


def bare_quarter_bus_loop(config):
    """(steps, loop): one episode's steps of ``config`` and a function that runs the bare ``mujoco.mj_step``
    loop of its quarter bus for them from rest, nothing else (the ceiling every figure is divided by)."""
    import mujoco

    from models.quarter_bus import compile_model

    steps = round(config.simulation.duration_s / config.simulation.control_period_s)
    model = compile_model(config.plant, config.simulation.timestep_s, config.simulation.integrator)
    data = mujoco.MjData(model)

    def loop():
        mujoco.mj_resetData(model, data)
        for _ in range(steps):
            mujoco.mj_step(model, data)

    return steps, loop
