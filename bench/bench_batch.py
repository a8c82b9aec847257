"""Speed of sim.batch: a sweep of 10,000 five-second PID episodes on the road step (1 kHz control,
RK4 at 1 ms), and the ceiling it is measured against, both in this run.

    python bench/bench_batch.py [--runs 10000] [--workers N] [--chunk-size 256]

The ceiling is bare ``mj_step`` of the batched model (``--chunk-size`` copies, the model a worker
steps, with its sensors off as the loop steps it) per copy-step, times the 5,000 steps of an episode, on every worker at once: what the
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

import mujoco
import numpy as np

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
    from sim.batch.physics import batched_model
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


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10_000)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--chunk-size", type=int, default=256)
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    from sim.batch import __main__ as batch

    per_copy_step_us = _ceiling_us_per_copy_step(args.chunk_size)
    steps = 5000
    ceiling = args.workers * 1e6 / (per_copy_step_us * steps)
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
    rate = args.runs / wall
    print(f"bare mj_step of the {args.chunk_size}-copy model: {per_copy_step_us:.3f} us per copy-step (one core)")
    print(f"ceiling on {args.workers} workers: {ceiling:.1f} episodes/s")
    print(f"sweep of {args.runs} five-second PID step episodes: {wall:.1f} s = {rate:.1f} episodes/s "
          f"= {rate / ceiling:.2f} of the ceiling (target: <= 60 s for 10,000, >= 170 episodes/s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
