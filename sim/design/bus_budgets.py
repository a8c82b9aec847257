"""Equal-budget verdicts of the half and full bus on ISO classes B, C and D at 10, 20 and 30 m/s.

The quarter bus's table (``sim.design.budgets``) on the bus: every family that applies there, each
decoupled one with the same gains at every corner (as ``sim.design.bus`` builds it), and the coupled
ones the bus's study has (``full_lqr``, ``modal_skyhook``), evaluated exactly on the coherent two-track
ISO road by ``sim.design.bus.BusContext.evaluate`` (the worst seat's Wk, the worst corner's RMS
travel, tyre load ratio and force), kept when both loops are stable and the default 3-sigma
constraints hold at every corner (``budgets.feasible_mask``), and each family's best Wk printed at
the quarter bus's budgets, and at the passive bus's travel and tyre load both (the issue's budget).

The classes of one speed differ only by the level of the spectrum: Gd(n0) of class B, C and D is
4, 16 and 64 times class A's, so every RMS of a linear loop is 2, 4 and 8 times its class-A value.
``evaluate`` integrates each speed once, on class A, and scales by those powers of two, which are
exact in floating point (tests/test_design_bus_budgets.py holds the nine roads to ``BusContext.evaluate``
on each road to 1e-12). The grids are coarser than the quarter bus's (``BUS_GRIDS``: a full-bus design
costs ~3 ms a speed against the quarter bus's 0.3 ms): a grid's best is an upper bound on the family's
optimum.

``--sampled`` evaluates every design on the 1 kHz sampled loop instead (``sim.design.bus_sampled``: the digital Wk,
a solve per frequency, about twice the continuous form's time), the loop the simulator runs.
"""

from __future__ import annotations

import itertools

import numpy as np

from sim.design.budgets import FORCES_N, GRIDS, OBJECTIVES, ROADS, best_within, feasible_mask, log_grid
from sim.errors import ConfigError

CLASS_SCALE = {c: 2.0 ** k for k, c in enumerate("ABCDEFGH")}  # RMS over class A's: sqrt(4^k)

BUS_GRIDS = {  # every decoupled family at every corner with one gain set; 2-4 points a decade (module text)
    "passive": GRIDS["passive"],
    "skyhook": GRIDS["skyhook"],
    "hybrid": {"c_sky": log_grid(100.0, 1e6, 4), "c_ground": log_grid(100.0, 1e5, 4)},
    "pd": {"kp": log_grid(100.0, 1e6, 4), "kd": log_grid(100.0, 1e6, 4)},
    "pid": {"kp": log_grid(100.0, 1e6, 3), "ki": log_grid(100.0, 1e6, 3), "kd": log_grid(100.0, 1e6, 3)},
    "lqr": {"travel_ref_m": log_grid(1e-3, 1.0, 2), "tyre_ref_m": log_grid(1e-4, 0.1, 2),
            "force_ref_n": log_grid(100.0, 1e5, 2)},
    "full_lqr": {"travel_ref_m": log_grid(1e-3, 1.0, 2), "tyre_ref_m": log_grid(1e-4, 0.1, 2),
                 "force_ref_n": log_grid(100.0, 1e5, 2)},
    # the modes' gains over the per-corner skyhook's 1e2-1e6 N s/m times their sum of lever^2 (4, 36, 4.4 m^2 on
    # the full bus, rounded to a decade's start); k_roll keeps the config's 0 (a log grid has no zero)
    "modal_skyhook": {"c_heave": log_grid(400.0, 4e6, 2), "c_pitch": log_grid(4e3, 4e7, 2),
                      "c_roll": log_grid(400.0, 4e6, 2)},
}
BUS_VEHICLES = ("half_bus", "full_bus")


def bus_grids(vehicle: str) -> dict[str, dict[str, list[float]]]:
    """The grids of ``vehicle`` (the half bus has no roll: modal skyhook's c_roll left out)."""
    if vehicle == "full_bus":
        return BUS_GRIDS
    return {**BUS_GRIDS, "modal_skyhook": {k: v for k, v in BUS_GRIDS["modal_skyhook"].items() if k != "c_roll"}}


def check_families(vehicle: str, names) -> tuple[str, ...]:
    """``names`` if every one has a grid on ``vehicle``; else ConfigError, one line."""
    grids = bus_grids(vehicle) if vehicle in BUS_VEHICLES else GRIDS
    for name in names:
        if name not in grids:
            raise ConfigError(f"--families {name!r}: has no grid on the {vehicle}; allowed: {', '.join(grids)}")
    return tuple(names)


def evaluate(context, family: str, values: dict, roads=ROADS, sampled: bool = False) -> np.ndarray | None:
    """(roads, ``OBJECTIVES``) RMS of one bus design on ``roads`` ((class, speed) pairs), or None when its
    continuous or its 1 kHz loop is unstable: each speed integrated once on class A and scaled (module text); the
    continuous loop's values, or the 1 kHz loop's (``sampled``: ``sim.design.bus_sampled``)."""
    from sim.design.exact import Road
    from sim.design.families import FAMILIES

    speeds = tuple(dict.fromkeys(speed for _, speed in roads))
    rows = context.evaluate(FAMILIES[family], values, [Road("A", speed) for speed in speeds], OBJECTIVES, sampled)
    if rows is None:
        return None
    base = {speed: np.array([row[o] for o in OBJECTIVES]) for speed, row in zip(speeds, rows)}
    return np.array([CLASS_SCALE[c] * base[speed] for c, speed in roads])


def grid_rms(context, family: str, grid: dict, roads=ROADS, sampled: bool = False) -> tuple[list[dict], np.ndarray]:
    """(values, rms): every stable design of ``family``'s grid (its config's other values kept) and its
    (designs, roads, objectives) RMS (``sampled``: the 1 kHz loop's)."""
    from sim.design.families import FAMILIES

    base = FAMILIES[family].defaults(context.config)
    kept, out = [], []
    for point in itertools.product(*grid.values()):
        values = {**base, **dict(zip(grid, point))}
        rms = evaluate(context, family, values, roads, sampled)
        if rms is not None:
            kept.append(values), out.append(rms)
    return kept, np.array(out).reshape(len(out), len(roads), len(OBJECTIVES))


COLUMNS = ("at passive travel", "at passive travel and tyre load", "at PID travel", "RMS force <= 1 kN",
           "RMS force <= 2 kN", "RMS force <= 5 kN")


def budget_limits(passive: np.ndarray, pid: np.ndarray) -> list[tuple[tuple[int, float], ...]]:
    """Each column's (objective column, RMS limit) pairs on one road, from the passive bus's and the PID's RMS."""
    return ([((1, passive[1]),), ((1, passive[1]), (2, passive[2])), ((1, pid[1]),)]
            + [((3, force),) for force in FORCES_N])


def table(config, vehicle: str, families=None, sampled: bool = False) -> str:
    """The nine-road table of ``vehicle`` (module text); ``sampled``: every value the 1 kHz loop's."""
    from sim.design.bus import BusContext
    from sim.design.families import FAMILIES

    context = BusContext.of(config, vehicle)
    passive = evaluate(context, "passive", FAMILIES["passive"].defaults(config), sampled=sampled)
    pid = evaluate(context, "pid", FAMILIES["pid"].defaults(config), sampled=sampled)
    grids = bus_grids(vehicle)
    results = {}
    for family in families or grids:
        _, rms = grid_rms(context, family, grids[family], sampled=sampled)
        results[family] = (rms, feasible_mask(rms, config))
    loop = "; every design on the 1 kHz sampled loop" if sampled else ""
    lines = [f"Best Wk RMS body acceleration (m/s^2) of the {vehicle}'s worst seat, each family's feasible grid designs "
             f"at each budget (the worst corner's travel, tyre load and force{loop}); '-': none feasible within it",
             "",
             "| road | family | " + " | ".join(COLUMNS) + " |", "|---|---|" + "---|" * len(COLUMNS)]
    for k, (road_class, speed) in enumerate(ROADS):
        label = f"{road_class} {speed:g} m/s"
        lines.append(f"| {label} | (passive bus Wk {passive[k, 0]:.4g}, travel {passive[k, 1]:.4g} m, tyre load "
                     f"{passive[k, 2]:.4g}; paper's PID Wk {pid[k, 0]:.4g}, travel {pid[k, 1]:.3g} m, tyre load "
                     f"{pid[k, 2]:.4g}, force {pid[k, 3]:.4g} N) |" + " |" * len(COLUMNS))
        for family, (rms, ok) in results.items():
            best = [best_within(rms[:, k], ok[:, k], limits) for limits in budget_limits(passive[k], pid[k])]
            lines.append(f"| {label} | {family} | " + " | ".join("-" if b is None else f"{rms[b, k, 0]:.4g}"
                                                                for b in best) + " |")
    return "\n".join(lines)
