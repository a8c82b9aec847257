"""Speed of the nn controller in sim.batch: a batched chunk of nn episodes against the same episodes
one at a time, and against bare ``mj_step`` of the same batched model, all in this run, on one core.

    python bench/bench_batch_nn.py [--copies 256] [--single 8] [--duration 5.0]

Each figure is for five-second (``--duration``) nn episodes on the road step (1 kHz control, RK4
at 1 ms) of Monte Carlo plants (m1, k1, c1 from the ranges bench/bench_batch.py draws them from):
  1. bare ``mj_step`` of the ``--copies``-copy model, sensors off as the loop steps it, us per
     copy-step: the ceiling; timed before and after the rest, the faster kept (the machine is shared);
  2. the batched chunk (``sim.batch.batched.run_batched_episodes``: one compiled nn call per control
     step for all copies), us per copy-step and episodes/s, metrics included;
  3. ``--single`` of the same episodes one at a time (``sim.suite.fast_episode``, the path nn
     sweeps took before the nn was vectorised), episodes/s.
Wall times, then this process's CPU time (``time.process_time``), which a shared machine's other
processes do not inflate.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import pathlib
import sys
import time

import mujoco
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))


def _plants(base, count: int, seed: int = 1):
    rng = np.random.default_rng(seed)
    return [dataclasses.replace(base, m1=base.m1 * (1 + rng.uniform(-0.2, 0.4)),
                                k1=base.k1 * (1 + rng.uniform(-0.2, 0.2)),
                                c1=base.c1 * (1 + rng.uniform(-0.2, 0.2))) for _ in range(count)]


def _bare_us_per_copy_step(plants, steps: int) -> float:
    from sim.batch.copies import batched_model

    model = batched_model(plants, 0.001)
    model.opt.disableflags = int(model.opt.disableflags) | int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    data = mujoco.MjData(model)
    best = np.inf
    for _ in range(3):
        started = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(model, data)
        best = min(best, (time.perf_counter() - started) / steps / len(plants))
    return best * 1e6


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python bench/bench_batch_nn.py", description=__doc__.splitlines()[0])
    parser.add_argument("--copies", type=int, default=256)
    parser.add_argument("--single", type=int, default=8)
    parser.add_argument("--duration", type=float, default=5.0)
    args = parser.parse_args(argv)
    if args.copies < 1 or args.single < 1 or not args.duration > 0:
        parser.error("--copies and --single must be >= 1, --duration > 0")
    os.environ.setdefault("MUJOCO_GL", "egl")
    from sim.batch.batched import run_batched_episodes
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_episode

    config = load_config()
    config = config.replace(simulation=dataclasses.replace(config.simulation, duration_s=args.duration))
    steps = round(args.duration / config.simulation.control_period_s)
    plants = _plants(config.plant, args.copies)
    run_batched_episodes(config, plants[:2], "nn", "step", 0)  # numba compiled (or loaded), models built
    run_fast_episode(config.replace(plant=plants[0]), "nn", "step", 0)

    bare = _bare_us_per_copy_step(plants, min(steps, 2000))
    started, cpu = time.perf_counter(), time.process_time()
    results = run_batched_episodes(config, plants, "nn", "step", 0)
    batched_s, batched_cpu = time.perf_counter() - started, time.process_time() - cpu
    started, cpu = time.perf_counter(), time.process_time()
    for plant in plants[: args.single]:
        run_fast_episode(config.replace(plant=plant), "nn", "step", 0)
    single_s, single_cpu = time.perf_counter() - started, time.process_time() - cpu
    bare = min(bare, _bare_us_per_copy_step(plants, min(steps, 2000)))
    failed = sum(not r.ok for r in results)

    batched_us = batched_s / (steps * args.copies) * 1e6
    batched_rate, single_rate = args.copies / batched_s, args.single / single_s
    ceiling = 1e6 / (bare * steps)
    print(f"bare mj_step of the {args.copies}-copy model: {bare:.3f} us per copy-step (one core) "
          f"= ceiling {ceiling:.1f} episodes/s")
    print(f"batched nn, {args.copies} copies: {batched_s:.2f} s = {batched_us:.3f} us per copy-step = "
          f"{batched_rate:.1f} episodes/s = {batched_rate / ceiling:.2f} of the ceiling ({failed} not ok)")
    print(f"nn one at a time, {args.single} episodes: {single_s:.2f} s = {single_rate:.2f} episodes/s; "
          f"batched is {batched_rate / single_rate:.1f}x")
    print(f"CPU time of this process: batched {batched_cpu / (steps * args.copies) * 1e6:.3f} us per copy-step, "
          f"one at a time {single_cpu / args.single:.3f} s per episode; batched is "
          f"{(single_cpu / args.single) / (batched_cpu / args.copies):.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
