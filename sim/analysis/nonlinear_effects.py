"""What the nonlinear plant changes (issue 14 item 7): ``python -m sim.analysis.nonlinear_effects``.

Every quarter-bus controller on the paper's 0.1 m step, the 0.08 m x 3 m bump at 10 m/s and ISO 8608
class D at 10 m/s, on ``configs/realistic.yaml`` (the tyre lifts off, the travel ends in stops, the
hardening spring and the asymmetric damper; the 20 kN actuator with its lag and the noisy sensors),
then the same roads with the semi-active damper (``configs/semi_active.yaml``), then the full bus on
the pothole and the step: per wheel, the flights (count, airborne time), the stop hits and the peak
stop force, and beside them the travel, the comfort and the tyre force. Each episode is
``sim.suite.fast_episode`` (bit for bit ``python -m sim.run``'s); the tables print as markdown.
"""

from __future__ import annotations

import argparse
import sys

from sim import cli
from sim.analysis.report import pipe_table

PROG = "python -m sim.analysis.nonlinear_effects"
QUARTER = ("passive", "p", "pi", "pd", "pid", "nn", "skyhook", "groundhook", "hybrid", "lqr", "rl", "preview_lqr",
           "sa_skyhook", "sa_skyhook_onoff", "sa_groundhook", "sa_groundhook_onoff", "sa_hybrid", "sa_hybrid_onoff")
# Through the damper: the soft damper (passive: c_min), the laws written for it, and the PID family and the
# NN, whose requests it clips (a law that asks to push gets c_min).
SEMI_ACTIVE = ("passive", "pd", "pid", "nn", "skyhook", "sa_skyhook", "sa_skyhook_onoff", "sa_groundhook",
               "sa_groundhook_onoff", "sa_hybrid", "sa_hybrid_onoff")
ROADS = (("step 0.1 m", "step", 5.0, ()), ("bump 0.08 m, 10 m/s", "bump", 5.0, ()),
         ("ISO D, 10 m/s", "iso", 60.0, ("roads.iso.road_class=D", "roads.iso.speed_m_s=10")))
BUS_ROADS = (("pothole 0.05 m, 10 m/s", "pothole", 5.0), ("step 0.1 m", "step", 5.0))
BUS_CONTROLLERS = ("passive", "pd", "pid", "nn", "skyhook", "sa_skyhook", "lqr", "modal_skyhook", "full_lqr")
BUS_SEMI_ACTIVE = ("passive", "pd", "skyhook", "sa_skyhook", "sa_skyhook_onoff", "sa_hybrid", "sa_hybrid_onoff")


def _quarter_row(name: str, metrics: dict) -> list[str]:
    return [name, f"{metrics['airborne_count']:.0f}", f"{metrics['airborne_time_s']:.3f}",
            f"{metrics['stop_hits']:.0f}", f"{metrics['peak_stop_force_n']:,.0f}",
            f"{1000 * metrics['peak_deflection_m']:.1f}", _settling(metrics.get("settling_time_s")),
            f"{metrics['wk_rms_body_acc_m_s2']:.3f}",
            f"{metrics['peak_dynamic_tyre_force_n']:,.0f}", f"{metrics['peak_force_n']:,.0f}"]


def _settling(value) -> str:
    return "not settled" if value is None else f"{value:.2f}"  # the ISO road's 2 % band means nothing


QUARTER_HEADER = ["controller", "flights", "airborne s", "stop hits", "peak stop N", "peak travel mm",
                  "settling s", "Wk RMS acc m/s2", "peak dyn. tyre N", "peak F N"]


def quarter_tables(config_path: str, names, seeds: int) -> str:
    from sim.benchmark import CONTROLLER_OVERRIDES  # a controller that needs a sensor on (preview_lqr)
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_episode

    parts = []
    for label, road, duration, overrides in ROADS:
        rows = []
        for name in names:
            config = load_config(config_path, [*overrides, *CONTROLLER_OVERRIDES.get(name, ()),
                                               f"simulation.duration_s={duration!r}"])
            runs = [run_fast_episode(config, name, road, seed=seed) for seed in range(seeds if road == "iso" else 1)]
            failed = [r for r in runs if not r.ok]
            if failed:
                rows.append([name, *(["failed"] + ["-"] * (len(QUARTER_HEADER) - 2))])
                continue
            if len(runs) == 1:
                row = _quarter_row(name, runs[0].metrics)
            else:  # the seeds' mean of each figure (the counts too)
                mean = {key: sum(r.metrics[key] for r in runs) / len(runs) for key in runs[0].metrics
                        if all(r.metrics[key] is not None for r in runs)}
                row = _quarter_row(name, mean)
                row[1], row[3] = f"{mean['airborne_count']:.1f}", f"{mean['stop_hits']:.1f}"
            if road == "iso":
                row[6] = "-"  # a random road has no settling
            rows.append(row)
        seeds_text = f", seeds 0..{seeds - 1} (means)" if road == "iso" else ""
        command = f"{config_path}, {duration:g} s{seeds_text}"
        parts.append(f"**{label}** ({command})\n\n" + "\n".join(pipe_table(QUARTER_HEADER, rows)))
    return "\n\n".join(parts)


def bus_tables(config_path: str, names) -> str:
    from models.bus import CORNERS
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_bus_episode

    corners = CORNERS["full_bus"]
    header = ["controller", *(f"{c} flights (s)" for c in corners), *(f"{c} hits (peak N)" for c in corners),
              "peak travel mm (worst)"]
    parts = []
    for label, road, duration in BUS_ROADS:
        config = load_config(config_path, ["run.vehicle=full_bus", f"run.road={road}",
                                           f"simulation.duration_s={duration!r}"])
        rows = []
        for name in names:
            result = run_fast_bus_episode(config, name, road)
            if not result.ok:
                rows.append([name, *(["failed"] + ["-"] * (len(header) - 2))])
                continue
            m = result.metrics
            rows.append([name, *(f"{m[f'{c}_airborne_count']:.0f} ({m[f'{c}_airborne_time_s']:.3f})" for c in corners),
                         *(f"{m[f'{c}_stop_hits']:.0f} ({m[f'{c}_peak_stop_force_n']:,.0f})" for c in corners),
                         f"{1000 * max(m[f'{c}_peak_deflection_m'] for c in corners):.1f}"])
        parts.append(f"**full bus, {label}** ({config_path}, {duration:g} s)\n\n" + "\n".join(pipe_table(header, rows)))
    return "\n\n".join(parts)


def main(argv=None) -> int:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3, metavar="N", help="ISO road: seeds 0 .. N-1 (default 3)")
    parser.add_argument("--part", choices=("quarter", "semi_active", "bus", "all"), default="all",
                        help="which tables (default all)")
    args, code = parser.parse_or_exit_code(argv)
    if args is None:
        return code
    if not 1 <= args.seeds <= 20:
        print(f"{PROG}: --seeds: {args.seeds!r} must be in 1..20", file=sys.stderr)
        return 2
    if args.part in ("quarter", "all"):
        print("## Quarter bus, realistic plant\n\n" + quarter_tables("configs/realistic.yaml", QUARTER, args.seeds),
              flush=True)
    if args.part in ("semi_active", "all"):
        print("\n## Quarter bus, realistic plant with the semi-active damper\n\n"
              + quarter_tables("configs/semi_active.yaml", SEMI_ACTIVE, args.seeds), flush=True)
    if args.part in ("bus", "all"):
        print("\n## Full bus, realistic plant\n\n" + bus_tables("configs/realistic.yaml", BUS_CONTROLLERS), flush=True)
        print("\n## Full bus, realistic plant with the semi-active damper\n\n"
              + bus_tables("configs/semi_active.yaml", BUS_SEMI_ACTIVE), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
