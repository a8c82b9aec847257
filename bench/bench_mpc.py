"""Cost of the mpc controller against lqr's episode and the bare RK4 ``mujoco.mj_step`` loop, same run.

    python bench/bench_mpc.py [--repeats 3] [--horizon 50] [--set KEY=VALUE ...]

Prints, for the default config's 5-s quarter-bus episode on the bump (1 kHz control, ``sim.suite.fast_episode``):
  1. the bare mj_step loop of the same steps, ms;
  2. lqr's episode and mpc's (horizon 50, and the config's 20), ms, each as a multiple of (1)
     (issue 23's target: the 50-step mpc episode at most 20 x the bare loop);
  3. the mpc's time per control call, us (the state estimate, the QP's vectors, the solve: the active-set
     solver's by default, OSQP's update and solve with ``--set controllers.mpc.solver=osqp``): median, mean,
     99th percentile and largest (on a shared machine the tail is the scheduler's: a call preempted for a
     time slice of a few ms), and the most iterations a solve took (constraints added or dropped; OSQP: ADMM);
  4. the one-off build (the condensed matrices, OSQP's setup when it is the solver, the rest check), ms.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))

from timing import bare_quarter_bus_loop, best_of  # noqa: E402 - bench/ is the script's own folder


class _Timed:
    """The mpc with each call timed (what sim.suite.fast_episode calls)."""

    def __init__(self, inner):
        self.inner, self.name, self.calls = inner, "mpc", []

    def reset(self):
        self.inner.reset()
        self.calls = []

    def __call__(self, observation):
        started = time.perf_counter()
        force = self.inner(observation)
        self.calls.append(time.perf_counter() - started)
        return force


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python bench/bench_mpc.py", description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--horizon", type=int, default=50)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")

    import numpy as np

    from sim.config import load_config
    from sim.suite.episode import build_controller
    from sim.suite.fast_episode import run_fast_episode

    config = load_config(None, args.set)
    steps, bare_loop = bare_quarter_bus_loop(config)

    bare = best_of(bare_loop, args.repeats)
    print(f"bare mj_step loop, {steps} steps                      {bare * 1e3:8.2f} ms")
    lqr = build_controller(config, "lqr")
    run_fast_episode(config, lqr, "bump", 0)
    episode = best_of(lambda: run_fast_episode(config, lqr, "bump", 0), args.repeats)
    print(f"5-s lqr episode, bump                               {episode * 1e3:8.2f} ms  = {episode / bare:5.2f}x the bare loop")
    default_horizon = load_config().controllers["mpc"]["horizon"]
    for horizon in dict.fromkeys([args.horizon, default_horizon]):
        horizon_config = load_config(None, [*args.set, f"controllers.mpc.horizon={horizon}"])
        started = time.perf_counter()
        mpc = build_controller(horizon_config, "mpc")
        build = time.perf_counter() - started
        run_fast_episode(horizon_config, mpc, "bump", 0)
        episode = best_of(lambda: run_fast_episode(horizon_config, mpc, "bump", 0), args.repeats)
        failures = mpc.episode_metrics()["mpc_failed_solves"]
        timed = _Timed(mpc)  # a run of its own: the timer's calls are not in the episode's time
        run_fast_episode(horizon_config, timed, "bump", 0)
        calls = np.array(timed.calls) * 1e6
        target = " (target <= 20x)" if horizon == 50 else ""
        print(f"5-s mpc episode, bump, horizon {horizon:3d}                {episode * 1e3:8.2f} ms  = "
              f"{episode / bare:5.2f}x the bare loop{target}")
        print(f"    per call: median {np.median(calls):6.1f} us, mean {calls.mean():6.1f} us, "
              f"99 % {np.percentile(calls, 99):6.1f} us, "
              f"max {calls.max():7.1f} us; most iterations {mpc.episode_metrics()['mpc_max_iterations']}; failed solves "
              f"{failures}; build {build * 1e3:.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
