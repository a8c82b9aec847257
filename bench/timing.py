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


# Interleaved timing on a shared machine (issue 25's verdicts): a 1-2 % verdict from one wall time on a
# machine at load 5-10 is noise, so the ceiling and the thing measured against it run in turn (A B A B ...),
# each repetition timed in wall and in CPU time, and the verdict is the median ratio with its spread.


def _stat_cpu_s(pid: int) -> float:
    """utime + stime + cutime + cstime, s, of a live process (``/proc/<pid>/stat``): its own CPU time and
    that of the children it has reaped."""
    import os

    with open(f"/proc/{pid}/stat") as stat:
        fields = stat.read().rsplit(")", 1)[1].split()  # after the command name, which may hold spaces
    return sum(int(v) for v in fields[11:15]) / os.sysconf("SC_CLK_TCK")


def _live_descendants(pid: int) -> list[int]:
    import pathlib

    found = []
    for task in pathlib.Path(f"/proc/{pid}/task").glob("*"):
        try:
            children = (task / "children").read_text().split()
        except OSError:
            continue
        for child in map(int, children):
            found += [child, *_live_descendants(child)]
    return found


def tree_cpu_s() -> float:
    """CPU time, s, of this process (every thread), of its children that have ended, and of its live
    descendants with the children they have reaped: what a sweep's workers cost, forked from a fork server
    that outlives them (multiprocessing's forkserver reaps them, so they are in its cutime). Differences
    of two calls are the CPU time spent between them, wherever in the process tree. Linux only."""
    import os
    import resource

    total = time.process_time()
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    total += children.ru_utime + children.ru_stime
    for pid in _live_descendants(os.getpid()):
        try:
            total += _stat_cpu_s(pid)
        except OSError:  # ended since listed: its time is now in its parent's cutime (or ours)
            continue
    return total


def timed(function) -> tuple[float, float]:
    """(wall s, CPU s of this process, every thread: ``time.process_time``) of one call of ``function()``."""
    wall, cpu = time.perf_counter(), time.process_time()
    function()
    return time.perf_counter() - wall, time.process_time() - cpu


def interleaved(functions: dict, repeats: int) -> dict:
    """{name: array (repeats, 2) of (wall, CPU) s}: ``repeats`` rounds, each calling every function of
    ``functions`` once in the dict's order (A B A B ...), so that all of them see the same load."""
    import numpy as np

    times = {name: [] for name in functions}
    for _ in range(repeats):
        for name, function in functions.items():
            times[name].append(timed(function))
    return {name: np.array(values) for name, values in times.items()}


def spread(values) -> str:
    """'median [min-max]' of ``values`` (three decimals: a median of 0.8496 must not print as the target 0.85)."""
    import numpy as np

    values = np.asarray(values, dtype=float)
    return f"{np.median(values):.3f} [{values.min():.3f}-{values.max():.3f}]"


def ratio_verdict(ratios, target: float, what: str = "of the ceiling") -> str:
    """The verdict on per-repetition ratios (higher is better) against ``target``: met when their median is
    at least it, 'every repetition' or 'k of n under' said with it; 'not met' otherwise."""
    import numpy as np

    ratios = np.asarray(ratios, dtype=float)
    median, under = float(np.median(ratios)), int(np.sum(ratios < target))
    if median < target:
        return f"{spread(ratios)} {what}: target >= {target:.2f} NOT met ({under} of {len(ratios)} repetitions under)"
    detail = "in every repetition" if under == 0 else f"{under} of {len(ratios)} repetitions under"
    return f"{spread(ratios)} {what}: target >= {target:.2f} met ({detail})"


def load_average() -> float:
    import os

    return os.getloadavg()[0]
