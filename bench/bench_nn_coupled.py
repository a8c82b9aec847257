"""Cost of the coupled network's step (controllers/rtrl_coupled.py) against the decoupled one's, same run.

Prints, each the best of ``--repeats`` CPU timings (``time.process_time``) of 5000 steps, us per step:
  1. a bare RK4 mj_step of the full bus;
  2. the decoupled nn's kernel (controllers/rtrl_compiled.py: forward and on-line update) at all four
     corners, i.e. four 4-input, 6 + 6, one-output networks;
  3. the coupled kernel of nn_coupled's default (16 inputs, 24 + 24, four outputs, 960 weights),
     with every cross-station weight non-zero (as after learning; a zero output weight is skipped);
  4. the same with ``coupling: none`` (the cross-station weights held at zero: the decoupled scheme).
Inputs are a fixed random sequence; the errors are random, the step normalised, the bound on.

    python bench/bench_nn_coupled.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))

STEPS = 5000


def _best(function, repeats):
    times = []
    for _ in range(repeats):
        started = time.process_time()
        function()
        times.append(time.process_time() - started)
    return min(times)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python bench/bench_nn_coupled.py", description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")

    import mujoco
    import numpy as np

    from controllers.nn_coupled import Layout
    from controllers.rtrl_compiled import CompiledRTRLKernel
    from controllers.rtrl_coupled import CoupledRTRLKernel
    from sim.config import load_config
    from sim.suite.vehicles import compile_bus

    config = load_config(None, ["run.vehicle=full_bus"])
    model = compile_bus(config)
    data = mujoco.MjData(model)

    def bare():
        mujoco.mj_resetDataKeyframe(model, data, model.key("rest").id)
        for _ in range(STEPS):
            mujoco.mj_step(model, data)

    rng = np.random.default_rng(0)
    layout = Layout(4, 4, 6, 6)
    inputs = rng.normal(size=(STEPS, 16)) * 0.5
    errors = rng.normal(size=(STEPS, 4)) * 0.1
    learn = (0.01, 0.01, True, 1e-6, 0.95)

    decoupled = [CompiledRTRLKernel(4, 6, 6, 0.8, 0.8, rng.uniform(-0.1, 0.1, 60)) for _ in range(4)]

    def run_decoupled():
        for kernel in decoupled:
            kernel.reset_state()
        for u, e in zip(inputs, errors):
            for c, kernel in enumerate(decoupled):
                kernel.forward(u[4 * c: 4 * c + 4])
                kernel.learn(float(e[c]), *learn)

    def coupled_kernel(coupling):
        own = layout.own_weights()
        theta = rng.uniform(-0.1, 0.1, own.size) * (1.0 if coupling == "full" else own)
        return CoupledRTRLKernel(16, 24, 24, 4, 0.8, 0.8, theta, layout.hidden_station(),
                                 None if coupling == "full" else own)

    def run_coupled(kernel):
        def body():
            kernel.reset_state()
            for u, e in zip(inputs, errors):
                kernel.forward(u)
                kernel.learn(e, *learn)
        return body

    full, none = coupled_kernel("full"), coupled_kernel("none")
    for warm in (run_decoupled, run_coupled(full), run_coupled(none)):  # compile before timing
        warm()
    figures = [("bare RK4 mj_step of the full bus", _best(bare, args.repeats)),
               ("decoupled nn kernel, 4 corners", _best(run_decoupled, args.repeats)),
               ("nn_coupled kernel, coupling full", _best(run_coupled(full), args.repeats)),
               ("nn_coupled kernel, coupling none", _best(run_coupled(none), args.repeats))]
    base = figures[0][1]
    print(f"{STEPS} steps, best of {args.repeats}, CPU time; load average {os.getloadavg()[0]:.1f} "
          f"on {os.cpu_count()} cores")
    print(f"{'what':<36} {'us/step':>8} {'x bare':>7} {'x decoupled':>12}")
    for name, seconds in figures:
        print(f"{name:<36} {seconds / STEPS * 1e6:8.2f} {seconds / base:7.2f} {seconds / figures[1][1]:12.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
