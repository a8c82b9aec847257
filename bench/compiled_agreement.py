"""How far the compiled episode of a controller is from its Python loop: every trace column and metric.

    python bench/compiled_agreement.py [--ctrl rl rl_coupled] [--vehicle ...] [--road step bump iso] [--duration 5]

For each vehicle, controller and road: one episode through ``sim.run``'s lean loop compiled
(``run_fast_episode``) and one in its Python loop (``compiled=False``); prints the loop the first
took, the largest difference of the force columns and of every trace column, each relative to that
column's peak in the Python loop, whether the forces are bit for bit, and the largest relative
difference of a metric (with its name), and of a metric other than the seats' MSDV. Figures of
docs/batch.md ("rl and rl_coupled in the compiled loop"); a deterministic script, no timing.
"""

from __future__ import annotations

import argparse
import os
import sys

VEHICLES = ("quarter_bus", "half_bus", "full_bus")


def compare(vehicle: str, controller: str, road: str, duration_s: float) -> str:
    import numpy as np

    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_episode

    config = load_config(None, [f"run.vehicle={vehicle}", f"simulation.duration_s={duration_s}"])
    compiled = run_fast_episode(config, controller, road=road, vehicle=vehicle)
    python = run_fast_episode(config, controller, road=road, vehicle=vehicle, compiled=False)
    a, b = compiled.trace.to_array(), python.trace.to_array()
    peak = np.abs(b).max(axis=0)
    peak[peak == 0] = 1.0
    error = (np.abs(a - b) / peak).max(axis=0)
    columns = list(python.trace.columns)
    forces = [i for i, name in enumerate(columns) if name == "F" or name.startswith("F_")]
    bitwise = all(np.array_equal(a[:, i], b[:, i]) for i in forces)
    metrics = {name: abs(compiled.metrics[name] - value) / abs(value) for name, value in python.metrics.items()
               if isinstance(value, float) and np.isfinite(value) and value != 0.0}
    worst = max(metrics, key=metrics.get)
    others = {name: value for name, value in metrics.items() if "msdv" not in name}  # the MSDV's Wf amplifies rounding
    other = max(others, key=others.get)
    return (f"{vehicle} {controller} {road}: {compiled.loop}; force {error[forces].max():.1e} of its peak "
            f"({'bit for bit' if bitwise else 'not bit for bit'}), every column <= {error.max():.1e} "
            f"({columns[int(error.argmax())]}); metrics <= {metrics[worst]:.1e} relative ({worst}), "
            f"every other metric <= {others[other]:.1e} ({other})")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ctrl", nargs="+", default=["rl", "rl_coupled"])
    parser.add_argument("--vehicle", nargs="+", default=list(VEHICLES), choices=VEHICLES)
    parser.add_argument("--road", nargs="+", default=["step", "bump", "iso"])
    parser.add_argument("--duration", type=float, default=5.0)
    args = parser.parse_args(argv)
    if not args.duration > 0:
        print(f"compiled_agreement: --duration {args.duration}: must be > 0", file=sys.stderr)
        return 2
    os.environ.setdefault("MUJOCO_GL", "egl")
    import logging

    from sim.errors import UserError

    logging.getLogger("absl").setLevel(logging.ERROR)
    for vehicle in args.vehicle:
        for controller in args.ctrl:
            for road in args.road:
                try:
                    print(compare(vehicle, controller, road, args.duration), flush=True)
                except UserError as error:
                    print(f"compiled_agreement: {error}", file=sys.stderr)
                    return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
