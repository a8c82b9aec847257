"""``python -m sim.compare``: the paper's comparison (Figs. 4-7) and its claims, checked by the numbers.

``--vehicle half_bus|full_bus`` makes the same comparison on the bus, each controller at every wheel
station (decoupled), with the bus's own rows: ``nn-quarter`` (the quarter bus's weights at every corner,
learning, the default before the bus had its own) and ``nn_coupled`` (one network for the whole bus),
and the bus's figures: a claim's overshoot and settling are the worst corner's, beside RMS heave and
pitch acceleration (roll on the full bus) and the worst seat's Wk-weighted RMS acceleration.

For the paper's plant with an unlimited actuator (``configs/paper.yaml``) and
with the 20 kN actuator of ``configs/default.yaml``, runs on the same road:
``nn`` (the stabilised default of ``controllers.nn`` with the shipped
weights, learning on line), ``nn-frozen`` (the same weights, not learning), ``nn-table2`` (``controllers.nn`` of configs/paper.yaml: Table 2 as
published, learning from its initial weights), PI, PD, PID and passive.

Writes into ``--out DIR`` (default ``runs/compare``): ``compare_paper.png`` and
``compare_default.png`` (Y1 - Y2 against time for every controller on the same
axes, as in Figs. 4-7, with body acceleration and actuator force beneath), and
``comparison.md``: per controller its overshoot, settling time, peak body
acceleration and peak force next to what the paper claims, with a verdict per
claim; then the robustness table (m1, k1, c1 each +/-20 % and m1 +40 %, the
network's weights trained on the nominal plant; on the bus m1 is the body, ``bus.mass_kg`` and its
inertias scaled together, and k1, c1 every corner's).
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import pathlib
import sys

from sim import cli, outputs
from sim.errors import UserError

PROG = "python -m sim.compare"
PAPER_CONFIG = pathlib.Path(str(importlib.resources.files("configs") / "paper.yaml"))  # package data
TABLE_CONTROLLERS = ("nn", "nn-frozen", "nn-table2", "pi", "pd", "pid", "passive")
ROBUST_CONTROLLERS = ("nn", "pi", "pd", "pid")
BUS_CONTROLLERS = ("nn-quarter", "nn_coupled", "nn_coupled-quarter")  # the bus's rows beside TABLE_CONTROLLERS
QUARTER_WEIGHTS = "controllers/weights/nn_default.pt"  # the quarter bus's shipped nn weights
PLANT_CHANGES = (("nominal", {}), ("m1 +20 %", {"m1": 1.2}), ("m1 -20 %", {"m1": 0.8}),
                 ("k1 +20 %", {"k1": 1.2}), ("k1 -20 %", {"k1": 0.8}), ("c1 +20 %", {"c1": 1.2}),
                 ("c1 -20 %", {"c1": 0.8}), ("m1 +40 % (loaded)", {"m1": 1.4}))

# What Section 4 says of each controller: (overshoot test, settling test, the paper's words).
# Settling time None means not settled within the episode, which counts as "long".
CLAIMS = {
    "nn": (lambda o: o < 1.0, lambda s: s is not None and s < 1.0, "overshoot < 1 %, settling < 1 s"),
    "pi": (lambda o: o < 2.0, lambda s: s is not None and s < 1.5, "overshoot < 2 %, settling < 1.5 s"),
    "pd": (lambda o: o > 10.0, lambda s: s is None or s > 1.5, "overshoot > 10 %, settling long, unsteady"),
    "pid": (lambda o: o > 5.0, lambda s: s is None or s > 3.0, "overshoot > 5 %, settling > 3 s"),
}
CLAIMS.update(dict.fromkeys(("nn-table2", "nn-frozen", "nn-quarter", "nn_coupled", "nn_coupled-quarter"), CLAIMS["nn"]))


def build_parser() -> cli.ArgumentParser:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--vehicle", default="quarter_bus",
                        help="quarter_bus | half_bus | full_bus (default: quarter_bus)")
    parser.add_argument("--road", default="step", help="road task: step | bump | ... of the vehicle (default: step, "
                                                       "as the paper)")
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("runs") / "compare", metavar="DIR")
    parser.add_argument("--duration", type=float, metavar="S", help="episode length in s (default 5, as Figs. 4-7)")
    parser.add_argument("--seed", type=cli.seed, default=0, metavar="N", help="episode seed")
    parser.add_argument("--weights", metavar="FILE", help="weights of the nn controller (default: the shipped ones)")
    parser.add_argument("--no-robustness", action="store_true", help="skip the robustness table")
    parser.add_argument("--ctrl", action="append", default=[], metavar="NAME",
                        help="also run this controller (e.g. a plugin's) in the figures and the claims table "
                             "(repeatable)")
    parser.add_argument("--plugin", action="append", default=[], metavar="MODULE|FILE.py",
                        help="import a module that registers your own controller (repeatable)")
    return parser


def main(argv: list[str] | None = None) -> int:
    return cli.run_entry_point(PROG, build_parser(), argv, lambda args: _compare(args, sys.argv[1:] if argv is None else argv))


def _configs(args):
    """(label, config) for the paper's unlimited actuator and the default 20 kN one."""
    import json

    from sim.config import load_config

    overrides = [f"run.road={json.dumps(args.road)}"]
    if args.vehicle != "quarter_bus":
        overrides.append(f"run.vehicle={args.vehicle}")
    if args.duration is not None:
        overrides.append(f"simulation.duration_s={json.dumps(args.duration)}")
    if args.weights is not None:
        overrides.append(f"controllers.nn.weights={json.dumps(args.weights)}")
    default = load_config(None, overrides)
    paper = load_config(PAPER_CONFIG, [o for o in overrides if not o.startswith("controllers.nn.")])
    table2 = paper.controllers["nn"]
    stabilised = default.controllers["nn"]
    result = []
    for label, config in (("paper", paper), ("default", default)):
        frozen = {**stabilised, "learn_online": False}  # the shipped weights, no learning during the run
        controllers = {**config.controllers, "nn": stabilised, "nn-frozen": frozen, "nn-table2": table2}
        if args.vehicle != "quarter_bus":
            coupled = default.controllers["nn_coupled"]
            controllers.update({"nn-quarter": {**stabilised, "weights": QUARTER_WEIGHTS}, "nn_coupled": coupled,
                                "nn_coupled-quarter": {**coupled, "weights": QUARTER_WEIGHTS}})
        result.append((label, config.replace(controllers=controllers)))
    return result


def _run(config, name, seed):
    from sim.suite.episode import build_vehicle_controller
    from sim.suite.fast_episode import run_fast_episode

    controller = _build(config, name) if _base(name) != name else build_vehicle_controller(config, name)
    import numpy as np

    with np.errstate(all="ignore"):  # Table 2's run overflows on its way to diverging; the table says so
        result = run_fast_episode(config, controller, config.run.road, seed, vehicle=config.run.vehicle)
    result.controller = name
    return result


def _base(name: str) -> str:
    """The controller a row is (``nn-frozen``: nn with other parameters; ``nn_coupled-quarter``: nn_coupled)."""
    return name.split("-")[0] if name.startswith(("nn-", "nn_coupled-")) else name


def _verdict(name, metrics) -> str:
    if name not in CLAIMS:
        return "-"
    if not metrics:
        return "fails (diverged)"
    overshoot_ok, settling_ok, _ = CLAIMS[name]
    parts = [("overshoot", overshoot_ok(metrics["overshoot_pct"])),
             ("settling", settling_ok(metrics["settling_time_s"]))]
    if all(ok for _, ok in parts):
        return "holds"
    return "; ".join(f"{what} {'holds' if ok else 'fails'}" for what, ok in parts)


def _cells(result, duration):
    from sim.analysis.report import format_value

    m = claim_metrics(result)
    if not result.ok:
        return ["diverged", *("-" for _ in _figure_keys(result)[1:])]
    if _vehicle(result) == "quarter_bus":
        return [format_value("overshoot_pct", m["overshoot_pct"]),
                format_value("settling_time_s", m["settling_time_s"], duration),
                format_value("peak_body_acc_m_s2", m["peak_body_acc_m_s2"]), format_value("peak_force_n", m["peak_force_n"])]
    return [format_value("overshoot_pct", m["overshoot_pct"]),
            format_value("settling_time_s", m["settling_time_s"], duration),
            *(format_value(key, m[key]) for key in _figure_keys(result)[2:])]


BUS_FIGURES = (("rms_heave_acc_m_s2", "RMS heave acc m/s2"), ("rms_pitch_acc_rad_s2", "RMS pitch acc rad/s2"),
               ("rms_roll_rad", "RMS roll rad"), ("worst_seat_wk_rms_m_s2", "worst seat Wk RMS m/s2"),
               ("peak_force_n", "peak |F| N"))


def _vehicle(result) -> str:
    """The vehicle an episode ran (a quarter-bus result has no ``vehicle``)."""
    return getattr(result, "vehicle", "quarter_bus")


def _figure_keys(result) -> list[str]:
    """The claims table's figures of ``result``'s vehicle after overshoot and settling (the quarter bus: 2 more)."""
    if _vehicle(result) == "quarter_bus":
        return ["overshoot_pct", "settling_time_s", "peak_body_acc_m_s2", "peak_force_n"]
    return ["overshoot_pct", "settling_time_s",
            *(key for key, _ in BUS_FIGURES if key != "rms_roll_rad" or _vehicle(result) == "full_bus")]


def claim_metrics(result) -> dict:
    """The figures a claim is judged on: the quarter bus's metrics; the bus's worst corner's overshoot, settling
    (None, not settled, if any corner is not) and peak |F|, its body's RMS figures and the worst seat's Wk RMS."""
    m = result.metrics
    if _vehicle(result) == "quarter_bus" or not m:
        return m
    corners = result.trace.corners
    settling = [m[f"{c}_settling_time_s"] for c in corners]
    seats = [value for key, value in m.items() if key.startswith("seat_") and key.endswith("_wk_rms_m_s2")]
    figures = {"overshoot_pct": max(m[f"{c}_overshoot_pct"] for c in corners),
               "settling_time_s": None if any(s is None for s in settling) else max(settling),
               "peak_force_n": max(m[f"{c}_peak_force_n"] for c in corners),
               "worst_seat_wk_rms_m_s2": max(seats)}
    figures.update({key: m[key] for key, _ in BUS_FIGURES if key in m and key not in figures})
    return figures


def _markdown(header, rows) -> str:
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    line = lambda cells: "| " + " | ".join(str(c).ljust(w) for c, w in zip(cells, widths)) + " |"  # noqa: E731
    return "\n".join([line(header), "|" + "|".join("-" * (w + 2) for w in widths) + "|", *map(line, rows)])


def claims_table(results, duration, force_limit_n=None) -> str:
    """The claims table; under a force limit a PD/PID verdict says it rests on the limit (docs/nn.md)."""
    vehicle = _vehicle(results[0])
    figures = ["peak body acc m/s2", "peak |F| N"] if vehicle == "quarter_bus" else [
        label for key, label in BUS_FIGURES if key != "rms_roll_rad" or vehicle == "full_bus"]
    worst = "" if vehicle == "quarter_bus" else " (worst corner)"
    header = ["controller", f"overshoot %{worst}", f"settling s{worst}", *figures, "paper claims", "verdict"]
    rows = []
    for result in results:
        claim = CLAIMS.get(result.controller, (None, None, "-"))[2]
        status = "" if result.ok else f" ({result.message.split(':')[0]})"
        verdict = _verdict(result.controller, claim_metrics(result))
        if force_limit_n is not None and result.controller in ("pd", "pid") and "holds" in verdict:
            verdict += f" (with the {force_limit_n / 1000:g} kN limit; unlimited: the paper-config table)"
        rows.append([result.controller + status, *_cells(result, duration), claim, verdict])
    return _markdown(header, rows)


def robustness_table(config, seed) -> str:
    header = ["plant", *(f"{name} overshoot % / settling s" for name in ROBUST_CONTROLLERS)]
    rows = []
    for label, factors in PLANT_CHANGES:
        changed = changed_plant(config, factors)
        cells = []
        for name in ROBUST_CONTROLLERS:
            result = _run(changed, name, seed)
            cells.append(" / ".join(_cells(result, config.simulation.duration_s)[:2]))
        rows.append([label, *cells])
    return _markdown(header, rows)


def changed_plant(config, factors: dict):
    """``config`` with Table 1's m1, k1, c1 scaled by ``factors``; on the bus m1 is the body (``bus.mass_kg`` and
    its inertias, a uniform load) and k1, c1 are every corner's (``plant.*`` and any corner's own value)."""
    scaled = {k: getattr(config.plant, k) * f for k, f in factors.items()}
    changed = config.replace(plant=dataclasses.replace(config.plant, **scaled))
    if config.run.vehicle == "quarter_bus":
        return changed
    bus, body = config.bus, factors.get("m1", 1.0)
    corners = {name: dataclasses.replace(corner, **{k: getattr(corner, k) * f for k, f in factors.items()
                                                     if k != "m1" and getattr(corner, k) is not None})
               for name, corner in ((n, getattr(bus.corners, n)) for n in ("fl", "fr", "rl", "rr"))}
    bus = dataclasses.replace(bus, mass_kg=bus.mass_kg * body, pitch_inertia_kg_m2=bus.pitch_inertia_kg_m2 * body,
                              roll_inertia_kg_m2=bus.roll_inertia_kg_m2 * body,
                              yaw_inertia_kg_m2=bus.yaw_inertia_kg_m2 * body,
                              corners=dataclasses.replace(bus.corners, **corners))
    return changed.replace(plant=dataclasses.replace(changed.plant, m1=config.plant.m1), bus=bus)


def figure(results, title, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    shown = [r for r in results if r.controller != "nn-table2" and len(r.trace)]  # all but Table 2's diverging nn
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    bus = shown and _vehicle(shown[0]) != "quarter_bus"
    for result in shown:
        trace = result.trace.station("fl") if bus else result.trace  # the bus: its front-left corner, and its heave
        axes[0].plot(trace.t, trace.deflection, label=result.controller + ("" if result.ok else " (diverged)"))
        axes[1].plot(trace.t, result.trace.Z_acc if bus else trace.body_acc)
        axes[2].plot(trace.t, trace.F / 1000.0)
    axes[0].set_ylabel("Y1 - Y2 at fl (m)" if bus else "Y1 - Y2 (m)")
    axes[1].set_ylabel("heave acc. Z'' (m/s$^2$)" if bus else "body acc. Y1'' (m/s$^2$)")
    axes[2].set_ylabel("force F at fl (kN)" if bus else "force F (kN)")
    axes[2].set_xlabel("time (s)")
    axes[0].legend(loc="upper right", ncol=3)
    axes[0].set_title(title)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _compare(args, argv) -> int:
    from sim.config import VEHICLE_NAMES, VEHICLE_ROADS

    if args.vehicle not in VEHICLE_NAMES:
        raise UserError(f"--vehicle {args.vehicle!r}: choose one of {', '.join(VEHICLE_NAMES)}")
    roads = VEHICLE_ROADS[args.vehicle]
    if args.road not in roads:
        raise UserError(f"--road {args.road!r}: not a road of the {args.vehicle}; choose one of {', '.join(roads)}")
    import controllers
    from sim.suite.episode import build_vehicle_controller

    for plugin in args.plugin:
        cli.load_plugin(plugin)
    table = TABLE_CONTROLLERS + (() if args.vehicle == "quarter_bus" else BUS_CONTROLLERS)
    extra = [name for name in dict.fromkeys(args.ctrl) if name not in table]
    for name in extra:
        if args.vehicle == "quarter_bus":
            controllers.controller_class(name)  # an unknown name fails here, with the choices (the bus's: below)
    configs = _configs(args)
    for _, config in configs:
        for name in extra:
            build_vehicle_controller(config, name)
    for _, config in configs:  # bad weights or parameters fail before any work
        for name in table:
            if name.startswith("nn"):
                _build(config, name) if _base(name) != name else build_vehicle_controller(config, name)
    from sim import limits

    per_config = len(table) + len(extra) + (0 if args.no_robustness else len(PLANT_CHANGES) * len(ROBUST_CONTROLLERS))
    limits.check_episodes(configs[0][1].simulation, len(configs) * per_config)
    on = "" if args.vehicle == "quarter_bus" else \
        f", the {args.vehicle.replace('_', ' ')} (every controller at every corner)"
    sections = [f"# The paper's comparison, {args.road} road{on}\n",
                f"Made by `{' '.join([PROG, *argv])}`; "
                "overshoot is max |Y1 - Y2| / road height, settling the last time |Y1 - Y2| > 2 % of it.\n"]
    with outputs.staged_output_dir(args.out, PROG) as staging:
        for label, config in configs:
            duration = config.simulation.duration_s
            results = [_run(config, name, args.seed) for name in (*table, *extra)]
            limit = config.actuator.force_limit_n
            limit_text = "unlimited force" if limit is None else f"|F| <= {limit:g} N"
            title = f"{args.road} road, {label} config ({limit_text})"
            figure(results, title, staging / f"compare_{label}.png")
            sections.append(f"## {title}\n\n![{title}](compare_{label}.png)\n\n{claims_table(results, duration, limit)}\n")
            if not args.no_robustness:
                sections.append(f"### Robustness, {label} config (weights trained on the nominal plant)\n\n"
                                f"{robustness_table(config, args.seed)}\n")
        text = "\n".join(sections)
        (staging / "comparison.md").write_text(text)
    print(text)
    print(f"wrote {args.out}/")
    return 0


def _build(config, name):
    from sim.suite.episode import build_vehicle_controller

    base = _base(name)
    controller = build_vehicle_controller(config.replace(controllers={**config.controllers,
                                                                      base: config.controllers[name]}), base)
    if config.run.vehicle != "quarter_bus":  # the bus's controller: named for its row
        controller.name = name
    return controller


if __name__ == "__main__":
    sys.exit(main())
