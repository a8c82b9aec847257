"""Speed of the Gymnasium environments: environment steps per second of the batched vector env
(sim.envs.vector.BatchedVehicleEnv, N copies in one MjModel) against Gymnasium's SyncVectorEnv of N single
environments and against the bare mj_step of the same batched model, all in this run.

    python bench/bench_gym.py [--env quarter_bus/Random-v0 | --vehicle full_bus] [--sizes 1 16 256] [--rounds 3]
                              [--seconds 3] [--no-sync]

One environment step is one policy period (rl.control_period_s, 10 ms: 10 physics steps of 1 ms,
RK4) of one bus. The ceiling is N / (10 x the time of one bare mj_step of the batched model of N
copies, sensors off as the env steps it): what the machine gives if nothing but the physics ran.
The batched figure steps random actions through a whole episode (500 steps) and the step that
autoresets every copy (new roads and plants drawn and tabulated); after each env step the ceiling's
10 bare mj_step calls of the same model are timed, so that both meet the same load on a shared
machine; each is the best of --rounds episodes. The
SyncVectorEnv figure steps for at least --seconds. By default the training roads and plants
(quarter_bus/Random-v0 with the domain randomisation of sim.envs.training). ``--vehicle half_bus |
full_bus`` benches that vehicle's ``<vehicle>/Random-v0`` (one action per corner; the bus takes no
plant randomisation, so every copy is the config's bus). ``--no-sync`` leaves the
SyncVectorEnv column out (at 256 full buses it builds 256 environments, minutes on two cores).
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))


def _batched_and_ceiling(venv, n: int, rounds: int) -> tuple[float, float]:
    """Env steps/s of the batched env over one whole episode and its autoreset, and the ceiling: each
    env step is followed by as many bare mj_step calls of the same model (on a second MjData, so
    that the env's copies are left alone), so both are timed under the same load of a shared
    machine; the best of ``rounds`` episodes of each."""
    import mujoco

    env = venv.unwrapped
    steps = env.setup.steps + 1  # a whole episode, then the step that restarts every copy
    actions = np.random.default_rng(0).uniform(-1, 1, size=(steps, *venv.action_space.shape)).astype(np.float32)
    model, bare = env.model, mujoco.MjData(env.model)  # the model's sensors are off, as the env steps it
    substeps = env.setup.substeps
    best_env = best_mj = float("inf")
    clock = time.perf_counter
    for _ in range(rounds):
        venv.reset(seed=0)
        env_s = mj_s = 0.0
        for action in actions:
            t0 = clock()
            venv.step(action)
            t1 = clock()
            for _ in range(substeps):
                mujoco.mj_step(model, bare)
            t2 = clock()
            env_s += t1 - t0
            mj_s += t2 - t1
        best_env, best_mj = min(best_env, env_s), min(best_mj, mj_s)
    return n * steps / best_env, n * steps / best_mj


def _sync(env, n: int, seconds: float) -> float:
    actions = np.random.default_rng(0).uniform(-1, 1, size=(64, *env.action_space.shape)).astype(np.float32)
    env.reset(seed=0)
    steps, started = 0, time.perf_counter()
    while True:
        env.step(actions[steps % 64])
        steps += 1
        elapsed = time.perf_counter() - started
        if elapsed >= seconds and steps >= 3:
            return n * steps / elapsed


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default=None, help="a registered id (default <vehicle>/Random-v0)")
    parser.add_argument("--vehicle", default="quarter_bus", choices=("quarter_bus", "half_bus", "full_bus"),
                        help="the vehicle whose Random-v0 to bench when --env is not given")
    parser.add_argument("--no-sync", action="store_true", help="leave out the SyncVectorEnv figure")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 16, 256])
    parser.add_argument("--rounds", type=int, default=3, help="batched and ceiling: best of this many episodes")
    parser.add_argument("--seconds", type=float, default=3.0, help="SyncVectorEnv: least time stepped, s")
    parser.add_argument("--no-randomise", action="store_true", help="the nominal plant in every copy")
    args = parser.parse_args(argv)

    import gymnasium as gym

    import sim.envs  # noqa: F401
    from sim.envs.training import TRAINING_RANDOMISE

    env_id = args.env or f"{args.vehicle}/Random-v0"
    randomise = env_id.startswith("quarter_bus/") and not args.no_randomise  # the bus takes no randomise
    options = {"randomise": TRAINING_RANDOMISE} if randomise else {}
    import os

    print(f"{env_id}, {'randomised plants' if randomise else 'nominal plant'}; load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; "
          "environment steps per second (one step: one bus, 10 ms)")
    print(f"{'N':>5} {'batched':>12} {'SyncVectorEnv':>14} {'bare mj_step':>13} {'batched/ceiling':>16} "
          f"{'batched/sync':>13}")
    for n in args.sizes:
        venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **options)
        batched, ceiling = _batched_and_ceiling(venv, n, args.rounds)
        venv.close()
        if args.no_sync:
            print(f"{n:>5} {batched:>12,.0f} {'-':>14} {ceiling:>13,.0f} {batched / ceiling:>16.2f} {'-':>13}",
                  flush=True)
            continue
        sync_env = gym.make_vec(env_id, num_envs=n, vectorization_mode="sync", **options)
        sync = _sync(sync_env, n, args.seconds)
        print(f"{n:>5} {batched:>12,.0f} {sync:>14,.0f} {ceiling:>13,.0f} {batched / ceiling:>16.2f} "
              f"{batched / sync:>13.1f}", flush=True)
        sync_env.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
