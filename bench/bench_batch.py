"""Speed of sim.batch: a sweep of 10,000 five-second PID episodes on the road step (1 kHz control,
RK4 at 1 ms), and the ceiling it is measured against, both in this run.

    python bench/bench_batch.py [--runs 10000] [--workers N] [--chunk-size 256]
    python bench/bench_batch.py --loop 5 [--chunk-size 256] [--controller pid] [--python-loop]

``--loop K`` times the batched loop alone instead, on one core, in this process: K times in turn
bare ``mj_step`` of the chunk's model for an episode's 5,000 steps, then one chunk of the same
episodes through ``sim.batch.batched.run_batched_episodes`` (env, controller, loop, metrics,
results; with ``--python-loop`` the Python loop a controller without a compiled law gets, not the
compiled one), so that both see the same load; it prints each pair's ratio and the median, in wall
time and in this process's CPU time (``time.process_time``: on a shared, loaded machine the
wall time of either half also holds other processes' time slices, the CPU time does not).

The ceiling is bare ``mj_step`` of the batched model (``--chunk-size`` copies, the model a worker
steps, with its sensors off as the loop steps it) per copy-step, times the 5,000 steps of an episode,
timed on every worker at once (``--workers`` processes, as the sweep runs), before and after the sweep
(the machine may be shared: the mean of the two is the one the sweep is compared with): what the
machine gives if nothing but the physics ran. The sweep time is the wall time of
``python -m sim.batch`` in this process (sweep expansion, worker start-up, chunk files, table
and summary included; plots left out).
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import tempfile
import time

# One BLAS thread: the controllers' designs solve 4-20-wide matrices (full_lqr's Riccati equation, once per
# copy on the quarter bus); a threaded solve on a busy machine costs 16 ms instead of 0.9 (as sim.design).
# Set before numpy is first imported.
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))

_SWEEP = """
duration_s: 5.0
controllers: [pid]
roads: {{step: {{}}}}
plants:
  - name: monte carlo
    draws: {runs}
    seed: 1
    m1: {{uniform: [-0.2, 0.4]}}
    k1: {{uniform: [-0.2, 0.2]}}
    c1: {{uniform: [-0.2, 0.2]}}
"""


def _ceiling_us_per_copy_step(copies: int, steps: int = 2000) -> float:
    from sim.batch.copies import batched_model
    from sim.config import load_config

    plant = load_config().plant
    model = batched_model([plant] * copies, 0.001)
    # As the batched loop steps it: sensors off (it reads states, and the accelerations it
    # needs it computes), so the ceiling is the same mj_step, not a slower one.
    model.opt.disableflags = int(model.opt.disableflags) | int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    data = mujoco.MjData(model)
    best = np.inf
    for _ in range(3):
        started = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(model, data)
        best = min(best, (time.perf_counter() - started) / steps / copies)
    return best * 1e6


def _ceiling_episodes_s(copies: int, workers: int, steps: int = 5000) -> tuple[float, float]:
    """Bare mj_step of the ``copies``-copy model timed on ``workers`` processes at once (as the sweep
    runs them): (episodes/s of all workers together, the mean us per copy-step)."""
    import multiprocessing

    if workers == 1:
        each = [_ceiling_us_per_copy_step(copies)]
    else:
        with multiprocessing.get_context("spawn").Pool(workers) as pool:
            each = pool.map(_ceiling_us_per_copy_step, [copies] * workers)
    return sum(1e6 / (us * steps) for us in each), float(np.mean(each))


def _loop_ratios(pairs: int, copies: int, controller: str, compiled: bool = True) -> int:
    import dataclasses

    from sim.batch.batched import run_batched_episodes
    from sim.batch.copies import batched_model
    from sim.config import load_config

    config = load_config()
    rng = np.random.default_rng(1)
    base = config.plant
    plants = [dataclasses.replace(base, m1=base.m1 * (1 + rng.uniform(-0.2, 0.4)),
                                  k1=base.k1 * (1 + rng.uniform(-0.2, 0.2)),
                                  c1=base.c1 * (1 + rng.uniform(-0.2, 0.2))) for _ in range(copies)]
    steps = round(config.simulation.duration_s / config.simulation.control_period_s)
    run_batched_episodes(config, plants[:2], controller, "step", 0)  # imports, numba, road tables
    ratios = []
    for _ in range(pairs):
        model = batched_model(plants, config.simulation.timestep_s)
        model.opt.disableflags = int(model.opt.disableflags) | int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        data = mujoco.MjData(model)
        started, cpu = time.perf_counter(), time.process_time()
        for _ in range(steps):
            mujoco.mj_step(model, data)
        bare, bare_cpu = time.perf_counter() - started, time.process_time() - cpu
        started, cpu = time.perf_counter(), time.process_time()
        run_batched_episodes(config, plants, controller, "step", 0, compiled=compiled)
        loop, loop_cpu = time.perf_counter() - started, time.process_time() - cpu
        ratios.append((bare / loop, bare_cpu / loop_cpu))
        per = 1e6 / (steps * copies)
        print(f"bare mj_step {bare * per:.3f} us per copy-step (CPU {bare_cpu * per:.3f}), batched {controller} chunk "
              f"{loop * per:.3f} (CPU {loop_cpu * per:.3f}): {bare / loop:.2f} of the ceiling "
              f"(CPU time: {bare_cpu / loop_cpu:.2f})")
    wall, cpu = np.median(ratios, axis=0)
    print(f"median of {pairs}: {wall:.2f} of the ceiling in wall time, {cpu:.2f} in CPU time "
          f"({copies} copies, {controller}, {'compiled' if compiled else 'Python'} loop, one core)")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10_000)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--chunk-size", type=int, default=256)
    parser.add_argument("--loop", type=int, metavar="K", help="time the batched loop alone, K pairs (module text)")
    parser.add_argument("--controller", default="pid", help="with --loop: the controller (default pid)")
    parser.add_argument("--python-loop", action="store_true",
                        help="with --loop: time the Python loop even where the controller's law is compiled")
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    if args.loop is not None:
        if args.loop < 1 or args.chunk_size < 1:
            parser.error("--loop and --chunk-size must be >= 1")
        return _loop_ratios(args.loop, args.chunk_size, args.controller, not args.python_loop)
    from sim.batch import __main__ as batch

    ceiling_before, us_before = _ceiling_episodes_s(args.chunk_size, args.workers)
    with tempfile.TemporaryDirectory() as folder:
        sweep = pathlib.Path(folder) / "bench.yaml"
        sweep.write_text(_SWEEP.format(runs=args.runs))
        started = time.perf_counter()
        code = batch.main([str(sweep), "--out", str(pathlib.Path(folder) / "out"), "--workers", str(args.workers),
                           "--chunk-size", str(args.chunk_size), "--no-plots", "--quiet"])
        wall = time.perf_counter() - started
    if code != 0:
        print(f"sim.batch exited with {code}", file=sys.stderr)
        return code
    ceiling_after, us_after = _ceiling_episodes_s(args.chunk_size, args.workers)
    ceiling = 0.5 * (ceiling_before + ceiling_after)
    rate = args.runs / wall
    print(f"bare mj_step of the {args.chunk_size}-copy model on {args.workers} workers at once: {us_before:.3f} us "
          f"per copy-step before the sweep, {us_after:.3f} after")
    print(f"ceiling on {args.workers} workers: {ceiling_before:.1f} episodes/s before, {ceiling_after:.1f} after, "
          f"mean {ceiling:.1f}")
    print(f"sweep of {args.runs} five-second PID step episodes: {wall:.1f} s = {rate:.1f} episodes/s "
          f"= {rate / ceiling:.2f} of the mean ceiling (target: <= 60 s for 10,000, >= 170 episodes/s; "
          f">= 0.8 of the ceiling)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
