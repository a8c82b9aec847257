"""Every controller's 5-s episode through ``sim.run``'s lean loop as a multiple of the bare ``mj_step``
loop of the same model, measured in the same run (issue 25's bench table).

    python bench/bench_loops.py [--vehicle quarter_bus full_bus] [--ctrl all] [--repeats R] [--python]

For each vehicle and each controller of ``--ctrl all`` (``sim.suite.episode.controller_names``):
the CPU time (``time.process_time``: the other programs of a shared machine do not count) of one
whole episode as ``sim.run`` runs it (``run_fast_episode`` / ``run_fast_bus_episode``: environment
build, loop, trace and metrics; the loop compiled whole where the run qualifies, ``sim.batch.compiled_episode``,
which each row names), best of R, divided by the best of R of the bare ``mj_step`` loop of
that vehicle's compiled model over the same number of physics steps. The repeats interleave the bare
loop and every controller, so a busy moment of the machine costs each alike; one untimed episode per
controller first warms numba's and the controllers' caches. Each row names the issue's target where
it sets one (quarter-bus PID <= 2x, nn <= 2.5x, full-bus decoupled PID <= 2.5x) and the bound every
controller is held to (<= 3x), and says met or NOT met. ``--python`` times each controller's episode in
the Python loop too (``compiled=False``), interleaved with the rest: a before and after in one run.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

ROADS = {"quarter_bus": "step", "half_bus": "pothole", "full_bus": "pothole"}  # bench_env's, bench_bus's
TARGETS = {("quarter_bus", "pid"): 2.0, ("quarter_bus", "nn"): 2.5, ("full_bus", "pid"): 2.5}
BOUND = 3.0  # no controller's episode more than this multiple (issue 25)


def _bare_loop(config):
    """The bare ``mj_step`` loop of the vehicle's compiled model, the episode's physics steps long."""
    import mujoco

    from models import quarter_bus as qb
    from sim.suite.vehicles import compile_bus

    simulation = config.simulation
    steps = round(simulation.duration_s / simulation.timestep_s)
    if config.run.vehicle == "quarter_bus":
        model = qb.compile_model(config.plant, simulation.timestep_s, simulation.integrator)
        rest = None
    else:
        model = compile_bus(config)
        rest = model.key("rest").id
    data = mujoco.MjData(model)

    def bare() -> None:
        if rest is None:
            mujoco.mj_resetData(model, data)
        else:
            mujoco.mj_resetDataKeyframe(model, data, rest)
        for _ in range(steps):
            mujoco.mj_step(model, data)

    return bare, steps


def _episode(config, name: str, road: str, compiled: bool = True):
    from sim.suite.fast_episode import run_fast_bus_episode, run_fast_episode  # the compiled loop where it qualifies

    if config.run.vehicle == "quarter_bus":
        return lambda: run_fast_episode(config, name, road, 0, compiled=compiled)
    return lambda: run_fast_bus_episode(config, name, road, 0, compiled=compiled)


def _cpu(body):
    started = time.process_time()
    value = body()
    return time.process_time() - started, value


def measure(vehicle: str, ctrl: str, repeats: int,
            python: bool = False) -> tuple[list[tuple[str, float, float, str]], float, int]:
    """[(controller, best CPU s of its episode, its multiple of the bare loop, the loop it took)], the bare
    loop's best CPU s, and the steps of an episode; ``python``: each controller's Python loop too, as a row
    of its own, ``NAME (Python loop)``."""
    from sim.config import load_config
    from sim.suite.episode import controller_names
    from sim.suite.fast_episode import LOOP_COMPILED

    config = load_config(None, [f"run.vehicle={vehicle}", "simulation.duration_s=5.0", f"run.controller={ctrl}"])
    names = controller_names(config)
    bare, steps = _bare_loop(config)
    episodes = {name: _episode(config, name, ROADS[vehicle]) for name in names}
    if python:
        episodes.update({f"{name} (Python loop)": _episode(config, name, ROADS[vehicle], False) for name in names})
        names = list(episodes)
    loops = {}
    for name, body in episodes.items():  # warm: numba's kernels, weights, the controllers' designs
        result = body()
        if not result.ok:
            raise SystemExit(f"bench_loops: {vehicle} {name}: the episode failed: {result.message}")
        loops[name] = "compiled" if result.loop == LOOP_COMPILED else "Python"
    bare()
    best = {name: float("inf") for name in ["bare", *names]}
    for _ in range(repeats):
        best["bare"] = min(best["bare"], _cpu(bare)[0])
        for name, body in episodes.items():
            best[name] = min(best[name], _cpu(body)[0])
    return [(name, best[name], best[name] / best["bare"], loops[name]) for name in names], best["bare"], steps


def verdict(vehicle: str, name: str, ratio: float) -> str:
    """'target <= 2x met', '<= 3x NOT met', ...: the issue's target for this row, else the bound."""
    limit = TARGETS.get((vehicle, name), BOUND)
    kind = "target" if (vehicle, name) in TARGETS else "bound"
    return f"{kind} <= {limit:g}x {'met' if ratio <= limit else 'NOT met'}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vehicle", nargs="+", default=["quarter_bus", "full_bus"], choices=tuple(ROADS))
    parser.add_argument("--ctrl", default="all", help="a controller, or all (default)")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--python", action="store_true", help="each controller's Python loop too (before/after)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        print(f"bench_loops: --repeats {args.repeats}: must be >= 1", file=sys.stderr)
        return 2
    os.environ.setdefault("MUJOCO_GL", "egl")
    import logging

    logging.getLogger("absl").setLevel(logging.ERROR)
    started_load = os.getloadavg()[0]
    print(f"5-s episodes through sim.run's lean loop against the bare mj_step loop of the same model, CPU s, "
          f"best of {args.repeats}, interleaved; load average {started_load:.1f} at the start on "
          f"{os.cpu_count()} cores")
    missed = 0
    for vehicle in args.vehicle:
        rows, bare, steps = measure(vehicle, args.ctrl, args.repeats, args.python)
        print(f"\n{vehicle}, {ROADS[vehicle]} road, {steps} steps: bare mj_step loop {bare * 1e3:.2f} ms "
              f"({bare / steps * 1e6:.2f} us/step)\n")
        print("| controller | loop | episode ms | x bare | target |")
        print("|---|---|---:|---:|---|")
        for name, seconds, ratio, loop in rows:
            text = verdict(vehicle, name.split(" (")[0], ratio)
            missed += "NOT" in text and "(Python loop)" not in name
            print(f"| {name} | {loop} | {seconds * 1e3:.1f} | {ratio:.2f} | {text} |")
    print(f"\nload average {os.getloadavg()[0]:.1f} at the end; {missed} row(s) NOT met")
    return 0


if __name__ == "__main__":
    sys.exit(main())
