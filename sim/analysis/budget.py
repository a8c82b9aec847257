"""The nn against PD, PID, skyhook and LQR at an equal budget (issue 24): ``python -m sim.analysis.budget``.

The shipped network (``controllers.nn``, learning on line) spends a budget on each road: an RMS
suspension travel and an RMS actuator force. Each counterpart is tuned to the same budget by one
stated one-dimensional scan of a factor s on its configured gains (configs/default.yaml):

- pd: kp, kd times s; pid: kp, ki, kd times s; skyhook: c_sky times s;
- lqr: force_ref_n times s (the force's weight in the cost 1/s^2 times its own, so the optimal gain
  grows with s; the LQR stays the optimum of its cost). The cost's acceleration term holds the force
  down as well (R = qa D^2 + qf: F moves the body), so the gain stops growing once qf << qa D^2, and
  the LQR's force and travel saturate. Its gain K is stated, N/m, N s/m, N/m, N s/m on
  (deflection, body velocity, tyre deflection, wheel velocity).

The scan runs s over ``GRID`` (1e-3 to 1e2, ten a decade: the figures are not monotonic in s, PD's
travel on the bump has a minimum near s = 0.15), takes the first interval from the smallest s whose
ends fall on either side of the nn's figure (the smallest gains that spend the budget), and bisects it
in log s until the figure is matched to ``TOLERANCE`` (1 %) or ``MAX_BISECTIONS`` halvings pass. A
figure that no s of the grid reaches is said so, with the range the grid gives, and the grid's closest
run is shown. The grid is run only up to that first interval (the rest cannot change the answer), and a
run is made once for both budgets' scans. Every run is ``sim.suite.fast_episode`` (bit for bit
``python -m sim.run``'s) on configs/default.yaml: the 20 kN actuator, 1 kHz, 5 s; a tuned row is
``python -m sim.run --ctrl C --road R --set <its gains>``.

``--vehicle full_bus``: the same on the full bus, every controller at every corner (decoupled, the nn with
the full bus's own weights), the budget the worst corner's RMS travel and the largest corner RMS force, the
figures the worst seat's Wk RMS and VDV and the worst corner's travel, tyre load, overshoot and settling.
"""

from __future__ import annotations

import functools
import math
import sys
from dataclasses import dataclass

import numpy as np

from sim import cli
from sim.analysis.report import road_tables

PROG = "python -m sim.analysis.budget"
DURATION_S = 5.0
GRID = tuple(10.0 ** (k / 10.0) for k in range(-30, 21))  # 1e-3 .. 1e2, ten a decade
TOLERANCE = 0.01  # the matched figure within 1 % of the nn's
MAX_BISECTIONS = 30
BUDGETS = (("RMS travel", "rms_travel"), ("RMS force", "rms_force"))  # the worst station's, the largest
VEHICLES = ("quarter_bus", "full_bus")
COUNTERPARTS = ("pd", "pid", "skyhook", "lqr")
SCANNED = {"pd": "kp, kd x s", "pid": "kp, ki, kd x s", "skyhook": "c_sky x s", "lqr": "force_ref_n x s"}


def gain_overrides(controller: str, factor: float) -> list[str]:
    """The ``--set`` options of ``controller``'s configured gains scaled by ``factor`` (module text)."""
    from sim.config import load_config

    params = load_config(None).controllers[controller]
    if controller == "lqr":
        return [f"controllers.lqr.force_ref_n={params['force_ref_n'] * factor!r}"]
    keys = {"pd": ("kp", "kd"), "pid": ("kp", "ki", "kd"), "skyhook": ("c_sky",)}[controller]
    return [f"controllers.{controller}.{k}={params[k] * factor!r}" for k in keys]


def gains_text(controller: str, factor: float) -> str:
    """The gains a factor gives, as the table states them."""
    from sim.config import load_config

    config = load_config(None, gain_overrides(controller, factor))
    params = config.controllers[controller]
    if controller == "lqr":
        from controllers.lqr import LQRParams, lqr_gain

        k = lqr_gain(LQRParams(**params))
        return f"force_ref {params['force_ref_n']:.4g} N: K = " + ", ".join(f"{v:.4g}" for v in k)
    return ", ".join(f"{k} {v:.4g}" for k, v in params.items())


def run(controller: str, road: str, road_overrides=(), overrides=(), duration_s: float = DURATION_S,
        vehicle: str = "quarter_bus") -> dict | None:
    """The figures of one episode (default config), or None where it failed: on the bus the worst seat's Wk RMS
    and VDV, the worst corner's travel, tyre load, overshoot and settling, the largest corner RMS force
    (``sim.analysis.effective.comfort``); the quarter bus's own metrics on the quarter bus."""
    from sim.analysis.effective import comfort
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_episode
    from sim.suite.vehicles import vehicle_of

    config = load_config(None, [f"run.vehicle={vehicle}", f"run.road={road}", f"simulation.duration_s={duration_s!r}",
                                *road_overrides, *overrides])
    with np.errstate(all="ignore"):
        result = run_fast_episode(config, controller, road, None, vehicle=vehicle)
    if not result.ok:
        return None
    stations = vehicle_of(config).station_names
    m = result.metrics
    figures = comfort(m, stations)
    settling = [m[f"{s}_settling_time_s" if s else "settling_time_s"] for s in stations]
    figures["overshoot"] = max(m[f"{s}_overshoot_pct" if s else "overshoot_pct"] for s in stations)
    figures["settling"] = None if None in settling else max(settling)
    return figures


@dataclass(frozen=True)
class Match:
    """A scan's outcome: the factor and its run's metrics (reached False: the grid's closest run), the
    range of the figure over the grid where it was not reached (None where it was: the walk stopped at the
    first bracket), and how many distinct runs the scan needed."""

    reached: bool
    factor: float | None
    metrics: dict | None
    grid_range: tuple[float, float] | None
    runs: int


@functools.lru_cache(maxsize=None)
def _run_at(controller: str, road: str, road_overrides: tuple, factor: float, duration_s: float,
            vehicle: str) -> dict | None:
    """``run`` at ``factor`` times the configured gains, once per process: both budgets' scans of one
    controller walk the same grid, and a run is deterministic (bit for bit ``sim.run``'s)."""
    return run(controller, road, road_overrides, gain_overrides(controller, factor), duration_s, vehicle)


def scan(controller: str, road: str, metric: str, target: float, road_overrides=(),
         duration_s: float = DURATION_S, vehicle: str = "quarter_bus") -> Match:
    """The factor s of ``controller``'s gains whose run gives figure ``metric`` (a key of ``run``'s figures:
    ``rms_travel``, ``rms_force``) = ``target`` to ``TOLERANCE``.

    The grid is walked from its smallest s and run only as far as the first bracket: what lies past it
    cannot change the outcome (the first bracket is the answer), except where it is not reached, and
    then the whole grid is run for its range and its closest run."""
    road_overrides = tuple(road_overrides)
    used = set()

    def figure(s):
        used.add(s)
        m = _run_at(controller, road, road_overrides, s, duration_s, vehicle)
        return (m, float("nan") if m is None else m[metric])

    grid = []  # (s, metrics, figure), run in order as the walk needs them

    def at(k):
        while len(grid) <= k < len(GRID):
            grid.append((GRID[len(grid)], *figure(GRID[len(grid)])))
        return grid[k] if k < len(GRID) else (math.nan, None, math.nan)

    for k in range(len(GRID)):
        (s0, m0, v0), (s1, _, v1) = at(k), at(k + 1)
        if math.isfinite(v0) and abs(v0 / target - 1.0) <= TOLERANCE:
            return Match(True, s0, m0, None, len(used))
        if not (math.isfinite(v0) and math.isfinite(v1)) or (v0 - target) * (v1 - target) > 0:
            continue
        low, high, low_value = math.log(s0), math.log(s1), v0
        for _ in range(MAX_BISECTIONS):
            mid = 0.5 * (low + high)
            m, v = figure(math.exp(mid))
            if not math.isfinite(v):
                break
            if abs(v / target - 1.0) <= TOLERANCE:
                return Match(True, math.exp(mid), m, None, len(used))
            if (v - target) * (low_value - target) > 0:
                low, low_value = mid, v
            else:
                high = mid
        break  # the first bracket only: a later one would be another branch of the curve
    at(len(GRID) - 1)  # not reached: the whole grid, for its range and its closest run
    values = [v for _, _, v in grid if math.isfinite(v)]
    if not values:
        return Match(False, None, None, (math.nan, math.nan), len(used))
    s, m, _ = min((g for g in grid if math.isfinite(g[2])), key=lambda g: abs(g[2] - target))
    return Match(False, s, m, (min(values), max(values)), len(used))


HEADER = ["controller", "budget", "matched", "scan", "factor s", "gains", "RMS travel mm", "RMS force kN", "Wk RMS m/s2",
          "VDV m/s1.75", "peak travel mm", "RMS tyre load", "overshoot %", "settling s"]


def _figures(m: dict) -> list[str]:
    settling = m["settling"]
    return [f"{1e3 * m['rms_travel']:.2f}", f"{1e-3 * m['rms_force']:.2f}", f"{m['wk']:.3f}", f"{m['vdv']:.3f}",
            f"{1e3 * m['peak_travel']:.1f}", f"{m['tyre']:.3f}", f"{m['overshoot']:.1f}",
            "> 5" if settling is None else f"{settling:.3f}"]


def table(label: str, road: str, road_overrides, vehicle: str = "quarter_bus") -> str:
    def one(controller, overrides=()):
        return run(controller, road, road_overrides, overrides, vehicle=vehicle)

    nn = one("nn")
    lines = ["| " + " | ".join(HEADER) + " |", "|---|---|---|---|---:|---|" + "---:|" * 8]

    def row(cells):
        lines.append("| " + " | ".join(cells) + " |")

    from sim.config import load_config

    kp = load_config(None).controllers["nn"]["kp"]
    row(["nn (shipped)", "-", "-", "-", "-", f"kp {kp:.4g} + the network"] + _figures(nn))
    row(["passive", "-", "-", "-", "-", "-"] + _figures(one("passive")))
    for name in COUNTERPARTS:
        row([name, "configured gains", "-", SCANNED[name], "1", gains_text(name, 1.0)] + _figures(one(name)))
    for budget, metric in BUDGETS:
        for name in COUNTERPARTS:
            match = scan(name, road, metric, nn[metric], road_overrides, vehicle=vehicle)
            if match.reached:
                row([name, f"nn's {budget}", "yes (1 %)", SCANNED[name], f"{match.factor:.4g}",
                     gains_text(name, match.factor)] + _figures(match.metrics))
            else:
                unit, scale = ("mm", 1e3) if metric == "rms_travel" else ("kN", 1e-3)
                low, high = (scale * v for v in match.grid_range)
                row([name, f"nn's {budget}", f"no: s in [1e-3, 1e2] gives {low:.3g} to {high:.3g} {unit}; the closest",
                     SCANNED[name], f"{match.factor:.4g}", gains_text(name, match.factor)] + _figures(match.metrics))
    return f"**{vehicle}, {label}, {DURATION_S:g} s**\n\n" + "\n".join(lines)


def main(argv=None) -> int:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--vehicle", choices=VEHICLES, default="quarter_bus", help="which vehicle (default quarter_bus)")
    return road_tables(parser, argv, lambda args: (args.vehicle,),
                       lambda vehicle, label, road, overrides: table(label, road, overrides, vehicle))


if __name__ == "__main__":
    sys.exit(main())
