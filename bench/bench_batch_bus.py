"""Speed of the batched bus (sim.batch.batched) against the chunked path and its ceiling, in one run.

    python bench/bench_batch_bus.py [--copies 28] [--vehicle full_bus] [--controller pid] [--road pothole]
                                    [--duration 5.0] [--repeat 3] [--python-loop] [--no-chunked]

On one core, in this process, ``--repeat`` times in turn:

- ceiling: bare ``mj_step`` of the batched model (``--copies`` perturbed buses, the model the batched
  loop steps) for an episode's physics steps, from rest: what the machine gives if nothing but the
  physics ran;
- batched: ``BatchedEpisodes.run_batched`` of the same copies (the loop, the controller, the trace,
  the metrics; the environments and the model are built before the clock starts; the compiled loop
  where the controller's law is compiled, and with ``--python-loop`` the Python loop it had before;
  a whole-vehicle controller, ``--controller full_lqr``, ``modal_skyhook``, ``roll_skyhook``, has no
  Python batched loop: before its compiled law it ran one episode at a time, the chunked path);
- loop: the compiled loop alone (``sim.batch.compiled_loop.run_body``, inside the batched figure: the
  law, the gather, MuJoCo, the trace's sources; not the copies' resets, traces and metrics);
- chunked: the same episodes one after the other through ``run_fast_bus_episode``, the path a bus chunk
  took before (each episode's environment included, as the sweep's chunk pays it); left out with
  ``--no-chunked``;
- network (``nn_coupled`` only): its compiled law alone (``sim.batch.nn_coupled_law.step``: every copy's
  inputs, P term, forward pass and RTRL step) on random observations, for the episode's control steps.

It prints episodes/s of each (wall and CPU time, ``time.process_time``: on a shared machine the wall
time also holds other processes' slices), its CPU time per copy-step (one control step of one bus; in
the default config the control period is the physics step), the median of the repeats; then the
batched loop's share of its ceiling as each repetition's own ratio (the two timed one after the other,
so that both see the same load), median [min-max], with issue 25's verdict (at least 0.85; how many
repetitions fell under it). A first untimed run of two copies and one chunked episode compiles (or
loads) numba's kernels before the clock starts. The copies are the plants of a Monte Carlo group like
configs/sweeps/bus-robustness.yaml's (mass +-20 %, centre of mass +-0.5 m / +-0.2 m, every k1 +-20 %),
drawn with a fixed seed.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import pathlib
import statistics
import sys
import time

# One BLAS thread: the controllers' designs solve 4-20-wide matrices (full_lqr's Riccati equation, once per
# copy on the quarter bus); a threaded solve on a busy machine costs 16 ms instead of 0.9 (as sim.design).
# Set before numpy is first imported.
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))
from timing import ratio_verdict, spread  # noqa: E402 - bench/ is the script's own folder


def _plants(base, copies: int, vehicle: str):
    rng = np.random.default_rng(2004)
    configs = []
    for _ in range(copies):
        bus = base.bus
        corners = {c: dataclasses.replace(getattr(bus.corners, c), k1=base.plant.k1 * rng.uniform(0.8, 1.2))
                   for c in ("fl", "fr", "rl", "rr")}
        fields = dict(mass_kg=bus.mass_kg * rng.uniform(0.8, 1.2), cg_x_m=rng.uniform(-0.5, 0.5),
                      corners=dataclasses.replace(bus.corners, **corners))
        if vehicle == "full_bus":
            fields["cg_y_m"] = rng.uniform(-0.2, 0.2)
        configs.append(base.replace(bus=dataclasses.replace(bus, **fields)))
    return configs


def _timed(function):
    wall, cpu = time.perf_counter(), time.process_time()
    function()
    return time.perf_counter() - wall, time.process_time() - cpu


def _network_alone(controller, copies: int, steps: int) -> tuple[float, float]:
    """(wall, CPU) of ``steps`` calls of the controller's compiled law on ``copies`` copies (random
    observations of the deflection's and rates' size; the first call, compiling, not timed)."""
    from sim.batch import compiled_loop

    law = compiled_loop.law_of(controller)
    corners = len(controller.corners)
    memory = compiled_loop.memory_for(law, copies, corners)
    observed = np.random.default_rng(0).normal(size=(6, copies * corners)) * np.array(
        [0.004, 0.05, 2.0, 0.05, 20.0, 0.5])[:, None]
    body, force = np.zeros((0, copies)), np.empty(copies * corners)
    limit = np.nan if controller.force_limit_n is None else float(controller.force_limit_n)
    law_with_body = compiled_loop.law_with_body_for(law[0])  # looked up once: the timed loop calls the law alone
    law_with_body(*law, memory.copy(), limit, observed, body, force)

    def calls():
        for _ in range(steps):
            law_with_body(*law, memory, limit, observed, body, force)

    return _timed(calls)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--copies", type=int, default=28)
    parser.add_argument("--vehicle", choices=("half_bus", "full_bus"), default="full_bus")
    parser.add_argument("--controller", default="pid")
    parser.add_argument("--road", default="pothole")
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-chunked", action="store_true",
                        help="leave the chunked path out (the slowest figure; the verdict does not need it)")
    parser.add_argument("--python-loop", action="store_true",
                        help="time the batched Python loop even where the controller's law is compiled")
    args = parser.parse_args(argv)
    if args.copies < 1 or args.repeat < 1 or not args.duration > 0:
        parser.error("--copies and --repeat must be >= 1, --duration > 0")
    from controllers.coupled import is_coupled

    if args.python_loop and is_coupled(args.controller):
        parser.error(f"--python-loop: {args.controller} is a whole-vehicle controller, which has no Python batched "
                     "loop (it runs compiled or one episode at a time: the chunked figure)")

    from sim.batch import compiled_loop
    from sim.batch.batched import BatchedEpisodes
    from sim.config import load_config
    from sim.suite.episode import build_bus_controller
    from sim.suite.fast_episode import run_fast_bus_episode

    base = load_config(None, [f"run.vehicle={args.vehicle}", f"simulation.duration_s={args.duration}"])
    configs = _plants(base, args.copies, args.vehicle)
    n = args.copies
    roads, seeds = [args.road] * n, [0] * n
    figures = {"ceiling": [], "batched": [], "chunked": [], "loop": [], "network": []}
    run_body = compiled_loop.run_body

    inside = []  # the batched figure is being timed (the chunked path's single episodes call run_body too)

    def timed_loop(*arguments):  # the compiled loop alone, inside the batched figure
        took, cpu = time.perf_counter(), time.process_time()
        status = run_body(*arguments)
        if inside:
            figures["loop"].append((time.perf_counter() - took, time.process_time() - cpu))
        return status

    def batched_run(episodes):
        inside.append(True)
        try:
            episodes.run_batched(compiled=not args.python_loop)
        finally:
            inside.clear()

    compiled_loop.run_body = timed_loop
    # numba's kernels compiled or loaded, the road tables built: not in the first repetition's figures
    BatchedEpisodes(configs[:2], base, args.controller, roads[:2], seeds[:2], args.vehicle).run_batched(
        compiled=not args.python_loop)
    run_fast_bus_episode(configs[0], build_bus_controller(base, args.controller, args.vehicle), args.road, 0,
                         args.vehicle)
    load_before = os.getloadavg()[0]  # the machine's load: on a shared one the wall figures hold others' work
    for _ in range(args.repeat):
        episodes = BatchedEpisodes(configs, base, args.controller, roads, seeds, args.vehicle)
        model, data = episodes.copies.model, mujoco.MjData(episodes.copies.model)
        physics_steps = episodes.copies.steps * episodes.copies.n_sub_steps

        def bare():
            for _ in range(physics_steps):
                mujoco.mj_step(model, data)

        figures["ceiling"].append(_timed(bare))
        figures["batched"].append(_timed(lambda: batched_run(episodes)))

        def chunked():
            for config in configs:
                run_fast_bus_episode(config, build_bus_controller(base, args.controller, args.vehicle), args.road,
                                     0, args.vehicle)

        if not args.no_chunked:
            figures["chunked"].append(_timed(chunked))
        if args.controller == "nn_coupled":
            figures["network"].append(_network_alone(build_bus_controller(base, args.controller, args.vehicle), n,
                                                     episodes.copies.steps))
    print(f"{n} x {args.vehicle}, {args.controller} on {args.road}, {args.duration:g} s episodes "
          f"({episodes.copies.steps} control steps, {physics_steps} physics steps), "
          f"{'Python' if args.python_loop else 'compiled where the law is'} loop, median of {args.repeat}, "
          f"load average {load_before:.1f} at the start, {os.getloadavg()[0]:.1f} at the end:")
    medians = {}
    for name, values in figures.items():
        if not values:  # the Python loop: no compiled loop to time
            continue
        wall = statistics.median(v[0] for v in values)
        cpu = statistics.median(v[1] for v in values)
        medians[name] = (wall, cpu)
        print(f"  {name:8s} {n / wall:8.1f} episodes/s wall   {n / cpu:8.1f} episodes/s CPU   "
              f"{1e6 * cpu / (n * episodes.copies.steps):8.2f} us CPU per copy-step")
    print("  each repetition's own ratio (ceiling and batched timed one after the other), median [min-max]:")
    for label, index in (("wall", 0), ("CPU", 1)):
        ratios = [c[index] / b[index] for c, b in zip(figures["ceiling"], figures["batched"], strict=True)]
        chunked = ""
        if figures["chunked"]:
            times = statistics.median(c[index] / b[index] for c, b in zip(figures["chunked"], figures["batched"],
                                                                          strict=True))
            chunked = f"; {times:.1f}x the chunked path"
        loop = ""
        if figures["loop"]:
            alone = [c[index] / o[index] for c, o in zip(figures["ceiling"], figures["loop"], strict=True)]
            loop = f", its compiled loop alone {spread(alone)}"
        print(f"  {label}: batched {ratio_verdict(ratios, 0.85)}{loop}{chunked}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
