"""Equal-budget verdicts on ISO classes B, C and D at 10, 20 and 30 m/s (the quarter bus).

For every family a log grid of its gains (``GRIDS``) is evaluated exactly (``sim.design.exact``; one
closed loop per design, its band integral on each road), the designs kept that are stable (the
continuous and the 1 kHz sampled loop) and meet the default 3-sigma constraints on that road
(travel within the rattle space, dynamic tyre load below the static load, force within the actuator
limit). Printed per road: the passive bus's and the paper's PID's own Wk RMS body acceleration, and
each family's best Wk at no more than the passive bus's RMS travel, the PID's RMS travel, and an
RMS force of 1, 2 and 5 kN. A grid's best is an upper bound on the family's optimum (the grid's
resolution: a factor 10^(1/8) per gain for the one- and two-gain families, coarser for PID and LQR).

    python -m sim.design.budgets
    python -m sim.design.budgets --readme
    python -m sim.design.budgets --vehicle full_bus [--families skyhook,lqr] [--simulate | --sampled]
    python -m sim.design.budgets [--vehicle full_bus] --simulate --nine-roads

``--vehicle half_bus`` / ``full_bus`` prints the bus's nine-road table (``sim.design.bus_budgets``; ``--sampled``:
every design on the 1 kHz sampled loop);
``--simulate`` the paper's PID, the NN as shipped and each family's grid best on ISO C at 20 m/s in MuJoCo
(``sim.design.budget_verify``); with ``--nine-roads`` the NN on all nine roads beside the PID's exact values and each
family's grid best at the NN's travel (``sim.design.nn_roads``); ``--families`` limits any of these to some
families of the vehicle's grids.

``--readme`` prints README's compact table instead: ISO C at 20 m/s, the quarter bus and the full bus
(``sim.design.bus``: the worst seat's Wk, the worst corner's travel, tyre load and force, the coherent
two-track road), each family's best Wk at no more than the passive bus's RMS travel and RMS tyre load
(both), and at an RMS force of at most 1 kN; the full bus adds ``full_lqr`` (``FULL_GRIDS``).
"""

from __future__ import annotations

import itertools
import math
import os
import sys

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):  # small matrices: one thread
    os.environ.setdefault(_name, "1")

import numpy as np  # noqa: E402

ROADS = tuple((road_class, speed) for road_class in "BCD" for speed in (10.0, 20.0, 30.0))
FORCES_N = (1000.0, 2000.0, 5000.0)
OBJECTIVES = ("wk_rms_body_acc_m_s2", "rms_suspension_travel_m", "rms_tyre_load_ratio", "rms_force_n")


def log_grid(low: float, high: float, per_decade: int) -> list[float]:
    """``per_decade`` log-spaced values a decade from ``low`` to ``high``, both included."""
    return list(np.geomspace(low, high, int(round(math.log10(high / low) * per_decade)) + 1))


GRIDS = {
    "passive": {"c1": log_grid(100.0, 1e5, 8), "k1": log_grid(1e4, 4e5, 8)},
    "skyhook": {"c_sky": log_grid(100.0, 1e6, 24)},
    "hybrid": {"c_sky": log_grid(100.0, 1e6, 8), "c_ground": log_grid(100.0, 1e5, 8)},
    "pd": {"kp": log_grid(100.0, 1e6, 8), "kd": log_grid(100.0, 1e6, 8)},
    "pid": {"kp": log_grid(100.0, 1e6, 4), "ki": log_grid(100.0, 1e6, 4), "kd": log_grid(100.0, 1e6, 4)},
    "lqr": {"travel_ref_m": log_grid(1e-3, 1.0, 4), "tyre_ref_m": log_grid(1e-4, 0.1, 3), "force_ref_n": log_grid(100.0, 1e5, 4)},
}


FULL_GRIDS = {"full_lqr": GRIDS["lqr"]}  # the whole-vehicle LQR: the per-corner LQR's references
README_FORCE_N = 1000.0


def _roads():
    from sim.design.exact import Road

    return [Road(c, v) for c, v in ROADS]


def evaluate(context, family: str, values: dict, roads) -> np.ndarray | None:
    """(roads, objectives) RMS of one design, or None when a loop is unstable."""
    from sim.analysis import frequency as fr
    from sim.design import exact as ex
    from sim.design.families import FAMILIES

    spec = FAMILIES[family]
    plant, form = context.design(spec, values)
    loop = ex.closed_loop(plant, form, context.static_load_n, OBJECTIVES)
    if np.max(np.linalg.eigvals(loop.a).real) >= 0.0:
        return None
    if not fr.sampled_loop_stable(plant, context.design(spec, values, sampled=True)[1]):
        return None
    return np.sqrt(np.maximum([ex.road_mean_squares(loop, road) for road in roads], 0.0))


def feasible_mask(rms: np.ndarray, config) -> np.ndarray:
    """(designs, roads): the default 3-sigma constraints met (rms: designs x roads x objectives)."""
    travel = min(config.nonlinear.compression_travel_m, config.nonlinear.rebound_travel_m)
    ok = (3 * rms[..., 1] <= travel) & (3 * rms[..., 2] <= 1.0)
    if config.actuator.force_limit_n is not None:
        ok &= 3 * rms[..., 3] <= config.actuator.force_limit_n
    return ok


def best_within(rms: np.ndarray, ok: np.ndarray, limits) -> int | None:
    """The index of the lowest Wk (column 0) among the designs ``ok`` marks feasible whose every
    (column, limit) of ``limits`` holds, RMS <= limit (1e-12 relative slack: a limit that is a design's
    own value admits it); None when none does. rms: (designs, objectives)."""
    chosen = ok.copy()
    for column, limit in limits:
        chosen &= rms[:, column] <= limit * (1 + 1e-12)
    if not chosen.any():
        return None
    return int(np.flatnonzero(chosen)[np.argmin(rms[chosen, 0])])


def table(config) -> str:
    from sim.design.families import FAMILIES, Context

    context = Context.of(config)
    roads = _roads()
    passive = evaluate(context, "passive", FAMILIES["passive"].defaults(config), roads)
    pid = evaluate(context, "pid", FAMILIES["pid"].defaults(config), roads)
    best = {}
    for family, grid in GRIDS.items():
        base = FAMILIES[family].defaults(config)
        results = [evaluate(context, family, {**base, **dict(zip(grid, point))}, roads)
                   for point in itertools.product(*grid.values())]
        rms = np.array([r for r in results if r is not None])  # designs x roads x objectives
        ok = feasible_mask(rms, config)
        best[family] = (rms, ok)
    lines = ["Best Wk RMS body acceleration (m/s^2) of each family's feasible grid designs at each budget; "
             "'-': none feasible within it", "",
             "| road | family | at passive travel | at PID travel | RMS force <= 1 kN | RMS force <= 2 kN "
             "| RMS force <= 5 kN |", "|---|---|---|---|---|---|---|"]
    for k, road in enumerate(roads):
        label = f"{road.road_class} {road.speed_m_s:g} m/s"
        lines.append(f"| {label} | (passive bus Wk {passive[k, 0]:.4g}, travel {passive[k, 1]:.4g} m; paper's PID Wk "
                     f"{pid[k, 0]:.4g}, travel {pid[k, 1]:.3g} m) | | | | | |")
        for family, (rms, ok) in best.items():
            cells = []
            budgets = [((1, passive[k, 1]),), ((1, pid[k, 1]),)] + [((3, force),) for force in FORCES_N]
            for limits in budgets:
                best_k = best_within(rms[:, k], ok[:, k], limits)
                cells.append("-" if best_k is None else f"{rms[best_k, k, 0]:.4g}")
            lines.append(f"| {label} | {family} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def grid_rms(context, family: str, grid: dict, config, road) -> tuple[list[dict], np.ndarray]:
    """(values, rms): ``family``'s stable grid designs and their (designs, objectives) RMS on ``road`` (the
    quarter bus's ``evaluate``, or a ``BusContext``'s own, which checks both loops' stability too)."""
    from sim.design.families import FAMILIES, Context

    base = FAMILIES[family].defaults(config)
    kept, out = [], []
    for point in itertools.product(*grid.values()):
        values = {**base, **dict(zip(grid, point))}
        if isinstance(context, Context):
            rms = evaluate(context, family, values, [road])
            rms = None if rms is None else rms[0]
        else:
            rms = context.evaluate(FAMILIES[family], values, [road], OBJECTIVES)
            rms = None if rms is None else np.array([rms[0][o] for o in OBJECTIVES])
        if rms is not None:
            kept.append(values), out.append(rms)
    return kept, np.array(out)


def readme_table(config) -> str:
    """README's table (module text)."""
    from sim.design.bus import BusContext
    from sim.design.exact import Road
    from sim.design.families import Context

    road = Road("C", 20.0)
    columns, cells = [], {}
    for vehicle, context in (("quarter bus", Context.of(config)), ("full bus", BusContext.of(config, "full_bus"))):
        passive = grid_rms(context, "passive", {}, config, road)[1][0]
        cells[("passive bus (Table 1)", vehicle)] = (f"{passive[0]:.3g}", f"{passive[0]:.3g}")
        grids = {**GRIDS, **(FULL_GRIDS if vehicle == "full bus" else {})}
        for family, grid in grids.items():
            _, rms = grid_rms(context, family, grid, config, road)
            ok = feasible_mask(rms, config)
            at_passive = ok & (rms[:, 1] <= passive[1] * (1 + 1e-12)) & (rms[:, 2] <= passive[2] * (1 + 1e-12))
            at_force = ok & (rms[:, 3] <= README_FORCE_N)
            cells[(family, vehicle)] = tuple(f"{rms[m, 0].min():.3g}" if m.any() else "-" for m in (at_passive, at_force))
        columns.append(vehicle)
    lines = [f"Best Wk RMS body acceleration (m/s^2; the bus: its worst seat) of each family's feasible grid designs, "
             f"ISO C at 20 m/s ('-': none; 'n/a': no such family)", "",
             "| family | " + " | ".join(f"{v}: at passive travel and tyre load | {v}: RMS force <= "
                                        f"{README_FORCE_N / 1000:g} kN" for v in columns) + " |",
             "|---|" + "---|---|" * len(columns)]
    for family in ("passive bus (Table 1)", *GRIDS, *FULL_GRIDS):
        row = [cells.get((family, v), ("n/a", "n/a")) for v in columns]
        lines.append(f"| {family} | " + " | ".join(f"{a} | {b}" for a, b in row) + " |")
    return "\n".join(lines)


PROG = "python -m sim.design.budgets"


def build_parser():
    from sim import cli

    parser = cli.ArgumentParser(prog=PROG, description="Equal-budget verdicts on ISO B, C and D at 10, 20, 30 m/s.")
    parser.add_argument("--vehicle", choices=("quarter_bus", "half_bus", "full_bus"), default="quarter_bus",
                        help="the bus: sim.design.bus_budgets (default: the quarter bus)")
    parser.add_argument("--families", help="comma-separated families of the vehicle's grids (default: all)")
    parser.add_argument("--simulate", action="store_true",
                        help="instead: the NN as shipped and each family's grid best on ISO C at 20 m/s, simulated "
                             "in MuJoCo (sim.design.budget_verify)")
    parser.add_argument("--nine-roads", action="store_true",
                        help="with --simulate: the NN on all nine roads, each family's grid best at its travel "
                             "(sim.design.nn_roads)")
    parser.add_argument("--readme", action="store_true", help="README's table: ISO C at 20 m/s, quarter and full bus")
    parser.add_argument("--sampled", action="store_true",
                        help="the bus's nine-road table with every design on the 1 kHz sampled loop (sim.design.bus_sampled)")
    return parser


def _run(args) -> int:
    from sim.config import load_config
    from sim.design import budget_verify, bus_budgets, nn_roads
    from sim.errors import ConfigError

    if args.readme and (args.vehicle != "quarter_bus" or args.families or args.simulate or args.sampled):
        raise ConfigError("--readme: prints the quarter and the full bus's README table; it takes no other option")
    if args.sampled and (args.vehicle == "quarter_bus" or args.simulate):
        raise ConfigError("--sampled: the bus's nine-road table on the 1 kHz loop; it takes --vehicle half_bus or "
                          "full_bus (and --families), not --simulate (whose verification is the sampled loop's already)")
    if args.nine_roads and not args.simulate:
        raise ConfigError("--nine-roads: places the simulated NN on the nine roads; it takes --simulate")
    families = None
    if args.families is not None:
        families = bus_budgets.check_families(args.vehicle, [f for f in args.families.split(",") if f] or [""])
    config = load_config()
    if args.readme:
        print(readme_table(config))
    elif args.simulate and args.nine_roads:
        print(nn_roads.report(args.vehicle, families))  # a failed run: RunsFailedError, one line and exit 1
    elif args.simulate:
        print(budget_verify.report(args.vehicle, families))
    elif args.vehicle == "quarter_bus" and families is None:
        print(table(config))
    elif args.vehicle == "quarter_bus":
        raise ConfigError("--families: takes --simulate or a bus (--vehicle half_bus, full_bus); the quarter bus's "
                          "table has every family")
    else:
        print(bus_budgets.table(config, args.vehicle, families, args.sampled))
    return 0


def main(argv=None) -> int:
    from sim import cli

    return cli.run_entry_point(PROG, build_parser(), sys.argv[1:] if argv is None else argv, _run)


if __name__ == "__main__":
    sys.exit(main())
