"""``python -m sim.benchmark``: every controller on every standard scenario, one markdown table.

Scenarios: the paper's 0.1 m road step (5 s), the 0.08 m x 3 m bump at 10 m/s
(5 s), ISO 8608 class C at 20 m/s and class D at 10 m/s (20 s each, seed 0).
Columns: comfort (ISO 2631-1 Wk-weighted RMS body acceleration and VDV),
suspension travel (RMS and peak), road holding (RMS dynamic tyre load over the
static load, and the fraction of time the tyre would leave the road) and the
force (RMS, peak, mean power). Each scenario's figures are those of the
``python -m sim.run`` command printed under the table (the same episodes:
``sim.suite.fast_episode`` is bit-identical to ``sim.run``'s runner). Writes
``DIR/benchmark.md`` (default ``runs/benchmark``).
"""

from __future__ import annotations

import pathlib
import shlex
import sys
import time
from dataclasses import dataclass

from sim import cli, outputs
from sim.errors import UserError

PROG = "python -m sim.benchmark"
CONTROLLERS = ("passive", "p", "pi", "pd", "pid", "nn", "skyhook", "groundhook", "hybrid", "lqr")


@dataclass(frozen=True)
class Scenario:
    label: str
    road: str
    duration_s: float
    overrides: tuple[str, ...] = ()


SCENARIOS = (
    Scenario("step 0.1 m", "step", 5.0),
    Scenario("bump 0.08 m, 10 m/s", "bump", 5.0),
    Scenario("ISO C, 20 m/s", "iso", 20.0, ("roads.iso.road_class=C", "roads.iso.speed_m_s=20")),
    Scenario("ISO D, 10 m/s", "iso", 20.0, ("roads.iso.road_class=D", "roads.iso.speed_m_s=10")),
)

# (metric, column title, scale, format)
COLUMNS = (
    ("wk_rms_body_acc_m_s2", "Wk RMS acc m/s2", 1.0, "{:.3f}"),
    ("vdv_m_s1_75", "VDV m/s1.75", 1.0, "{:.3f}"),
    ("rms_suspension_travel_m", "RMS travel mm", 1000.0, "{:.1f}"),
    ("peak_deflection_m", "peak travel mm", 1000.0, "{:.1f}"),
    ("rms_tyre_load_ratio", "RMS Ft/static", 1.0, "{:.3f}"),
    ("tyre_lift_off_fraction", "lift-off %", 100.0, "{:.1f}"),
    ("rms_force_n", "RMS F N", 1.0, "{:,.0f}"),
    ("peak_force_n", "peak F N", 1.0, "{:,.0f}"),
    ("mean_actuator_power_w", "power W", 1.0, "{:,.0f}"),
)


def build_parser() -> cli.ArgumentParser:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, metavar="DIR", default=pathlib.Path("runs/benchmark"),
                        help="output folder (default runs/benchmark)")
    parser.add_argument("--config", type=pathlib.Path, metavar="FILE",
                        help="YAML config laid over configs/default.yaml (e.g. configs/realistic.yaml)")
    parser.add_argument("--ctrl", nargs="+", metavar="NAME", default=list(CONTROLLERS),
                        help="controllers to run (default: all ten)")
    parser.add_argument("--duration", type=float, metavar="S",
                        help="one episode length for every scenario, s (default: 5 s step and bump, 20 s ISO)")
    parser.add_argument("--seed", type=cli.seed, default=0, metavar="N", help="episode seed (the ISO roads' phases)")
    return parser


def run_command(scenario: Scenario, args) -> str:
    """The ``sim.run`` command that gives the same figures for every controller of ``scenario``."""
    parts = ["python", "-m", "sim.run", "--ctrl", "all", "--road", scenario.road]
    if args.config is not None:
        parts += ["--config", str(args.config)]
    for override in scenario.overrides:
        parts += ["--set", override]
    parts += ["--duration", f"{args.duration or scenario.duration_s:g}"]
    if args.seed:
        parts += ["--seed", str(args.seed)]
    return shlex.join(parts)


def _cells(result) -> list[str]:
    if not result.ok:
        return ["failed"] + [""] * (len(COLUMNS) - 1)
    cells = []
    for name, _, scale, form in COLUMNS:
        value = result.metrics[name]
        cells.append("-" if value is None else form.format(value * scale))
    return cells


def table(rows: list[tuple[str, str, list[str]]]) -> str:
    header = ["scenario", "controller", *(title for _, title, _, _ in COLUMNS)]
    lines = ["| " + " | ".join(header) + " |", "|---|---|" + "---:|" * len(COLUMNS)]
    lines += ["| " + " | ".join([scenario, controller, *cells]) + " |" for scenario, controller, cells in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    return cli.run_entry_point(PROG, build_parser(), argv, _run)


def _run(args) -> int:
    import controllers
    from sim.config import load_config
    from sim.suite.episode import build_controller, check_controller_sections
    from sim.suite.fast_episode import run_fast_episode

    if args.duration is not None and not args.duration > 0:
        raise UserError(f"--duration {args.duration!r}: must be > 0")
    if args.seed < 0:
        raise UserError(f"--seed {args.seed!r}: must be >= 0")
    for name in args.ctrl:
        controllers.controller_class(name)  # unknown names fail here, with the choices
    configs = {}
    for scenario in SCENARIOS:  # every config and controller is checked before any work
        duration = args.duration or scenario.duration_s
        configs[scenario] = load_config(args.config, [*scenario.overrides, f"simulation.duration_s={duration!r}"])
        check_controller_sections(configs[scenario])
        for name in args.ctrl:
            build_controller(configs[scenario], name)
    from sim import limits

    estimates = [limits.episode_estimate(c.simulation.duration_s, c.simulation.timestep_s, c.simulation.control_period_s)
                 for c in configs.values()]  # one episode held at a time; every one run
    limits.check(f"{len(args.ctrl)} controllers x {len(SCENARIOS)} scenarios", max(m for m, _ in estimates),
                 len(args.ctrl) * sum(t for _, t in estimates))
    outputs.check_output_dir(args.out)  # before the work, not after it
    rows, failures, started = [], [], time.perf_counter()
    for scenario in SCENARIOS:
        for name in args.ctrl:
            result = run_fast_episode(configs[scenario], name, scenario.road, args.seed)
            rows.append((scenario.label, name, _cells(result)))
            if not result.ok:
                failures.append(f"{name} on {scenario.label}: {result.message}")
    config = configs[SCENARIOS[0]]
    limit = config.actuator.force_limit_n
    text = "\n".join([
        f"Benchmark: config {config.source}, force limit {'none' if limit is None else f'{limit:g} N'}, "
        f"seed {args.seed}",
        "",
        table(rows),
        "",
        "Each scenario's figures, for every controller:",
        "",
        *(f"- {scenario.label}: `{run_command(scenario, args)}`" for scenario in SCENARIOS),
    ])
    with outputs.staged_output_dir(args.out, PROG) as staging:
        (staging / "benchmark.md").write_text(text + "\n")
    print(text)
    print(f"wrote {args.out}/benchmark.md ({time.perf_counter() - started:.0f} s)")
    for failure in failures:
        print(f"{PROG}: {failure}", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
