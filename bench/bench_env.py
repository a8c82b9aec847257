"""Per-step cost of the environment next to a bare ``mujoco.mj_step`` of the same model, same run.

    python bench/bench_env.py [--steps N] [--repeats R]

Prints microseconds per control step (best of R repeats, each N steps) for:
  bare mj_step        mujoco.mj_step on the compiled model, nothing else
  physics step        sim.suite.physics.Physics.step: road drive + mj_step + sync
  environment step    dm_control Environment.step with the PID controller
  recorded episode    the same with the trace recorded
  lean episode        sim.suite.fast_episode with the trace and metrics (what sim.run runs; bit for bit
                      the recorded episode), per step of a whole 5-s episode, build included
and each one's ratio to the bare step.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import mujoco
import numpy as np


def best_of(repeats: int, steps: int, body) -> float:
    """Best wall time per step over ``repeats`` runs of ``body(steps)``, in microseconds."""
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        body(steps)
        times.append((time.perf_counter() - started) / steps * 1e6)
    return min(times)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")

    import controllers
    import sim
    from models import quarter_bus as qb
    from sim.config import load_config

    config = load_config()
    model = qb.compile_model(config.plant, config.simulation.timestep_s, config.simulation.integrator)
    data = mujoco.MjData(model)

    def bare(steps):
        for _ in range(steps):
            mujoco.mj_step(model, data)

    env = sim.load("step", {"config": config})
    physics = env.physics
    env.reset()

    def physics_step(steps):
        for _ in range(steps):
            physics.step()

    def environment(record):
        environment = sim.load("step", {"config": config, "record": record})
        controller = controllers.make("pid", config.simulation.control_period_s, config.controllers["pid"],
                                      config.actuator.force_limit_n)

        def run(steps):
            timestep = environment.reset()
            for _ in range(steps):
                if timestep.last():
                    timestep = environment.reset()
                timestep = environment.step(controller(timestep.observation))
        return run

    from sim.suite.fast_episode import run_fast_episode

    def lean(steps):
        episodes = max(1, steps // 5000)
        for _ in range(episodes):
            run_fast_episode(config, "pid", "step")

    figures = {
        "bare mj_step": best_of(args.repeats, args.steps, bare),
        "physics step": best_of(args.repeats, args.steps, physics_step),
        "environment step": best_of(args.repeats, args.steps, environment(False)),
        "recorded episode": best_of(args.repeats, args.steps, environment(True)),
        "lean episode": best_of(args.repeats, max(5000, args.steps // 5000 * 5000), lean),
    }
    base = figures["bare mj_step"]
    print(f"{'what':<18} {'us/step':>9} {'x bare':>8}   (RK4, dt {config.simulation.timestep_s:g} s, "
          f"best of {args.repeats} x {args.steps} steps)")
    for name, micros in figures.items():
        print(f"{name:<18} {micros:9.2f} {micros / base:8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
