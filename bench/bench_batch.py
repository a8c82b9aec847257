"""Speed of sim.batch: a sweep of 10,000 five-second PID episodes on the road step (1 kHz control,
RK4 at 1 ms), and the ceiling it is measured against, both in this run.

    python bench/bench_batch.py [--runs 10000] [--workers N] [--chunk-size 256] [--repeat 2]
    python bench/bench_batch.py --loop K [--chunk-size 256] [--controller pid[,lqr,...]] [--python-loop]

The machine is shared (load 5-10 on 2 cores): one wall time says little, so every figure is
timed repeatedly in turn with its ceiling, in wall time and in CPU time, and the verdict (issue
25's: at least 0.85 of the ceiling) is the median ratio with its spread ([min-max]) and how many
repetitions fell under it.

``--loop K`` times the batched loop alone instead, on one core, in this process: K rounds of bare
``mj_step`` of the chunk's model for an episode's 5,000 steps (the ceiling), then one chunk of the
same episodes through ``sim.batch.batched.run_batched_episodes`` of the first controller (env,
controller, loop, metrics, results; with ``--python-loop`` the Python loop a controller without a
compiled law gets, not the compiled one), the ceiling again, the next controller's chunk, ...,
the ceiling; each chunk is compared with the mean of the two ceilings beside it. CPU time is
``time.process_time`` (this process, every thread): on a shared machine the wall time of either
half also holds other processes' time slices; the CPU time holds less of them (not none: the
cores' caches and the host's other threads are shared too, measured here as a spread of up to
15 % between repetitions of the same work).

The sweep (without ``--loop``): ``--repeat`` times ``python -m sim.batch`` in this process (sweep
expansion, worker start-up, chunk files, table and summary included; plots left out), each
between two timings of the ceiling: bare ``mj_step`` of the batched model (``--chunk-size``
copies, the model a worker steps, with its sensors off as the loop steps it) per copy-step, timed
on every worker at once (``--workers`` processes, as the sweep runs), the best of three 2,000-step
runs each: what the machine gives if nothing but the physics ran. A sweep's wall ratio is its
episodes/s over the ceiling's (the mean of the two beside it); its CPU ratio is the CPU time bare
``mj_step`` takes for its steps (runs x 5,000 x the ceiling's CPU us per copy-step) over the CPU
time of the whole process tree during the sweep (``timing.tree_cpu_s``: this process, the fork
server and the workers it forks).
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
from timing import load_average, ratio_verdict, spread, timed, tree_cpu_s  # noqa: E402 - bench/ is on the path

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


def _ceiling_us_per_copy_step(copies: int, steps: int = 2000) -> tuple[float, float]:
    """(wall, CPU) us per copy-step of bare ``mj_step`` of the ``copies``-copy model, each the best of three."""
    from sim.batch.copies import batched_model
    from sim.config import load_config

    plant = load_config().plant
    model = batched_model([plant] * copies, 0.001)
    # As the batched loop steps it: sensors off (it reads states, and the accelerations it
    # needs it computes), so the ceiling is the same mj_step, not a slower one.
    model.opt.disableflags = int(model.opt.disableflags) | int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    data = mujoco.MjData(model)
    best = np.full(2, np.inf)
    for _ in range(3):
        started, cpu = time.perf_counter(), time.process_time()
        for _ in range(steps):
            mujoco.mj_step(model, data)
        best = np.minimum(best, [time.perf_counter() - started, time.process_time() - cpu])
    return tuple(best / steps / copies * 1e6)


def _ceiling(copies: int, workers: int, steps: int = 5000) -> tuple[float, float, float]:
    """Bare mj_step of the ``copies``-copy model timed on ``workers`` processes at once (as the sweep
    runs them): (episodes/s of all workers together, the mean us per copy-step in wall and in CPU time)."""
    import multiprocessing

    if workers == 1:
        each = [_ceiling_us_per_copy_step(copies)]
    else:
        with multiprocessing.get_context("spawn").Pool(workers) as pool:
            each = pool.map(_ceiling_us_per_copy_step, [copies] * workers)
    return (sum(1e6 / (us[0] * steps) for us in each), float(np.mean([us[0] for us in each])),
            float(np.mean([us[1] for us in each])))


def _loop_ratios(pairs: int, copies: int, controllers: list[str], compiled: bool = True) -> int:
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
    for controller in controllers:
        run_batched_episodes(config, plants[:2], controller, "step", 0, compiled=compiled)  # imports, numba, tables
    models = []

    def bare():
        model, data = models[-1]
        for _ in range(steps):
            mujoco.mj_step(model, data)

    def chunk(controller):
        return lambda: run_batched_episodes(config, plants, controller, "step", 0, compiled=compiled)

    load = [load_average()]
    ceiling, times = [], {c: [] for c in controllers}  # (wall, CPU) s
    for _ in range(pairs):  # a fresh model per round, built outside the clock
        model = batched_model(plants, config.simulation.timestep_s)
        model.opt.disableflags = int(model.opt.disableflags) | int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        models.append((model, mujoco.MjData(model)))
        ceiling.append(timed(bare))
        for controller in controllers:  # ceiling, chunk, ceiling, chunk, ..., ceiling
            times[controller].append(timed(chunk(controller)))
            ceiling.append(timed(bare))
    load.append(load_average())
    per = 1e6 / (steps * copies)
    ceiling = np.array(ceiling)
    print(f"{copies} copies x {steps} steps, {'compiled' if compiled else 'Python'} loop, one core, {pairs} rounds of "
          "ceiling, controller, ceiling, controller, ..., ceiling; each chunk against the mean of the two ceilings "
          f"beside it; load average {load[0]:.1f} at the start, {load[1]:.1f} at the end; us per copy-step and "
          "ratios as median [min-max] over the rounds, wall then CPU time (time.process_time, this process)")
    print(f"  ceiling (bare mj_step): wall {spread(ceiling[:, 0] * per)} us, CPU {spread(ceiling[:, 1] * per)} us")
    beside = len(controllers) + 1  # ceilings a round
    for k, controller in enumerate(controllers):
        chunk_times = np.array(times[controller])
        around = np.array([0.5 * (ceiling[r * beside + k] + ceiling[r * beside + k + 1]) for r in range(pairs)])
        wall, cpu = around[:, 0] / chunk_times[:, 0], around[:, 1] / chunk_times[:, 1]
        print(f"  {controller}: wall {spread(chunk_times[:, 0] * per)} us, CPU {spread(chunk_times[:, 1] * per)} us; "
              f"wall {spread(wall)} of the ceiling; CPU {ratio_verdict(cpu, 0.85)}")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10_000)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--chunk-size", type=int, default=256)
    parser.add_argument("--loop", type=int, metavar="K", help="time the batched loop alone, K pairs (module text)")
    parser.add_argument("--repeat", type=int, default=2, help="sweeps, each between two ceilings (default 2)")
    parser.add_argument("--controller", default="pid",
                        help="with --loop: the controller, or several, comma-separated (default pid)")
    parser.add_argument("--python-loop", action="store_true",
                        help="with --loop: time the Python loop even where the controller's law is compiled")
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    if args.loop is not None:
        if args.loop < 1 or args.chunk_size < 1:
            parser.error("--loop and --chunk-size must be >= 1")
        return _loop_ratios(args.loop, args.chunk_size, args.controller.split(","), not args.python_loop)
    if args.repeat < 1 or args.runs < 1 or args.workers < 1 or args.chunk_size < 1:
        parser.error("--repeat, --runs, --workers and --chunk-size must be >= 1")
    from sim.batch import __main__ as batch

    steps = 5000
    load = [load_average()]
    ceilings = [_ceiling(args.chunk_size, args.workers, steps)]
    sweeps = []  # (wall s, CPU s of the whole process tree)
    for _ in range(args.repeat):  # ceiling, sweep, ceiling, sweep, ..., ceiling
        with tempfile.TemporaryDirectory() as folder:
            sweep = pathlib.Path(folder) / "bench.yaml"
            sweep.write_text(_SWEEP.format(runs=args.runs))
            started, cpu = time.perf_counter(), tree_cpu_s()
            code = batch.main([str(sweep), "--out", str(pathlib.Path(folder) / "out"), "--workers",
                               str(args.workers), "--chunk-size", str(args.chunk_size), "--no-plots", "--quiet"])
            sweeps.append((time.perf_counter() - started, tree_cpu_s() - cpu))
        if code != 0:
            print(f"sim.batch exited with {code}", file=sys.stderr)
            return code
        ceilings.append(_ceiling(args.chunk_size, args.workers, steps))
    load.append(load_average())
    ceilings = np.array(ceilings)  # episodes/s of all workers, wall us, CPU us per copy-step
    wall_ratios, cpu_ratios = [], []
    print(f"sweep of {args.runs} five-second PID step episodes on {args.workers} workers, {args.repeat} times, each "
          f"between two ceilings; load average {load[0]:.1f} at the start, {load[1]:.1f} at the end")
    for k, (wall, cpu) in enumerate(sweeps):
        ceiling, ceiling_cpu_us = ceilings[k:k + 2, 0].mean(), ceilings[k:k + 2, 2].mean()
        ideal_cpu = args.runs * steps * ceiling_cpu_us * 1e-6  # CPU s bare mj_step takes for the sweep's steps
        wall_ratios.append(args.runs / wall / ceiling)
        cpu_ratios.append(ideal_cpu / cpu)
        print(f"  sweep {k + 1}: {wall:.1f} s = {args.runs / wall:.1f} episodes/s = {wall_ratios[-1]:.2f} of the "
              f"ceiling ({ceiling:.1f} episodes/s, {ceilings[k:k + 2, 1].mean():.3f} us per copy-step on each "
              f"worker); CPU {cpu:.1f} s (the process tree) against {ideal_cpu:.1f} s of bare mj_step "
              f"({ceiling_cpu_us:.3f} us CPU per copy-step) = {cpu_ratios[-1]:.2f}")
    print(f"wall: {ratio_verdict(wall_ratios, 0.85)}")
    print(f"CPU:  {ratio_verdict(cpu_ratios, 0.85)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
