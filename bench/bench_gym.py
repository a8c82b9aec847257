"""Speed of the Gymnasium environments: environment steps per second of the batched vector env
(sim.envs.vector, N buses in one MjModel) against Gymnasium's SyncVectorEnv of N single
environments and against the bare mj_step of the same batched model, all in this run.

    python bench/bench_gym.py [--env quarter_bus/Random-v0] [--sizes 1 16 256] [--seconds 3]

One environment step is one policy period (rl.control_period_s, 10 ms: 10 physics steps of 1 ms,
RK4) of one bus. The ceiling is N / (10 x the time of one bare mj_step of the batched model of N
copies, sensors off as the env steps it): what the machine gives if nothing but the physics ran.
Each figure steps random actions for whole episodes (autoresets, new roads and plants included)
for at least --seconds; the training roads and plants (quarter_bus/Random-v0 with the domain
randomisation of sim.envs.training) by default.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))


def _steps_per_s(env, n: int, seconds: float, min_steps: int, seed: int = 0) -> float:
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, size=(64, n, 1)).astype(np.float32)
    env.reset(seed=seed)
    env.step(actions[0])  # warm-up
    steps, started = 0, time.perf_counter()
    while True:
        env.step(actions[steps % 64])
        steps += 1
        elapsed = time.perf_counter() - started
        if elapsed >= seconds and steps >= min_steps:
            return n * steps / elapsed


def _ceiling(venv, seconds: float) -> float:
    import mujoco

    env = venv.unwrapped
    model, data = env.model, env.data  # sensors are off: the env keeps them so while stepping
    mujoco.mj_step(model, data)
    calls, started = 0, time.perf_counter()
    while True:
        for _ in range(50):
            mujoco.mj_step(model, data)
        calls += 50
        elapsed = time.perf_counter() - started
        if elapsed >= seconds:
            return env.num_envs / (env.setup.substeps * elapsed / calls)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="quarter_bus/Random-v0")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 16, 256])
    parser.add_argument("--seconds", type=float, default=3.0, help="least time per figure, s")
    parser.add_argument("--no-randomise", action="store_true", help="the nominal plant in every copy")
    args = parser.parse_args(argv)

    import gymnasium as gym

    import sim.envs  # noqa: F401
    from sim.envs.training import TRAINING_RANDOMISE

    options = {} if args.no_randomise else {"randomise": TRAINING_RANDOMISE}
    print(f"{args.env}, {'nominal plant' if args.no_randomise else 'randomised plants'}; "
          "environment steps per second (one step: one bus, 10 ms)")
    print(f"{'N':>5} {'batched':>12} {'SyncVectorEnv':>14} {'bare mj_step':>13} {'batched/ceiling':>16} "
          f"{'batched/sync':>13}")
    for n in args.sizes:
        venv = gym.make_vec(args.env, num_envs=n, vectorization_mode="vector_entry_point", **options)
        episode = venv.unwrapped.setup.steps
        batched = _steps_per_s(venv, n, args.seconds, episode + 2)
        ceiling = _ceiling(venv, args.seconds)
        sync_env = gym.make_vec(args.env, num_envs=n, vectorization_mode="sync", **options)
        sync = _steps_per_s(sync_env, n, args.seconds, 3)
        print(f"{n:>5} {batched:>12,.0f} {sync:>14,.0f} {ceiling:>13,.0f} {batched / ceiling:>16.2f} "
              f"{batched / sync:>13.1f}", flush=True)
        venv.close()
        sync_env.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
