"""``python -m sim.benchmark [--vehicle V]``: every controller on every standard scenario of a vehicle, markdown tables.

Controllers (``controllers_of``): every one that applies, ``sim.run --ctrl all``'s list (the registered
ones in registration order, a plugin's too, then the whole-vehicle ones: on the quarter bus these run
on its one station, where they are its station laws; on the bus the others run one per station,
``controllers.decoupled``). ``rl`` on the bus is the quarter bus's policy at every station (no policy
is trained on the bus); ``preview_lqr`` runs with the road preview on (``CONTROLLER_OVERRIDES``).

The quarter bus (default), ``SCENARIOS``: the paper's 0.1 m road step (5 s), the 0.08 m x 3 m bump
at 10 m/s (5 s), ISO 8608 class C at 20 m/s and class D at 10 m/s (60 s, five seeds each: their rows
are the seeds' means, and a second table sets the exact stationary values of
``sim.analysis.stationary`` beside the mean and its 95 % confidence interval). Columns: comfort (ISO
2631-1 Wk-weighted RMS body acceleration and VDV), suspension travel (RMS and peak), road holding
(RMS dynamic tyre load over the static load, and the fraction of time the tyre would leave the road)
and the force (RMS, peak, mean power).

The half and full bus (``--vehicle half_bus|full_bus``), ``BUS_SCENARIOS``: the 0.1 m step, the
0.08 m x 3 m hump at 10 m/s, the 0.05 m x 1 m pothole under the left track at 10 m/s (5 s each), the
two-track ISO 8608 road (isotropic coherence, docs/ride.md) of class C at 20 m/s and D at 10 m/s:
60 s, **three seeds** (``BUS_DEFAULT_SEEDS``: a 60-s full-bus episode costs about 3.6 s of CPU
against the quarter bus's 1.5, the NN's 18 s), each ISO row the seeds' mean. ``benchmark.md`` holds:

1. a row per scenario and controller: the passengers (the worst seat's ISO 2631-1 Wk RMS and
   its name, the highest VDV and MSDV over the seats), the body (RMS and peak pitch and roll,
   angle and acceleration), the corners (the largest over the corners of the peak travel, the
   RMS dynamic tyre load over the static load, the RMS and peak force);
2. ISO roads: every seat's Wk RMS beside the quarter bus's on the same road (the bus's left
   track is the quarter bus's road seed for seed, ``sim.roads.two_track``): how far the quarter
   bus's figure is from the worst seat, the best and the RMS over all seats;
3. ISO roads: the 1 kHz loop's exact stationary values (``tables.has_exact_values``) beside the seeds' mean, 95 %;
4. ISO roads, the same controllers: the quarter, half and full bus on the same road, exact (the 1 kHz loop).

Each scenario's figures are those of the ``python -m sim.run`` command printed under the tables
(the same episodes, the lean loops ``sim.run`` runs). Writes ``DIR/benchmark.md`` (default
``runs/benchmark``); the tables are ``sim.benchmark.tables``.
"""

from __future__ import annotations

import copy
import pathlib
import shlex
import sys
import time
from dataclasses import dataclass

from sim import cli, outputs
from sim.benchmark import tables, three_models
from sim.errors import UserError

PROG = "python -m sim.benchmark"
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
BUS_SCENARIOS = (
    Scenario("step 0.1 m", "step", 5.0),
    Scenario("hump 0.08 m, 10 m/s", "bump", 5.0),
    Scenario("pothole 0.05 m left, 10 m/s", "pothole", 5.0),
    *(s for s in SCENARIOS if s.road == "iso"),   # ISO C at 20 m/s, D at 10 m/s
)
BUS_DEFAULT_SEEDS = 3
VEHICLES = ("quarter_bus", "half_bus", "full_bus")


def controllers_of(vehicle: str) -> tuple[str, ...]:
    """Every controller that applies to ``vehicle`` (module text): ``sim.run --ctrl all``'s list."""
    from controllers.coupled import vehicle_controller_names
    return vehicle_controller_names(vehicle)


def build_parser() -> cli.ArgumentParser:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, metavar="DIR", default=pathlib.Path("runs/benchmark"),
                        help="output folder (default runs/benchmark)")
    parser.add_argument("--config", type=pathlib.Path, metavar="FILE",
                        help="YAML config laid over configs/default.yaml (e.g. configs/realistic.yaml)")
    parser.add_argument("--vehicle", metavar="NAME",
                        help="quarter_bus (default) | half_bus | full_bus; the bus: its own controllers, "
                             "scenarios and tables (module text)")
    parser.add_argument("--ctrl", nargs="+", metavar="NAME",
                        help="controllers to run (default: every one that applies to the vehicle, as sim.run --ctrl all)")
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


def main(argv: list[str] | None = None) -> int:
    return cli.run_entry_point(PROG, build_parser(), argv, _run)


def _run(args) -> int:
    _check_arguments(args)
    if args.vehicle is not None and args.vehicle not in VEHICLES:
        raise UserError(f"--vehicle {args.vehicle!r}: choose one of {', '.join(VEHICLES)}")
    for plugin in args.plugin:
        cli.load_plugin(plugin)
    bus = args.vehicle not in (None, "quarter_bus")
    args.ctrl = args.ctrl or list(controllers_of(args.vehicle or "quarter_bus"))  # after the plugins: theirs too
    args.seeds = (BUS_DEFAULT_SEEDS if bus else DEFAULT_SEEDS) if args.seeds is None else args.seeds
    plan = _BusPlan(args) if bus else _QuarterBusPlan(args)  # every config and controller checked: no work yet
    outputs.check_output_dir(args.out)  # before the work, not after it
    rows, failures, started = [], [], time.perf_counter()
    for scenario in plan.scenarios:
        seeds = _seeds(scenario, args)
        for name in args.ctrl:
            results = [plan.episode(scenario, name, seed) for seed in seeds]
            label = scenario.label if len(seeds) == 1 else f"{scenario.label} (mean of {len(seeds)})"
            failed = [r for r in results if not r.ok]
            if failed:
                rows.append((label if bus else scenario.label, name, None))  # the quarter bus's: its scenario
                failures += [f"{name} on {scenario.label}: {r.message}" for r in failed]
                continue
            rows.append((label, name, results[0].metrics if len(results) == 1 else tables.mean_metrics(results)))
            if scenario.road == "iso":
                failures += plan.iso_rows(scenario, name, results, seeds)
    return publish("\n".join(plan.document(rows)), args.out, failures, started)


def _check_arguments(args) -> None:
    """The flags every vehicle shares (one line, exit 2)."""
    if args.duration is not None and not args.duration > 0:
        raise UserError(f"--duration {args.duration!r}: must be > 0")
    if args.seed < 0:
        raise UserError(f"--seed {args.seed!r}: must be >= 0")
    if args.seeds is not None and not 1 <= args.seeds <= 1000:
        raise UserError(f"--seeds {args.seeds!r}: must be 1 to 1000")


class _QuarterBusPlan:
    """The quarter bus's scenarios, configs, episodes, ISO rows and document; checks everything when built."""

    scenarios = SCENARIOS

    def __init__(self, args):
        from sim import limits
        from sim.config import check_quarter_bus, load_config
        from sim.suite import preview
        from sim.suite.episode import build_controller, check_controller_sections, check_quarter_bus_controller

        for name in args.ctrl:
            check_quarter_bus_controller(name)  # unknown names fail here, with the choices
        self.args, self.configs, self.own = args, {}, {}  # own: (scenario, controller) -> with CONTROLLER_OVERRIDES
        self.stationary_rows = []
        for scenario in SCENARIOS:
            duration = args.duration or scenario.duration_s
            # --vehicle quarter_bus runs a bus config's quarter bus; without --vehicle a bus config is refused
            vehicle = ["run.vehicle=quarter_bus"] if args.vehicle == "quarter_bus" else []
            self.configs[scenario] = load_config(args.config, [*scenario.overrides,
                                                               f"simulation.duration_s={duration!r}", *vehicle])
            check_quarter_bus(self.configs[scenario], "python -m sim.benchmark without --vehicle half_bus|full_bus")
            check_controller_sections(self.configs[scenario])
            for name in args.ctrl:
                if name in CONTROLLER_OVERRIDES:
                    self.own[scenario, name] = load_config(args.config, [
                        *scenario.overrides, *CONTROLLER_OVERRIDES[name], f"simulation.duration_s={duration!r}",
                        *vehicle])
                    preview.sample_count(self.own[scenario, name], scenario.road)
                build_controller(self.own.get((scenario, name), self.configs[scenario]), name)
        estimates = [limits.episode_estimate(c.simulation.duration_s, c.simulation.timestep_s,
                                             c.simulation.control_period_s)
                     for c in self.configs.values()]  # one episode held at a time; every one run
        limits.check(f"{len(args.ctrl)} controllers x {len(SCENARIOS)} scenarios", max(m for m, _ in estimates),
                     len(args.ctrl) * sum(t * len(_seeds(s, args)) for s, (_, t) in zip(SCENARIOS, estimates)))

    def episode(self, scenario, name: str, seed: int):
        from sim.suite.fast_episode import run_fast_episode

        return run_fast_episode(self.own.get((scenario, name), self.configs[scenario]), name, scenario.road, seed)

    def iso_rows(self, scenario, name: str, results, seeds) -> list[str]:
        """The row of the stationary table; returns the failures (none)."""
        config = self.own.get((scenario, name), self.configs[scenario])  # a controller's own (preview_lqr's sensor)
        self.stationary_rows.append((scenario.label, name, tables.stationary_cells(config, name, results)))
        return []

    def document(self, rows) -> list[str]:
        args, config = self.args, self.configs[SCENARIOS[0]]
        limit = config.actuator.force_limit_n
        iso = [s for s in SCENARIOS if s.road == "iso"]
        return [
            f"Benchmark: config {config.source}, force limit {'none' if limit is None else f'{limit:g} N'}, "
            f"seed {args.seed}",
            "",
            "\n".join(tables.main_table([(*row, ("",), ()) for row in rows], tables.QUARTER_BUS_COLUMNS)),
            "",
            *tables.stationary_text(self.stationary_rows, _seeds(iso[0], args),
                                    self.configs[iso[0]].simulation.duration_s),
            "Each scenario's figures, for every controller:",
            "",
            *(f"- {scenario.label}: `{run_command(scenario, args)}`" for scenario in SCENARIOS),
            *_override_lines(args.ctrl),
        ]


class _BusPlan:
    """The half or full bus's scenarios, configs, episodes, ISO tables and document (module text); checks
    everything when built."""

    scenarios = BUS_SCENARIOS

    def __init__(self, args):
        self.args, self.configs = args, _configs(args, args.vehicle, BUS_SCENARIOS)
        self.iso = [s for s in BUS_SCENARIOS if s.road == "iso"]
        self.quarter_configs = _configs(args, "quarter_bus", self.iso)
        # (vehicle, scenario, controller) -> its config with CONTROLLER_OVERRIDES, as the quarter bus's plan
        self.own = {(v, s, n): c for n in args.ctrl if n in CONTROLLER_OVERRIDES
                    for v, scenarios in ((args.vehicle, BUS_SCENARIOS), ("quarter_bus", self.iso))
                    for s, c in _configs(args, v, scenarios, CONTROLLER_OVERRIDES[n]).items()}
        self.buses = {v: _models_configs(args, v, self.iso) for v in ("half_bus", "full_bus")}
        self.buses_own = {(v, n): _models_configs(args, v, self.iso, CONTROLLER_OVERRIDES[n]) for n in args.ctrl
                          if n in CONTROLLER_OVERRIDES for v in ("half_bus", "full_bus")}  # the three models' too
        self.corners = ()
        self.seat_rows, self.exact_rows, self.model_rows = [], [], []
        self._check()

    def _check(self) -> None:
        """Every controller, road and size, before any work (one line, exit 2)."""
        from sim import limits
        from sim.suite import preview
        from sim.suite.episode import build_bus_controller, build_controller, check_controller_sections
        from sim.suite.roads import vehicle_road

        args, configs = self.args, self.configs
        for scenario, config in configs.items():  # the roads' own checks first (one seed: they hold for all)
            vehicle_road(config, scenario.road, random=args.seed)
        for (vehicle, scenario, _), config in self.own.items():
            preview.sample_count(config, scenario.road, vehicle)
        for scenario, config in configs.items():
            check_controller_sections(config)
            for name in args.ctrl:
                build_bus_controller(self.config(scenario, name), name)
        for scenario in self.quarter_configs:
            for name in _quarter_names(args.ctrl):
                build_controller(self.config(scenario, name, "quarter_bus"), name)
        corners = len(build_bus_controller(configs[BUS_SCENARIOS[0]], args.ctrl[0]).corners)
        estimates = {s: limits.episode_estimate(c.simulation.duration_s, c.simulation.timestep_s,
                                                c.simulation.control_period_s) for s, c in configs.items()}
        # A bus episode is taken as a corner's quarter-bus episode per corner (its trace, its steps).
        limits.check(f"{len(args.ctrl)} controllers x {len(BUS_SCENARIOS)} scenarios on the {args.vehicle}",
                     corners * max(m for m, _ in estimates.values()),
                     len(args.ctrl) * sum((corners + 1) * t * len(_seeds(s, args)) for s, (_, t) in estimates.items()))

    def episode(self, scenario, name: str, seed: int):
        from sim.suite.fast_episode import run_fast_bus_episode

        result = run_fast_bus_episode(self.config(scenario, name), name, scenario.road, seed)
        self.corners = result.corners
        return result

    def config(self, scenario, name: str, vehicle: str | None = None):
        """The config ``name`` runs ``scenario`` with on ``vehicle`` (default the bus): with its overrides."""
        vehicle = vehicle or self.args.vehicle
        plain = self.configs if vehicle == self.args.vehicle else self.quarter_configs
        return self.own.get((vehicle, scenario, name), plain[scenario])

    def iso_rows(self, scenario, name: str, results, seeds) -> list[str]:
        """The rows of the seat, exact and models tables; returns the quarter bus's failures."""
        from sim.suite.fast_episode import run_fast_episode

        config, failures = self.config(scenario, name), []
        label = scenario.label if len(seeds) == 1 else f"{scenario.label} (mean of {len(seeds)})"
        quarter_wk = None
        if name in _quarter_names([name]):
            runs = [run_fast_episode(self.config(scenario, name, "quarter_bus"), name, "iso", seed) for seed in seeds]
            quarter_wk = (sum(r.metrics["wk_rms_body_acc_m_s2"] for r in runs) / len(runs)
                          if all(r.ok for r in runs) else None)
            failures += [f"{name} on {scenario.label} (quarter bus): {r.message}" for r in runs if not r.ok]
        self.seat_rows.append((label, name, tables.mean_metrics(results), quarter_wk))
        if tables.has_exact_values(config, name):
            self.exact_rows.append([scenario.label, name, *tables.exact_cells(config, name, results, seeds)])
            self.model_rows.append(three_models.models_row(scenario.label, name, self.config(scenario, name, "quarter_bus"), *(
                self.buses_own.get((v, name), self.buses[v])[scenario] for v in ("half_bus", "full_bus"))))
        return failures

    def document(self, rows) -> list[str]:
        args, config, iso = self.args, self.configs[BUS_SCENARIOS[0]], self.iso
        limit = config.actuator.force_limit_n
        seeds = _seeds(iso[0], args)
        seats = tuple(s.name for s in config.bus.seats)
        iso_config = self.configs[iso[0]]
        quarter_args = copy.copy(args)
        quarter_args.vehicle = None
        lines = [f"Benchmark of the {args.vehicle}: config {config.source}, force limit "
                 f"{'none' if limit is None else f'{limit:g} N'} per corner, seed {args.seed}; ISO roads "
                 f"({iso_config.roads.iso.coherence_model} coherence): {len(seeds)} seeds of "
                 f"{iso_config.simulation.duration_s:g} s each (the quarter bus's benchmark runs 5), the rows their "
                 "mean. Seats: ISO 2631-1 Wk RMS of the worst seat (by Wk) and the highest VDV and MSDV over the "
                 "seats; corners: the largest over the corners.", "",
                 *tables.main_table([(*row, self.corners, seats) for row in rows], tables.bus_columns(self.corners)),
                 ""]
        if self.seat_rows:
            quarter_seeds = "the same seeds" if len(seeds) > 1 else f"seed {seeds[0]}"
            lines += [f"ISO roads: each seat's Wk RMS, m/s2, and the quarter bus's (one corner of the bus alone: "
                      f"`python -m sim.run --ctrl NAME --road iso`, its road the bus's left track, {quarter_seeds}); "
                      "'vs': quarter bus / seat - 1 (negative: the quarter bus understates what that seat feels) "
                      "against the worst seat, the best and the RMS over all seats. The whole-vehicle controllers' "
                      "quarter-bus cells stay empty: on one station each is a decoupled law above (modal and roll "
                      "skyhook: skyhook; full_lqr: lqr; nn_coupled: nn).", "", *tables.seat_table(self.seat_rows, seats), ""]
        if self.exact_rows:
            lines += [*tables.exact_table(self.exact_rows, seeds, iso_config.simulation.duration_s), "",
                      *three_models.models_table(self.model_rows), ""]
        lines += ["Each scenario's figures, for every controller:", "",
                  *(f"- {s.label}: `{run_command(s, args)}`" for s in BUS_SCENARIOS),
                  *(f"- {s.label}, the quarter bus: `{run_command(s, quarter_args)}`" for s in iso),
                  *_override_lines(args.ctrl)]
        return lines


def _override_lines(names) -> list[str]:
    """The command-list lines of the controllers run with ``CONTROLLER_OVERRIDES``."""
    return [f"- {name}: the same command with `--ctrl {name} --set {' --set '.join(CONTROLLER_OVERRIDES[name])}`"
            for name in names if name in CONTROLLER_OVERRIDES]


def _configs(args, vehicle: str, scenarios, extra=()) -> dict:
    """Each scenario's config for ``vehicle`` (the user's, the scenario's roads, ``extra``, the duration)."""
    from sim.config import load_config

    # The quarter bus's reference runs read the user's bus config too: its bus keys are the bus's.
    return {s: load_config(args.config, [*s.overrides, *extra, f"simulation.duration_s={args.duration or s.duration_s!r}",
                                         f"run.vehicle={vehicle}"], vehicle_keys=vehicle != "quarter_bus")
            for s in scenarios}


def _models_configs(args, vehicle: str, scenarios, extra=()) -> dict:
    """The configs of the three models' table, with ``extra`` (a controller's overrides): {scenario: config, or None
    where the user's config does not make that vehicle (e.g. a centre of mass off the centre line, on the half bus)}."""
    from sim.errors import ConfigError

    try:
        return _configs(args, vehicle, scenarios, extra)
    except ConfigError:
        return dict.fromkeys(scenarios)


def _quarter_names(names) -> list[str]:
    """The decoupled controllers, whose quarter bus is one corner of the bus alone (the seat table's column)."""
    from controllers.coupled import is_coupled
    return [n for n in names if not is_coupled(n)]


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


