"""full_mpc with and without road preview on the half bus, on its own objective: docs/robust.md's table.

    python -m sim.analysis.full_mpc_compare [--vehicle half_bus|full_bus] [--duration 2] [--set KEY=VALUE ...]

The objective is the cost full_mpc (and full_lqr) minimise, evaluated on the recorded episode
(``episode_cost``): J = sum_k T ((Z''/a_z)^2 + (theta''/a_theta)^2 [+ (phi''/a_phi)^2] + sum_c ((Y1_c - Y2_c)/s)^2
+ ((Y2_c - W_c)/t)^2 + (F_c/F_r)^2) with full_lqr's references (``modal_references``). Half bus (or ``--vehicle full_bus``), default config
with a 2 kN force limit; for each road (the default bump; the bus's pothole) ``full_lqr`` (clipped), ``full_mpc``
with the road level, and ``full_mpc`` with the 0.5 m scan ahead of each wheel (``preview.range_m``, every wheel
its own sensor).
"""

from __future__ import annotations

import sys

import numpy as np

from sim import cli
from sim.analysis.report import pipe_table

PROG = "python -m sim.analysis.full_mpc_compare"
ROADS = ("bump", "pothole")
LIMIT_N = 2000.0
PREVIEW_M = 0.5  # 50 samples at 10 m/s and 1 kHz: 50 ms ahead
RUNS = (("full_lqr", 0.0), ("full_mpc", 0.0), ("full_mpc", PREVIEW_M))
VEHICLES = ("half_bus", "full_bus")


def episode_cost(config, name: str, road: str) -> dict:
    """One fast bus episode of controller ``name``: J of the module text and the metrics the table quotes."""
    from controllers.full_lqr import modal_references
    from sim.suite.episode import build_bus_controller
    from sim.suite.fast_episode import run_fast_bus_episode

    controller = build_bus_controller(config, name)
    result = run_fast_bus_episode(config, controller, road)
    if not result.ok:
        raise RuntimeError(f"{name} on {road}: {result.message}")
    trace, p = result.trace, controller.params
    refs = modal_references(controller.vehicle, p)
    terms = sum((trace[column] / ref) ** 2 for column, ref in zip(("Z_acc", "pitch_acc", "roll_acc"), refs))
    for corner in controller.corners:
        terms = terms + ((trace[f"Y1_{corner}"] - trace[f"Y2_{corner}"]) / p.travel_ref_m) ** 2 \
            + ((trace[f"Y2_{corner}"] - trace[f"W_{corner}"]) / p.tyre_ref_m) ** 2 \
            + (trace[f"F_{corner}"] / p.force_ref_n) ** 2
    if p.roll_ref_rad is not None and "roll" in controller.body_dofs:
        terms = terms + (trace["roll"] / p.roll_ref_rad) ** 2
    peak = max(float(np.abs(trace[f"F_{c}"]).max()) for c in controller.corners)
    travel = max(float(np.abs(trace[f"Y1_{c}"] - trace[f"Y2_{c}"]).max()) for c in controller.corners)
    return {"J": float(config.simulation.control_period_s * np.sum(terms)), "peak F N": peak,
            "peak travel m": travel, "RMS heave m/s2": float(np.sqrt(np.mean(trace["Z_acc"] ** 2))),
            "failed solves": result.metrics.get("mpc_failed_solves", "-")}


def rows(duration_s: float, overrides: list[str], vehicle: str = "half_bus") -> list[dict]:
    """One dict per road and run: J, its change against full_lqr's, and the metrics quoted."""
    from sim.config import load_config

    table = []
    for road in ROADS:
        baseline = None
        for name, preview in RUNS:
            config = load_config(None, [f"run.vehicle={vehicle}", f"actuator.force_limit_n={LIMIT_N}",
                                        f"simulation.duration_s={duration_s}", *overrides,
                                        f"preview.range_m={preview}"])
            row = episode_cost(config, name, road)
            baseline = row["J"] if baseline is None else baseline
            table.append({"road": road, "controller": name, "preview": f"{preview:g} m" if preview else "none",
                          **row, "vs full_lqr %": 100.0 * (row["J"] - baseline) / baseline})
    return table


def markdown(table: list[dict]) -> str:
    header = ["road", "controller", "preview", "J", "vs full_lqr %", "peak travel m", "peak F N", "RMS heave m/s2",
              "failed solves"]
    return "\n".join(pipe_table(header, [
        [r["road"], r["controller"], r["preview"], f"{r['J']:.5f}", f"{r['vs full_lqr %']:+.2f}",
         f"{r['peak travel m']:.4f}", f"{r['peak F N']:.0f}", f"{r['RMS heave m/s2']:.4f}", f"{r['failed solves']}"]
        for r in table], 3))


def main(argv=None) -> int:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--vehicle", default="half_bus", help="half_bus (default) or full_bus")
    parser.add_argument("--duration", type=float, default=2.0, help="episode length, s (default 2)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a config override")

    def body(args) -> int:
        if not 0 < args.duration <= 60:
            parser.error(f"--duration: {args.duration:g} s; allowed: more than 0, at most 60")
        if args.vehicle not in VEHICLES:
            parser.error(f"--vehicle: {args.vehicle!r}; allowed: {', '.join(VEHICLES)} (the quarter bus: mpc_compare)")
        table = rows(args.duration, args.set, args.vehicle)  # bad input stops here, before anything is printed
        print(f"{args.vehicle.replace('_', ' ')}, {args.duration:g} s, {LIMIT_N:g} N force limit; J = full_lqr's cost (its references)")
        print(markdown(table), flush=True)
        return 0

    return cli.run_entry_point(PROG, parser, argv, body)


if __name__ == "__main__":
    sys.exit(main())
