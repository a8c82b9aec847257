"""Cost of the neural controller against a bare RK4 ``mujoco.mj_step`` of the quarter bus, same run.

Prints, each as the best of ``--repeats`` timings:
  1. a bare RK4 mj_step of this model, us per step;
  2. the network's forward pass plus its on-line update (controllers.rtrl), us per
     control step, and the controller call around it (sensor read, P term, clip);
  3. a whole 5-s, 1 kHz nn episode (sim.suite.fast_episode, built and reset included,
     imports excluded) against the bare mj_step loop of the same 5000 steps;
     and the dm_control Environment loop (sim.suite.episode.run_episode) for reference.
Targets (issue 3): (2) <= 3x (1); (3) <= 5x the bare loop.

    python bench/bench_nn.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))

from timing import bare_quarter_bus_loop, best_of  # noqa: E402 - bench/ is the script's own folder


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python bench/bench_nn.py", description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")

    import numpy as np

    from sim.config import load_config
    from sim.suite.episode import build_controller, run_episode
    from sim.suite.fast_episode import run_fast_episode
    from sim.suite.tasks import OBSERVATIONS

    config = load_config()
    steps, bare_loop = bare_quarter_bus_loop(config)

    bare = best_of(bare_loop, args.repeats)
    step_us = bare / steps * 1e6

    controller = build_controller(config, "nn")
    kernel = controller.kernel
    rng = np.random.default_rng(0)
    inputs = rng.normal(size=(steps, kernel.n_inputs)) * 0.5
    errors = rng.normal(size=steps) * 0.1
    learn_args = controller._learn_args  # noqa: SLF001 - the controller's own update settings

    def network_loop():
        controller.reset()
        for u, e in zip(inputs, errors):
            kernel.forward(u)
            kernel.learn(e, *learn_args)

    observations = [{name: np.array(v) for name, v in zip(OBSERVATIONS, row)}
                    for row in rng.normal(size=(steps, len(OBSERVATIONS))) * 0.01]

    def controller_loop():
        controller.reset()
        for observation in observations:
            controller(observation)

    network_us = best_of(network_loop, args.repeats) / steps * 1e6
    call_us = best_of(controller_loop, args.repeats) / steps * 1e6
    fast = best_of(lambda: run_fast_episode(config, "nn", "step", 0), args.repeats)
    slow = best_of(lambda: run_episode(config, "nn", "step", 0), max(1, args.repeats // 2))

    print(f"bare RK4 mj_step of the quarter bus      {step_us:8.2f} us/step")
    print(f"nn forward + on-line update (rtrl)       {network_us:8.2f} us/step  = {network_us / step_us:5.2f}x mj_step (target <= 3x)")
    print(f"nn controller call (sensors, P, clip)    {call_us:8.2f} us/step  = {call_us / step_us:5.2f}x mj_step")
    print(f"bare mj_step loop, {steps} steps         {bare * 1e3:8.2f} ms")
    print(f"5-s nn episode, sim.suite.fast_episode         {fast * 1e3:8.2f} ms     = {fast / bare:5.2f}x the bare loop (target <= 5x)")
    print(f"5-s nn episode, sim.suite.episode (dm_control) {slow * 1e3:8.2f} ms     = {slow / bare:5.2f}x the bare loop")
    return 0


if __name__ == "__main__":
    sys.exit(main())
