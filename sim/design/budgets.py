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


def _log(low: float, high: float, per_decade: int) -> list[float]:
    return list(np.geomspace(low, high, int(round(math.log10(high / low) * per_decade)) + 1))


GRIDS = {
    "passive": {"c1": _log(100.0, 1e5, 8), "k1": _log(1e4, 4e5, 8)},
    "skyhook": {"c_sky": _log(100.0, 1e6, 24)},
    "hybrid": {"c_sky": _log(100.0, 1e6, 8), "c_ground": _log(100.0, 1e5, 8)},
    "pd": {"kp": _log(100.0, 1e6, 8), "kd": _log(100.0, 1e6, 8)},
    "pid": {"kp": _log(100.0, 1e6, 4), "ki": _log(100.0, 1e6, 4), "kd": _log(100.0, 1e6, 4)},
    "lqr": {"travel_ref_m": _log(1e-3, 1.0, 4), "tyre_ref_m": _log(1e-4, 0.1, 3), "force_ref_n": _log(100.0, 1e5, 4)},
}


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
            budgets = [(1, passive[k, 1]), (1, pid[k, 1])] + [(3, force) for force in FORCES_N]
            for column, limit in budgets:
                chosen = ok[:, k] & (rms[:, k, column] <= limit * (1 + 1e-12))
                cells.append(f"{rms[chosen, k, 0].min():.4g}" if chosen.any() else "-")
            lines.append(f"| {label} | {family} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> int:
    from sim.config import load_config

    print(table(load_config()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
