"""``python -m sim.benchmark``: every controller on every standard scenario, one markdown table.

Scenarios: the paper's 0.1 m road step (5 s), the 0.08 m x 3 m bump at 10 m/s
(5 s), ISO 8608 class C at 20 m/s and class D at 10 m/s (60 s, five seeds each: their
rows are the seeds' means, and a second table sets the exact stationary values of
``sim.analysis.stationary`` beside the mean and its 95 % confidence interval).
``--vehicle half_bus|full_bus`` runs the bus's benchmark instead (``sim.bus_benchmark``).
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
CONTROLLERS = ("passive", "p", "pi", "pd", "pid", "nn", "skyhook", "groundhook", "hybrid", "lqr", "rl",
               "preview_lqr",
               # issue 14: the semi-active laws (controllers/semi_active.py); through the semi-active damper
               # with --config and nonlinear.semi_active on, else through the actuator (docs/semiactive.md)
               "sa_skyhook", "sa_skyhook_onoff", "sa_groundhook", "sa_groundhook_onoff", "sa_hybrid", "sa_hybrid_onoff")
# A controller that reads a sensor the default bus lacks runs with it on: the road preview (docs/preview.md).
CONTROLLER_OVERRIDES = {"preview_lqr": ("preview.range_m=2",)}


@dataclass(frozen=True)
class Scenario:
    label: str
    road: str
    duration_s: float
    overrides: tuple[str, ...] = ()


SCENARIOS = (
    Scenario("step 0.1 m", "step", 5.0),
    Scenario("bump 0.08 m, 10 m/s", "bump", 5.0),
    Scenario("ISO C, 20 m/s", "iso", 60.0, ("roads.iso.road_class=C", "roads.iso.speed_m_s=20")),
    Scenario("ISO D, 10 m/s", "iso", 60.0, ("roads.iso.road_class=D", "roads.iso.speed_m_s=10")),
)
DEFAULT_SEEDS = 5  # ISO roads: episodes per controller, seeds seed .. seed + 4 (module text)
# ISO rows: the exact stationary value (sim.analysis.stationary) beside the seeds' mean and 95 % interval.
STATIONARY_COLUMNS = (
    ("wk_rms_body_acc_m_s2", "Wk RMS acc m/s2", 1.0, "{:.3f}"),
    ("rms_suspension_travel_m", "RMS travel mm", 1000.0, "{:.2f}"),
    ("rms_tyre_load_ratio", "RMS Ft/static", 1.0, "{:.4f}"),
    ("rms_force_n", "RMS F N", 1.0, "{:,.0f}"),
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
    parser.add_argument("--vehicle", metavar="NAME",
                        help="quarter_bus (default) | half_bus | full_bus; the bus: sim/bus_benchmark.py, its own "
                             "controllers, scenarios and tables")
    parser.add_argument("--ctrl", nargs="+", metavar="NAME",
                        help=f"controllers to run (default: all {len(CONTROLLERS)}; the bus: sim.bus_benchmark.CONTROLLERS)")
    parser.add_argument("--duration", type=float, metavar="S",
                        help="one episode length for every scenario, s (default: 5 s step and bump, 60 s ISO)")
    parser.add_argument("--seed", type=cli.seed, default=0, metavar="N", help="episode seed (the ISO roads' phases)")
    parser.add_argument("--seeds", type=int, metavar="N",
                        help=f"ISO roads: episodes per controller, seeds --seed .. --seed + N - 1, for the mean and "
                             f"its 95 %% interval (default {DEFAULT_SEEDS}; the bus: 3)")
    parser.add_argument("--plugin", action="append", default=[], metavar="MODULE|FILE.py",
                        help="import a module that registers your own controller (repeatable)")
    return parser


def run_command(scenario: Scenario, args) -> str:
    """The ``sim.run`` command that gives the same figures for every controller of ``scenario``."""
    parts = ["python", "-m", "sim.run", "--ctrl", "all", "--road", scenario.road]
    if getattr(args, "vehicle", None) not in (None, "quarter_bus"):
        parts[3:3] = ["--vehicle", args.vehicle]
    if args.config is not None:
        parts += ["--config", str(args.config)]
    for override in scenario.overrides:
        parts += ["--set", override]
    parts += ["--duration", f"{args.duration or scenario.duration_s:g}"]
    for plugin in args.plugin:
        parts += ["--plugin", plugin]
    seeds = _seeds(scenario, args)
    if len(seeds) > 1:
        return shlex.join(parts) + f" --seed N  (N = {seeds[0]} .. {seeds[-1]})"
    if args.seed:
        parts += ["--seed", str(args.seed)]
    return shlex.join(parts)


def _seeds(scenario: Scenario, args) -> list[int]:
    """The seeds a scenario runs: every --seeds for an ISO road, one for the deterministic roads."""
    return list(range(args.seed, args.seed + (args.seeds if scenario.road == "iso" else 1)))


def _mean_metrics(results) -> dict:
    """The seeds' mean of each metric (None where any is None)."""
    import numpy as np

    return {name: (None if any(r.metrics[name] is None for r in results)
                   else float(np.mean([r.metrics[name] for r in results]))) for name in results[0].metrics}


def _interval(values) -> float | None:
    """Half-width of the 95 % confidence interval of the mean (Student's t), or None for one value."""
    import numpy as np
    from scipy import stats

    if len(values) < 2:
        return None
    return float(stats.t.ppf(0.975, len(values) - 1) * np.std(values, ddof=1) / np.sqrt(len(values)))


def _stationary_cells(config, name: str, results) -> list[str]:
    """Exact | mean +/- 95 % of each ``STATIONARY_COLUMNS`` metric, for an ISO row."""
    from sim.analysis import frequency, stationary

    from sim.config import nonlinear_switches

    limit = config.actuator.force_limit_n
    if nonlinear_switches(config):  # lift-off, stops, a nonlinear spring or damper: the exact values are the
        # linear plant's, not this one's (the semi-active damper's F = -c s' is no linear loop, whatever the law)
        return [cell for metric, _, scale, form in STATIONARY_COLUMNS
                for cell in ("nonlinear plant", _mean_cell([r.metrics[metric] * scale for r in results], form))]
    try:
        unlimited = config.replace(actuator=type(config.actuator)(**{**config.actuator.__dict__, "force_limit_n": None}))
        exact = stationary.exact_for_config(unlimited, name)["generator"]
        note = ""
    except frequency.NotLinearError:
        exact, note = None, "not linear"
    if exact is not None and limit is not None and any(r.metrics["peak_force_n"] >= limit * (1 - 1e-9)
                                                       for r in results):
        exact, note = None, "saturates"
    cells = []
    for metric, _, scale, form in STATIONARY_COLUMNS:
        values = [r.metrics[metric] * scale for r in results]
        cells += [note or form.format(exact[metric] * scale), _mean_cell(values, form)]
    return cells


def _mean_cell(values, form: str) -> str:
    mean, half = sum(values) / len(values), _interval(values)
    return f"{form.format(mean)}" + ("" if half is None else f" ± {form.format(half)}")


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


def _stationary_text(rows, configs, args) -> list[str]:
    """The ISO rows against the exact stationary values (sim.analysis.stationary)."""
    if not rows:
        return []
    iso = [s for s in SCENARIOS if s.road == "iso"]
    seeds = _seeds(iso[0], args)
    header = ["scenario", "controller"]
    for _, title, _, _ in STATIONARY_COLUMNS:
        header += [f"{title}: exact", "mean ± 95 %"]
    lines = [f"ISO roads: the exact stationary value of the linear loop on the road the generator drives "
             f"(sim.analysis.stationary: its lines, the 1 kHz sampled loop, unlimited force) beside the mean of "
             f"{len(seeds)} episodes of {configs[iso[0]].simulation.duration_s:g} s (seeds {seeds[0]}-{seeds[-1]}) and "
             "its 95 % confidence interval (Student's t). A run starts at rest, so its mean square falls short by "
             "about the start-up's share: most for passive and groundhook, whose body mode (0.84 Hz, 2 % of "
             "critical) takes ~10 s to fill; 'saturates': the force limit was reached, the linear value does not apply.",
             "",
             "| " + " | ".join(header) + " |", "|---|---|" + "---:|" * (2 * len(STATIONARY_COLUMNS))]
    lines += ["| " + " | ".join([scenario, name, *cells]) + " |" for scenario, name, cells in rows]
    return [*lines, ""]


def main(argv: list[str] | None = None) -> int:
    return cli.run_entry_point(PROG, build_parser(), argv, _run)


VEHICLES = ("quarter_bus", "half_bus", "full_bus")


def _run(args) -> int:
    _check_arguments(args)
    if args.vehicle is not None and args.vehicle not in VEHICLES:
        raise UserError(f"--vehicle {args.vehicle!r}: choose one of {', '.join(VEHICLES)}")
    for plugin in args.plugin:
        cli.load_plugin(plugin)
    if args.vehicle not in (None, "quarter_bus"):
        from sim import bus_benchmark

        return bus_benchmark.run(args)
    args.ctrl = args.ctrl or list(CONTROLLERS)
    args.seeds = DEFAULT_SEEDS if args.seeds is None else args.seeds
    return _run_quarter_bus(args)


def _check_arguments(args) -> None:
    """The flags every vehicle shares (one line, exit 2)."""
    if args.duration is not None and not args.duration > 0:
        raise UserError(f"--duration {args.duration!r}: must be > 0")
    if args.seed < 0:
        raise UserError(f"--seed {args.seed!r}: must be >= 0")
    if args.seeds is not None and not 1 <= args.seeds <= 1000:
        raise UserError(f"--seeds {args.seeds!r}: must be 1 to 1000")


def _run_quarter_bus(args) -> int:
    import controllers
    from sim.config import check_quarter_bus, load_config
    from sim.suite.episode import build_controller, check_controller_sections
    from sim.suite.fast_episode import run_fast_episode

    for name in args.ctrl:
        controllers.controller_class(name)  # unknown names fail here, with the choices
    from sim.suite import preview

    configs, own = {}, {}  # own: (scenario, controller) -> its config with CONTROLLER_OVERRIDES
    for scenario in SCENARIOS:  # every config and controller is checked before any work
        duration = args.duration or scenario.duration_s
        # --vehicle quarter_bus runs a bus config's quarter bus; without --vehicle a bus config is refused
        vehicle = ["run.vehicle=quarter_bus"] if args.vehicle == "quarter_bus" else []
        configs[scenario] = load_config(args.config, [*scenario.overrides, f"simulation.duration_s={duration!r}",
                                                      *vehicle])
        check_quarter_bus(configs[scenario], "python -m sim.benchmark without --vehicle half_bus|full_bus")
        check_controller_sections(configs[scenario])
        for name in args.ctrl:
            if name in CONTROLLER_OVERRIDES:
                own[scenario, name] = load_config(args.config, [*scenario.overrides, *CONTROLLER_OVERRIDES[name],
                                                                f"simulation.duration_s={duration!r}", *vehicle])
                preview.sample_count(own[scenario, name], scenario.road)
            build_controller(own.get((scenario, name), configs[scenario]), name)
    from sim import limits

    estimates = [limits.episode_estimate(c.simulation.duration_s, c.simulation.timestep_s, c.simulation.control_period_s)
                 for c in configs.values()]  # one episode held at a time; every one run
    limits.check(f"{len(args.ctrl)} controllers x {len(SCENARIOS)} scenarios", max(m for m, _ in estimates),
                 len(args.ctrl) * sum(t * len(_seeds(s, args)) for s, (_, t) in zip(SCENARIOS, estimates)))
    outputs.check_output_dir(args.out)  # before the work, not after it
    rows, stationary_rows, failures, started = [], [], [], time.perf_counter()
    for scenario in SCENARIOS:
        for name in args.ctrl:
            results = [run_fast_episode(own.get((scenario, name), configs[scenario]), name, scenario.road, seed)
                       for seed in _seeds(scenario, args)]
            failed = [r for r in results if not r.ok]
            if failed:
                rows.append((scenario.label, name, _cells(failed[0])))
                failures += [f"{name} on {scenario.label}: {r.message}" for r in failed]
                continue
            if len(results) == 1:
                rows.append((scenario.label, name, _cells(results[0])))
            else:
                mean = type(results[0])(name, scenario.road, results[0].trace, _mean_metrics(results))
                rows.append((f"{scenario.label} (mean of {len(results)})", name, _cells(mean)))
            if scenario.road == "iso":
                stationary_rows.append((scenario.label, name, _stationary_cells(configs[scenario], name, results)))
    config = configs[SCENARIOS[0]]
    limit = config.actuator.force_limit_n
    text = "\n".join([
        f"Benchmark: config {config.source}, force limit {'none' if limit is None else f'{limit:g} N'}, "
        f"seed {args.seed}",
        "",
        table(rows),
        "",
        *_stationary_text(stationary_rows, configs, args),
        "Each scenario's figures, for every controller:",
        "",
        *(f"- {scenario.label}: `{run_command(scenario, args)}`" for scenario in SCENARIOS),
        *(f"- {name}: the same command with `--ctrl {name} --set {' --set '.join(CONTROLLER_OVERRIDES[name])}`"
          for name in args.ctrl if name in CONTROLLER_OVERRIDES),
    ])
    return publish(text, args.out, failures, started)


def publish(text: str, out: pathlib.Path, failures: list[str], started: float) -> int:
    """Writes ``out/benchmark.md`` through a staging folder, prints it and each failure (the quarter bus's and the
    bus's benchmark); exit code 1 when a run failed."""
    with outputs.staged_output_dir(out, PROG) as staging:
        (staging / "benchmark.md").write_text(text + "\n")
    print(text)
    print(f"wrote {out}/benchmark.md ({time.perf_counter() - started:.0f} s)")
    for failure in failures:
        print(f"{PROG}: {failure}", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
