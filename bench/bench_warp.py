"""Speed of ``--backend warp``: quarter-bus PID episodes per second through MuJoCo Warp against the C batched loop.

    python bench/bench_warp.py [--copies 1000 10000 100000] [--duration S] [--c-copies 256]
    python bench/bench_warp.py --vehicle half_bus|full_bus [--copies 100 1000] [--c-copies 28]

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

``--vehicle half_bus`` or ``full_bus``: the bus's PID on the step (a corner law each),
Monte Carlo buses (bench/bench_batch_bus.py's: mass, centre of mass, every k1), through
``sim.batch.warp_body_loop`` against the C bus loop (``BatchedEpisodes``, chunks of 256);
its default copies 100 and 1,000, the C loop's 28. The Warp chunk's time includes each copy's
environment (as the C loop's does), which at 1,000 copies costs more than a short episode's loop
and varies from run to run; so the cost per control step is the difference of the two loops' own
times (``BusEpisodeResult.wall_time_s``, the set-up left out), and the five-second episode the
short chunk's whole time plus the 4,980 further steps.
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


class _Bus:
    """The bus's counterparts of ``_plants``, ``_c_rate`` and ``_warp_wall`` (module text): a "plant" is a
    copy's config, ``config`` the design and timing."""

    def __init__(self, vehicle: str):
        self.vehicle, self.road = vehicle, "step"  # the CPU device's short episodes end before a bump starts

    def plants(self, base, copies: int):
        from bench_batch_bus import _plants as bus_plants  # bench/, the script's own folder

        return bus_plants(self.config, copies, self.vehicle)

    def run(self, config, configs):
        from sim.batch.batched import BatchedEpisodes

        timed = [c.replace(simulation=config.simulation) for c in configs]
        n = len(timed)
        return BatchedEpisodes(timed, config, "pid", [self.road] * n, [0] * n, self.vehicle).run_batched()

    def c_rate(self, config, configs, chunk: int = 256) -> float:
        self.run(config, configs[:2])  # numba's compiled loop loaded
        started = time.perf_counter()
        for lo in range(0, len(configs), chunk):
            self.run(config, configs[lo:lo + chunk])
        return len(configs) / (time.perf_counter() - started)

    def warp_wall(self, config, configs, device) -> tuple[float, int]:
        from sim.batch import warp_body_loop

        timed = [c.replace(simulation=config.simulation) for c in configs]
        n = len(timed)
        started = time.perf_counter()
        results = warp_body_loop.run(timed, config, "pid", [self.road] * n, [0] * n, self.vehicle, device)
        self.loop = sum(r.wall_time_s for r in results)  # the loop and the metrics, without the set-up
        return time.perf_counter() - started, sum(r.status != "ok" for r in results)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--copies", type=int, nargs="+", help="default 1000 10000 100000; a bus 100 1000")
    parser.add_argument("--duration", type=float, help="episode length simulated, s (module text)")
    parser.add_argument("--c-copies", type=int, help="five-second episodes the C loop runs (default 256; a bus 28)")
    parser.add_argument("--vehicle", default="quarter_bus", choices=("quarter_bus", "half_bus", "full_bus"))
    args = parser.parse_args(argv)
    bus = args.vehicle != "quarter_bus"
    args.copies = args.copies or ([100, 1000] if bus else [1000, 10_000, 100_000])
    args.c_copies = args.c_copies or (28 if bus else 256)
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
    vehicle = [f"run.vehicle={args.vehicle}"]
    five = load_config(None, [*vehicle, "simulation.duration_s=5.0"])
    period = five.simulation.control_period_s
    short, double = (load_config(None, [*vehicle, f"simulation.duration_s={d!r}"]) for d in (duration, 2 * duration))
    steps = round(duration / period)
    base = five.plant
    plants, c_rate_of, warp_wall, what = _plants, _c_rate, _warp_wall, "the PID on the step, Monte Carlo plants"
    if bus:
        runner = _Bus(args.vehicle)
        runner.config = five
        plants, c_rate_of, warp_wall = runner.plants, runner.c_rate, runner.warp_wall
        what = f"the {args.vehicle}'s PID on the {runner.road}, Monte Carlo buses"
    started = time.perf_counter()
    warp_wall(short, plants(base, 2), str(device))
    print(f"device {device} ({device.name}); {what}; Warp chunks of {duration:g} s "
          f"= {steps} control steps" + ("" if steps == FIVE_SECOND_STEPS else f" and of {2 * duration:g} s"))
    print(f"warm-up chunk of 2 copies (Warp's kernels compiled, or loaded from its cache): "
          f"{time.perf_counter() - started:.1f} s")
    c_rate = c_rate_of(five, plants(base, args.c_copies))
    print(f"C batched loop, {args.c_copies} five-second episodes in chunks of 256, one core: {c_rate:.2f} episodes/s")
    print("| copies | Warp wall s (short) | Warp wall s (double) | Warp s per control step | "
          "Warp 5-s episodes/s | C 5-s episodes/s (one core) | Warp / C |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for copies in args.copies:
        chunk = plants(base, copies)
        wall, failed = warp_wall(short, chunk, str(device))
        loop = runner.loop if bus else wall  # the bus: the per-step cost from the loops' own times (module text)
        if steps == FIVE_SECOND_STEPS:
            wall2, per_step, episode = float("nan"), loop / steps, wall
        else:
            wall2, failed2 = warp_wall(double, chunk, str(device))
            failed += failed2
            per_step = ((runner.loop if bus else wall2) - loop) / steps
            episode = wall - steps * per_step + FIVE_SECOND_STEPS * per_step
        rate = copies / episode
        print(f"| {copies:,} | {wall:.2f} | {wall2:.2f} | {per_step:.4f} | {rate:.2f} | {c_rate:.2f} | "
              f"{rate / c_rate:.3f} |" + (f" {failed} failed" if failed else ""), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
