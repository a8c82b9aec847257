"""Speed of ``--backend warp``: quarter-bus PID episodes per second through MuJoCo Warp against the C batched loop.

    python bench/bench_warp.py [--copies 1000 10000 100000] [--duration S] [--c-copies 256]

For each copy count, one chunk of that many quarter buses (Monte Carlo plants, as
bench/bench_batch.py's) runs the PID on the road step through ``sim.batch.warp_loop``
(every copy a world of one MuJoCo Warp model) on a GPU when Warp sees one
(``wp.get_device("cuda")``), else on Warp's CPU device. In the same run, the C batched
loop (``sim.batch.batched.run_batched_episodes``, chunks of 256 copies, this process,
one core) runs ``--c-copies`` five-second episodes. Both include the model's set-up,
the loop, the trace's transfer and the metrics; the Warp kernels' first-use compilation
is timed apart (a warm-up chunk of 2 copies first).

On a GPU the Warp chunk runs whole five-second episodes (``--duration`` 5). On the CPU
device a five-second episode of 100,000 worlds would take about two hours, so each chunk
runs episodes of ``--duration`` (default 0.02 s) and of twice that: the difference is the
cost per control step, the rest the fixed cost (set-up, metrics), and the five-second
episode's time is the fixed cost plus 5,000 steps. Both measured times are printed.
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))

FIVE_SECOND_STEPS = 5000  # 1 kHz control for 5 s: the episodes of bench_batch.py and issue 25's moonshot


def _plants(base, copies: int):
    rng = np.random.default_rng(1)
    return [dataclasses.replace(base, m1=base.m1 * (1 + rng.uniform(-0.2, 0.4)),
                                k1=base.k1 * (1 + rng.uniform(-0.2, 0.2)), c1=base.c1 * (1 + rng.uniform(-0.2, 0.2)))
            for _ in range(copies)]


def _c_rate(config, plants, chunk: int = 256) -> float:
    """Five-second episodes per second of the C batched loop over ``plants``, ``chunk`` copies at a time."""
    from sim.batch.batched import run_batched_episodes

    run_batched_episodes(config, plants[:2], "pid", "step", 0)  # numba's compiled loop loaded
    started = time.perf_counter()
    for lo in range(0, len(plants), chunk):
        run_batched_episodes(config, plants[lo:lo + chunk], "pid", "step", 0)
    return len(plants) / (time.perf_counter() - started)


def _warp_wall(config, plants, device) -> tuple[float, int]:
    """(wall time s, copies failed) of one Warp chunk of ``plants``."""
    from sim.batch import warp_loop

    started = time.perf_counter()
    results = warp_loop.run(config, plants, "pid", "step", 0, device)
    return time.perf_counter() - started, sum(r.status != "ok" for r in results)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--copies", type=int, nargs="+", default=[1000, 10_000, 100_000])
    parser.add_argument("--duration", type=float, help="episode length simulated, s (module text)")
    parser.add_argument("--c-copies", type=int, default=256, help="five-second episodes the C loop runs (default 256)")
    args = parser.parse_args(argv)
    if min(args.copies) < 1 or args.c_copies < 1 or (args.duration is not None and not args.duration > 0):
        parser.error("--copies and --c-copies must be >= 1, --duration > 0")
    from sim.batch.warp_backend import require_warp
    from sim.config import load_config
    from sim.errors import UserError

    try:
        wp, _ = require_warp()
    except UserError as error:
        print(f"bench_warp: {error}", file=sys.stderr)
        return 2
    device = wp.get_device("cuda") if wp.is_cuda_available() else wp.get_device("cpu")
    duration = args.duration if args.duration is not None else (5.0 if device.is_cuda else 0.02)
    five = load_config(None, ["simulation.duration_s=5.0"])
    period = five.simulation.control_period_s
    short, double = (load_config(None, [f"simulation.duration_s={d!r}"]) for d in (duration, 2 * duration))
    steps = round(duration / period)
    base = five.plant
    started = time.perf_counter()
    _warp_wall(short, _plants(base, 2), str(device))
    print(f"device {device} ({device.name}); the PID on the step, Monte Carlo plants; Warp chunks of {duration:g} s "
          f"= {steps} control steps" + ("" if steps == FIVE_SECOND_STEPS else f" and of {2 * duration:g} s"))
    print(f"warm-up chunk of 2 copies (Warp's kernels compiled, or loaded from its cache): "
          f"{time.perf_counter() - started:.1f} s")
    c_rate = _c_rate(five, _plants(base, args.c_copies))
    print(f"C batched loop, {args.c_copies} five-second episodes in chunks of 256, one core: {c_rate:.2f} episodes/s")
    print("| copies | Warp wall s (short) | Warp wall s (double) | Warp s per control step | "
          "Warp 5-s episodes/s | C 5-s episodes/s (one core) | Warp / C |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for copies in args.copies:
        plants = _plants(base, copies)
        wall, failed = _warp_wall(short, plants, str(device))
        if steps == FIVE_SECOND_STEPS:
            wall2, per_step, episode = float("nan"), wall / steps, wall
        else:
            wall2, failed2 = _warp_wall(double, plants, str(device))
            failed += failed2
            per_step = (wall2 - wall) / steps
            episode = wall - steps * per_step + FIVE_SECOND_STEPS * per_step
        rate = copies / episode
        print(f"| {copies:,} | {wall:.2f} | {wall2:.2f} | {per_step:.4f} | {rate:.2f} | {c_rate:.2f} | "
              f"{rate / c_rate:.3f} |" + (f" {failed} failed" if failed else ""), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
