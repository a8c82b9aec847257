"""``python -m sim.compare``: the paper's comparison (Figs. 4-7) and its claims, checked by the numbers.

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
network's weights trained on the nominal plant).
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
FIGURE_CONTROLLERS = ("nn", "pi", "pd", "pid", "passive")
TABLE_CONTROLLERS = ("nn", "nn-frozen", "nn-table2", "pi", "pd", "pid", "passive")
ROBUST_CONTROLLERS = ("nn", "pi", "pd", "pid")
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
CLAIMS["nn-table2"] = CLAIMS["nn-frozen"] = CLAIMS["nn"]


def build_parser() -> cli.ArgumentParser:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--road", default="step", help="road task: step | bump (default: step, as the paper)")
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
        result.append((label, config.replace(controllers=controllers)))
    return result


def _run(config, name, seed):
    from sim.suite.episode import build_controller
    from sim.suite.fast_episode import run_fast_episode

    controller = _build(config, name) if name.startswith("nn") else build_controller(config, name)
    import numpy as np

    with np.errstate(all="ignore"):  # Table 2's run overflows on its way to diverging; the table says so
        result = run_fast_episode(config, controller, config.run.road, seed)
    result.controller = name
    return result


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

    if not result.ok:
        return ["diverged", "-", "-", "-"]
    m = result.metrics
    return [format_value("overshoot_pct", m["overshoot_pct"]), format_value("settling_time_s", m["settling_time_s"], duration),
            format_value("peak_body_acc_m_s2", m["peak_body_acc_m_s2"]), format_value("peak_force_n", m["peak_force_n"])]


def _markdown(header, rows) -> str:
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    line = lambda cells: "| " + " | ".join(str(c).ljust(w) for c, w in zip(cells, widths)) + " |"  # noqa: E731
    return "\n".join([line(header), "|" + "|".join("-" * (w + 2) for w in widths) + "|", *map(line, rows)])


def claims_table(results, duration, force_limit_n=None) -> str:
    """The claims table; under a force limit a PD/PID verdict says it rests on the limit (docs/nn.md)."""
    header = ["controller", "overshoot %", "settling s", "peak body acc m/s2", "peak |F| N", "paper claims", "verdict"]
    rows = []
    for result in results:
        claim = CLAIMS.get(result.controller, (None, None, "-"))[2]
        status = "" if result.ok else f" ({result.message.split(':')[0]})"
        verdict = _verdict(result.controller, result.metrics)
        if force_limit_n is not None and result.controller in ("pd", "pid") and "holds" in verdict:
            verdict += f" (with the {force_limit_n / 1000:g} kN limit; unlimited: the paper-config table)"
        rows.append([result.controller + status, *_cells(result, duration), claim, verdict])
    return _markdown(header, rows)


def robustness_table(config, seed) -> str:
    header = ["plant", *(f"{name} overshoot % / settling s" for name in ROBUST_CONTROLLERS)]
    rows = []
    for label, factors in PLANT_CHANGES:
        plant = dataclasses.replace(config.plant, **{k: getattr(config.plant, k) * f for k, f in factors.items()})
        changed = config.replace(plant=plant)
        cells = []
        for name in ROBUST_CONTROLLERS:
            result = _run(changed, name, seed)
            cells.append(" / ".join(_cells(result, config.simulation.duration_s)[:2]))
        rows.append([label, *cells])
    return _markdown(header, rows)


def figure(results, title, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    shown = [r for r in results if r.controller != "nn-table2" and len(r.trace)]  # FIGURE_CONTROLLERS and --ctrl
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    for result in shown:
        trace = result.trace
        axes[0].plot(trace.t, trace.deflection, label=result.controller + ("" if result.ok else " (diverged)"))
        axes[1].plot(trace.t, trace.body_acc)
        axes[2].plot(trace.t, trace.F / 1000.0)
    axes[0].set_ylabel("Y1 - Y2 (m)")
    axes[1].set_ylabel("body acc. Y1'' (m/s$^2$)")
    axes[2].set_ylabel("force F (kN)")
    axes[2].set_xlabel("time (s)")
    axes[0].legend(loc="upper right", ncol=3)
    axes[0].set_title(title)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _compare(args, argv) -> int:
    from sim.config import ROAD_NAMES

    if args.road not in ROAD_NAMES:
        raise UserError(f"--road {args.road!r}: choose one of {', '.join(ROAD_NAMES)}")
    import controllers
    from sim.suite.episode import build_controller

    for plugin in args.plugin:
        cli.load_plugin(plugin)
    extra = [name for name in dict.fromkeys(args.ctrl) if name not in TABLE_CONTROLLERS]
    for name in extra:
        controllers.controller_class(name)  # an unknown name fails here, with the choices
    configs = _configs(args)
    for _, config in configs:
        for name in extra:
            build_controller(config, name)
    for _, config in configs:  # bad weights or parameters fail before any work
        for name in TABLE_CONTROLLERS:
            if name.startswith("nn"):
                _build(config, name)
    from sim import limits

    per_config = len(TABLE_CONTROLLERS) + len(extra) + (0 if args.no_robustness else len(PLANT_CHANGES) * len(ROBUST_CONTROLLERS))
    limits.check_episodes(configs[0][1].simulation, len(configs) * per_config)
    sections = [f"# The paper's comparison, {args.road} road\n",
                f"Made by `{' '.join([PROG, *argv])}`; "
                "overshoot is max |Y1 - Y2| / road height, settling the last time |Y1 - Y2| > 2 % of it.\n"]
    with outputs.staged_output_dir(args.out, PROG) as staging:
        for label, config in configs:
            duration = config.simulation.duration_s
            results = [_run(config, name, args.seed) for name in (*TABLE_CONTROLLERS, *extra)]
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
    from sim.suite.episode import build_controller

    return build_controller(config.replace(controllers={**config.controllers, "nn": config.controllers[name]}), "nn")


if __name__ == "__main__":
    sys.exit(main())
