"""Speed of the nn controller in sim.batch: a batched chunk of nn episodes, compiled whole and through the
Python loop, against the same episodes one at a time and against bare ``mj_step`` of the same batched
model, all in this run, on one core; and issue 25's verdict on the compiled chunk.

    python bench/bench_batch_nn.py [--copies 256] [--single 8] [--duration 5.0] [--controller nn|nn_coupled]
                                   [--repeat 5]

``--controller nn_coupled``: the coupled network on the quarter bus's one station (``sim.batch.nn_coupled_law``,
the nn's network in the coupled kernel); it has no Python batched loop, so that chunk is left out.

Each figure is for five-second (``--duration``) nn episodes on the road step (1 kHz control, RK4
at 1 ms) of Monte Carlo plants (m1, k1, c1 from the ranges bench/bench_batch.py draws them from):
  1. bare ``mj_step`` of the ``--copies``-copy model, sensors off as the loop steps it, us per
     copy-step: the ceiling;
  2. the nn kernel alone (``sim.batch.nn_law.step``: every copy's inputs, teacher, forward pass, RTRL
     step and clip, what the compiled loop calls once a control step), on observations of the inputs'
     own scales, us per copy-step;
  3. the accelerometers' forward pass as the compiled loop adds it (``mj_forward``, then the step's
     own parts from the acceleration stage: ``sim.batch.compiled_loop``'s RK4 split), less bare
     ``mj_step``: what reading Y1'' costs, us per copy-step;
  4. the batched chunk (``sim.batch.batched.run_batched_episodes``), compiled whole (and its loop alone,
     ``compiled_loop.run_heave``) and through the Python loop, us per copy-step and episodes/s,
     metrics included;
  5. ``--single`` of the same episodes one at a time (``sim.suite.fast_episode``), episodes/s.
Figures 1-4 are timed ``--repeat`` rounds, each round every figure once in turn (1-3 over 2,000
steps), so that all see the same load (the machine is shared); each is printed as the median
[min-max] over the rounds, in wall time, then this process's CPU time (``time.process_time``),
which the machine's other processes inflate less. The verdict is issue 25's, on each round's own
figures: the compiled chunk's cost per copy-step at most the ceiling plus 1.2 times the kernel's
(no overhead beyond the two kernels), printed as cost / bound, median [min-max], met when the
median is at most 1; the accelerometers' forward pass is a third cost, which the issue's sum
leaves out, so it is also given with it counted.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import pathlib
import sys
import time

import mujoco
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))
from timing import interleaved, load_average, spread  # noqa: E402 - bench/ is the script's own folder


def _plants(base, count: int, seed: int = 1):
    rng = np.random.default_rng(seed)
    return [dataclasses.replace(base, m1=base.m1 * (1 + rng.uniform(-0.2, 0.4)),
                                k1=base.k1 * (1 + rng.uniform(-0.2, 0.2)),
                                c1=base.c1 * (1 + rng.uniform(-0.2, 0.2))) for _ in range(count)]


def _model(plants):
    from sim.batch.copies import batched_model

    model = batched_model(plants, 0.001)
    model.opt.disableflags = int(model.opt.disableflags) | int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    return model, mujoco.MjData(model)


def _repeated(step, steps: int):
    """A function that calls ``step()`` ``steps`` times."""
    def calls():
        for _ in range(steps):
            step()
    return calls


def _bare_step(plants):
    model, data = _model(plants)
    return lambda: mujoco.mj_step(model, data)


def _forward_and_step(plants):
    """mj_forward, then mj_step's parts from the acceleration stage, as the compiled loop runs them."""
    model, data = _model(plants)
    stage = int(mujoco.mjtStage.mjSTAGE_VEL)

    def step():
        mujoco.mj_forward(model, data)
        mujoco.mj_checkPos(model, data)
        mujoco.mj_checkVel(model, data)
        mujoco.mj_forwardSkip(model, data, stage, 1)
        mujoco.mj_checkAcc(model, data)
        mujoco.mj_RungeKutta(model, data, 4)

    return step


def _kernel_step(config, copies: int, name: str = "nn"):
    """The controller's compiled law (``nn_law.step``, ``nn_coupled_law.step``) of ``copies`` networks alone,
    each learning on line from its own observations."""
    from sim.batch import compiled_loop
    from sim.suite.episode import build_controller
    from sim.suite.layout import OBSERVATIONS

    controller = build_controller(config, name)
    code, parameters = compiled_loop.law_of(controller)
    memory = compiled_loop.memory_for((code, parameters), copies)
    scales = np.array([controller.params.inputs.get(name, 0.01) for name in OBSERVATIONS])
    rng = np.random.default_rng(0)
    observed = [np.ascontiguousarray(rng.normal(size=(len(OBSERVATIONS), copies)) * scales[:, None])
                for _ in range(50)]
    force = np.empty(copies)
    limit = float(controller.force_limit_n)
    law = compiled_loop.law_for(code)
    law(code, parameters, memory, limit, observed[0], force)  # compiled (or loaded)
    count = iter(range(10 ** 9))
    return lambda: law(code, parameters, memory, limit, observed[next(count) % 50], force)


def _timed_chunk(config, plants, compiled: bool, name: str = "nn"):
    """(wall s, CPU s, the compiled loop's own (wall, CPU) s or None, results) of one batched chunk."""
    from sim.batch import compiled_loop
    from sim.batch.batched import run_batched_episodes

    loop = []
    real = compiled_loop.run_heave

    def timed(*args):
        started, cpu = time.perf_counter(), time.process_time()
        rows = real(*args)
        loop.append(np.array([time.perf_counter() - started, time.process_time() - cpu]))
        return rows

    compiled_loop.run_heave = timed
    try:
        started, cpu = time.perf_counter(), time.process_time()
        results = run_batched_episodes(config, plants, name, "step", 0, compiled=compiled)
        wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    finally:
        compiled_loop.run_heave = real
    assert bool(loop) == compiled, "the chunk did not take the loop asked for"
    return wall, cpu, (loop[0] if loop else None), results


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python bench/bench_batch_nn.py", description=__doc__.splitlines()[0])
    parser.add_argument("--copies", type=int, default=256)
    parser.add_argument("--single", type=int, default=8)
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--controller", choices=("nn", "nn_coupled"), default="nn")
    parser.add_argument("--repeat", type=int, default=5, help="rounds of every figure, in turn (default 5)")
    args = parser.parse_args(argv)
    if args.copies < 1 or args.single < 1 or args.repeat < 1 or not args.duration > 0:
        parser.error("--copies, --single and --repeat must be >= 1, --duration > 0")
    os.environ.setdefault("MUJOCO_GL", "egl")
    from sim.batch.batched import run_batched_episodes
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_episode

    config = load_config()
    config = config.replace(simulation=dataclasses.replace(config.simulation, duration_s=args.duration))
    steps = round(args.duration / config.simulation.control_period_s)
    copy_steps = steps * args.copies
    plants = _plants(config.plant, args.copies)
    name = args.controller
    loops = (True, False) if name == "nn" else (True,)  # nn_coupled has no Python batched loop
    for compiled in loops:  # numba compiled (or loaded), models built
        run_batched_episodes(config, plants[:2], name, "step", 0, compiled=compiled)
    run_fast_episode(config.replace(plant=plants[0]), name, "step", 0)

    timing_steps = min(steps, 2000)
    functions = {"ceiling": _repeated(_bare_step(plants), timing_steps),
                 "kernel": _repeated(_kernel_step(config, args.copies, name), timing_steps),
                 "forward": _repeated(_forward_and_step(plants), timing_steps)}
    chunks = {compiled: [] for compiled in loops}
    for compiled in loops:
        functions[compiled] = lambda compiled=compiled: chunks[compiled].append(
            _timed_chunk(config, plants, compiled, name))
    load = [load_average()]
    times = interleaved(functions, args.repeat)  # every figure once a round, in turn
    started, cpu = time.perf_counter(), time.process_time()
    for plant in plants[: args.single]:
        run_fast_episode(config.replace(plant=plant), name, "step", 0)
    single = np.array([time.perf_counter() - started, time.process_time() - cpu]) / args.single  # s per episode
    load.append(load_average())
    per_step = 1e6 / (timing_steps * args.copies)
    bare, kernel, with_forward = (times[k] * per_step for k in ("ceiling", "kernel", "forward"))  # (rounds, 2) us
    forward = np.maximum(with_forward - bare, 0.0)  # below the timing's noise it is none
    cost = {compiled: np.array([c[:2] for c in chunks[compiled]]) / copy_steps * 1e6 for compiled in loops}
    loop_cost = np.array([c[2] for c in chunks[True]]) / copy_steps * 1e6
    failed = sum(not r.ok for rounds in chunks.values() for chunk in rounds for r in chunk[3])

    print(f"{args.repeat} rounds, each timing every figure once in turn (ceiling, kernel, forward pass, the "
          f"chunks); load average {load[0]:.1f} at the start, {load[1]:.1f} at the end, on {os.cpu_count()} "
          "cores; each figure the median [min-max] over the rounds, wall, then CPU time of this process "
          "(time.process_time), which the machine's other processes inflate less")
    us = lambda pair: f"wall {spread(pair[:, 0])}, CPU {spread(pair[:, 1])} us per copy-step"  # noqa: E731
    print(f"bare mj_step of the {args.copies}-copy model (the ceiling): {us(bare)}")
    print(f"{name} kernel alone (sim.batch.{name}_law.step), {args.copies} networks: {us(kernel)}")
    print(f"the accelerometers' forward pass (mj_forward, then the step from the acceleration stage): "
          f"{us(with_forward)} with the step, {us(forward)} beyond bare mj_step")
    for compiled in loops:
        ratio = bare / cost[compiled]
        print(f"batched {name}, {'compiled' if compiled else 'Python loop'}, {args.copies} copies: {us(cost[compiled])}"
              f" = wall {spread(ratio[:, 0])}, CPU {spread(ratio[:, 1])} of bare mj_step; "
              f"{single[1] * 1e6 / steps / np.median(cost[compiled][:, 1]):.1f}x one at a time (CPU)")
    python = (f"{spread(cost[False][:, 1] / cost[True][:, 1])}x the Python loop's speed (CPU)" if False in cost
              else "(no Python batched loop)")
    print(f"  the compiled loop alone (run_heave, no metrics): {us(loop_cost)}; the compiled chunk is "
          f"{python} ({failed} not ok)")
    print(f"{name} one at a time, {args.single} episodes: {single[0]:.3f} [{single[1]:.3f}] s per episode")
    bound = bare + 1.2 * kernel  # each round's own
    for what, mine, index in (("chunk, wall", cost[True], 0), ("chunk, CPU", cost[True], 1),
                              ("loop alone, CPU", loop_cost, 1)):
        over = mine[:, index] / bound[:, index]
        with_forward_counted = mine[:, index] / (bound[:, index] + forward[:, index])
        verdict = lambda r: (f"{spread(r)}: {'met' if np.median(r) <= 1 else 'NOT met'} "  # noqa: E731
                             f"({int(np.sum(r > 1))} of {len(r)} rounds over)")
        print(f"issue 25 ({what}): cost / (ceiling + 1.2 x kernel) = {verdict(over)}; with the forward pass "
              f"counted too {verdict(with_forward_counted)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
