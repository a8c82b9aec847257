"""Cost of the hinf and h2 controllers against lqr's and the bare RK4 ``mujoco.mj_step`` loop, same run.

    python bench/bench_robust.py [--repeats 5]

Prints, for the default config's 5-s quarter-bus episode (1 kHz control, ``sim.suite.fast_episode``):
  1. the bare mj_step loop of the same steps, ms;
  2. lqr, hinf and h2 (balanced preset) episodes, ms, each as a multiple of (1) and of lqr's episode
     (issue 23's target: hinf and h2 within 1.5 x the LQR episode);
  3. the one-off synthesis, s (outside the episode: done once per parameter set in a process).
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))

from timing import bare_quarter_bus_loop, best_of  # noqa: E402 - bench/ is the script's own folder


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python bench/bench_robust.py", description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")


    from controllers.robust_design import RobustParams, synthesise
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_episode

    config = load_config()
    steps, bare_loop = bare_quarter_bus_loop(config)

    for kind in ("hinf", "h2"):
        started = time.perf_counter()
        synthesise(kind, RobustParams(), kind)
        print(f"{kind} synthesis (balanced), once per process   {time.perf_counter() - started:8.2f} s")
    bare = best_of(bare_loop, args.repeats)
    print(f"bare mj_step loop, {steps} steps               {bare * 1e3:8.2f} ms")
    episodes = {}
    for name in ("lqr", "hinf", "h2"):
        run_fast_episode(config, name, "step", 0)  # the synthesis and the first call's imports, not timed
        episodes[name] = best_of(lambda: run_fast_episode(config, name, "step", 0), args.repeats)
        print(f"5-s {name:4} episode, sim.suite.fast_episode     {episodes[name] * 1e3:8.2f} ms  = "
              f"{episodes[name] / bare:5.2f}x the bare loop, {episodes[name] / episodes['lqr']:5.2f}x lqr's "
              "(target <= 1.5x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
