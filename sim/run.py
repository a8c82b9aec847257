"""``python -m sim.run``: runs controllers on a road, prints their metrics, writes their files.

Writes into ``--out DIR`` (default ``runs/<controller>-<road>``):
``trace.csv`` (one row per control step, SI units), ``metrics.json`` and
``config.yaml`` (the full resolved config: ``--config DIR/config.yaml``
reproduces the run), and with ``--video`` / ``--still T`` an MP4 / PNG of it. With ``--ctrl all`` every
controller of the vehicle runs on the same road (``controllers.coupled.vehicle_controller_names``: the
registered ones, then the whole-vehicle ones, on the quarter bus built for its one station), each into
``DIR/<controller>/``, and ``DIR/comparison.md`` holds the table printed.

``--vehicle half_bus`` or ``full_bus`` runs the bus (docs/bus.md): each
controller decoupled, one per wheel station on its own sensors; the default
folder is ``runs/<vehicle>-<controller>-<road>`` and the trace has a block of
columns per corner and the body's heave, pitch (and roll).
"""

from __future__ import annotations

import json
import pathlib
import sys

import yaml

from render import options as video_options
from sim import cli, limits, outputs, run_folder

PROG = "python -m sim.run"


def build_parser() -> cli.ArgumentParser:
    from sim.config import VEHICLE_ROADS

    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--ctrl", help="controller name, or 'all' (default: run.controller of the config)")
    parser.add_argument("--vehicle", help="quarter_bus | half_bus | full_bus (default: run.vehicle of the config)")
    roads = "; ".join(f"{vehicle}: {' | '.join(names)}" for vehicle, names in VEHICLE_ROADS.items())
    parser.add_argument("--road", help=f"road task ({roads}; default: run.road of the config)")
    parser.add_argument("--duration", type=float, metavar="S", help="episode length in s")
    parser.add_argument("--seed", type=int, metavar="N", help="episode seed")
    parser.add_argument("--out", type=pathlib.Path, metavar="DIR", help="output folder")
    parser.add_argument("--config", type=pathlib.Path, metavar="FILE",
                        help="YAML config laid over configs/default.yaml (e.g. configs/paper.yaml)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                        help="override one config value, e.g. --set plant.m1=3000 (repeatable)")
    parser.add_argument("--weights", metavar="FILE", help="weights file of the nn controller")
    parser.add_argument("--plugin", action="append", default=[], metavar="MODULE|FILE.py",
                        help="import a module that registers your own controller (repeatable)")
    video_options.add_video_arguments(parser)
    return parser


def _overrides(args) -> list[str]:
    """Turns the convenience flags into --set overrides, applied after the user's own."""
    overrides = list(args.overrides)
    for flag, key, value in (
        ("--ctrl", "run.controller", args.ctrl),
        ("--road", "run.road", args.road),
        ("--vehicle", "run.vehicle", args.vehicle),
        ("--duration", "simulation.duration_s", args.duration),
        ("--seed", "run.seed", args.seed),
        ("--weights", "controllers.nn.weights", args.weights),
    ):
        if value is not None:
            overrides.append(f"{key}={_yaml_scalar(value)}")
    return overrides


def _yaml_scalar(value) -> str:
    """``value`` as YAML text that reads back as the same value (PyYAML reads 1e-05 as a string)."""
    return yaml.safe_dump(value, default_flow_style=True).removesuffix("\n...\n").strip()


def main(argv: list[str] | None = None) -> int:
    return cli.run_entry_point(PROG, build_parser(), argv, _run)


def _run(args) -> int:
    """Every vehicle: the quarter bus's controllers, or the bus's, each decoupled (one per station,
    controllers/decoupled.py) or whole-vehicle (controllers/coupled.py)."""
    from sim.config import dump_config, load_config
    from sim.suite.episode import check_controller_sections, controller_names, build_vehicle_controller
    from sim.suite.fast_episode import run_fast_episode

    for plugin in args.plugin:
        cli.load_plugin(plugin)
    config = load_config(args.config, _overrides(args))
    check_controller_sections(config)
    vehicle, road = config.run.vehicle, config.run.road
    names = controller_names(config)
    # Bad input fails before any work: a controller that cannot run (per station), the road (a CSV
    # with the wrong number of tracks), values MuJoCo refuses, the video options.
    built = {name: build_vehicle_controller(config, name) for name in names}
    model = _checked_model(config, built, len(names))
    if video_options.wants_rendering(args):
        from sim.suite.vehicles import compile_vehicle

        video_options.check_video_arguments(args, model or compile_vehicle(config), config.simulation.duration_s)
    default = f"{config.run.controller}-{road}" if vehicle == "quarter_bus" else f"{vehicle}-{config.run.controller}-{road}"
    out = args.out or pathlib.Path("runs") / default
    outputs.check_output_dir(out)
    kept = run_folder.files_to_keep(out, dump_config(config),  # an earlier run's video is never lost
                                    run_folder.written_files(names, args.video, args.still))

    with outputs.staged_output_dir(out, PROG) as staging:
        (staging / "config.yaml").write_text(dump_config(config))
        results = []
        for name in names:
            # The lean loop: bit for bit the dm_control Environment's episode (tests/test_fast_episode.py,
            # tests/test_bus_suite.py).
            result = run_fast_episode(config, built[name], vehicle=vehicle)
            result.controller = name
            folder = staging if len(names) == 1 else staging / name
            folder.mkdir(exist_ok=True)
            _write_result(folder, result, *_units(config, vehicle))
            results.append(result)
        video_options.write_video_outputs(args, config, [r for r in results if r.ok], staging,
                                          nested=len(names) > 1)
        table = _table(config, results)
        if len(names) > 1:
            (staging / "comparison.md").write_text(table + "\n")
        run_folder.keep(out, staging, kept)

    print(_headline(config, names))
    return _report(table, out, results)


def _checked_model(config, built: dict, episodes: int):
    """The checks before any work, in each vehicle's order; the bus's compiled model (None for the
    quarter bus, compiled only for a video)."""
    from sim.suite.roads import vehicle_road
    from sim.suite.vehicles import compile_bus

    if config.run.vehicle == "quarter_bus":
        _preview_check(config, built)
        limits.check_episodes(config.simulation, episodes)  # --ctrl all holds every trace
        return None
    vehicle_road(config, config.run.road, random=config.run.seed)
    _preview_check(config, built)
    return compile_bus(config)


def _units(config, vehicle: str) -> tuple[dict | None, str | None]:
    """(units, vehicle) of metrics.json: the quarter bus's are ``METRICS``' and it names no vehicle."""
    if vehicle == "quarter_bus":
        return None, None
    from sim.analysis.metrics import metric_units
    from sim.analysis.seats import metric_units as seat_units
    from sim.suite.vehicles import vehicle_of

    described = vehicle_of(config)
    return {**metric_units(described), **seat_units(config, len(described.stations) == 4)}, vehicle


def _table(config, results) -> str:
    """The table printed (and, for several controllers, comparison.md); the bus's seats below it."""
    from sim.analysis.report import comparison_table, metric_table
    from sim.suite.vehicles import vehicle_of

    duration, described = config.simulation.duration_s, vehicle_of(config)
    table = (comparison_table(results, described, duration) if len(results) > 1
             else metric_table(results[0], described, duration))
    if config.run.vehicle == "quarter_bus" or not config.bus.seats:
        return table
    from sim.analysis.seats import seat_comparison_table, seat_table

    if len(results) == 1 and results[0].ok:
        table += "\n\n" + seat_table(results[0].metrics, config)
    elif len(results) > 1:  # --ctrl all: every controller's seats
        table += "\n\n" + seat_comparison_table(results, config)
    return table


def _headline(config, names) -> str:
    limit = _limit_text(config.actuator.force_limit_n)
    if config.run.vehicle == "quarter_bus":
        return (f"{config.run.road} road, {config.simulation.duration_s:g} s, "
                f"force limit {limit}, config {config.source}")
    from controllers.coupled import COUPLED

    whole = sum(name in COUPLED for name in names)
    scheme = ("decoupled control" if not whole else "whole-vehicle control" if whole == len(names)
              else "decoupled and whole-vehicle control")
    return (f"{config.run.vehicle}, {config.run.road} road, {config.simulation.duration_s:g} s, {scheme}, "
            f"force limit {limit} per corner, config {config.source}")


def _preview_check(config, built: dict) -> None:
    """The road-preview sensor against the road (one line, exit 2) and who reads it (warnings, docs/preview.md)."""
    from sim.suite import preview

    for warning in preview.check_run(config, config.run.road, built):
        print(f"{PROG}: warning: {warning}", file=sys.stderr)


def _report(table: str, out, results) -> int:
    """Prints the table and where it was written, each failed run on stderr; exit code 1 if any failed."""
    print(table)
    print(f"wrote {out}/")
    failed = [r for r in results if not r.ok]
    for result in failed:
        print(f"{PROG}: {result.controller} on {result.road}: {result.message}", file=sys.stderr)
    for result in (r for r in results if r.ok and r.message):  # a run that completed with a caveat (mpc's failed solves)
        print(f"{PROG}: warning: {result.controller} on {result.road}: {result.message}", file=sys.stderr)
    return 1 if failed else 0


def _limit_text(limit) -> str:
    return "none" if limit is None else f"{limit:g} N"


def _write_result(folder: pathlib.Path, result, units: dict | None = None, vehicle: str | None = None) -> None:
    from sim.analysis.metrics import METRICS

    (folder / "trace.csv").write_text(result.trace.to_csv())
    document = {
        "controller": result.controller,
        **({"vehicle": vehicle} if vehicle else {}),
        "road": result.road,
        "status": result.status,
        "message": result.message,
        "metrics": result.metrics,
        "units": units or {name: unit for name, (unit, _) in METRICS.items()},
        "rows": len(result.trace),
        "wall_time_s": result.wall_time_s,
        "loop": result.loop,  # the compiled episode loop, or the Python one and why (sim.suite.fast_episode)
    }
    (folder / "metrics.json").write_text(json.dumps(document, indent=2) + "\n")


if __name__ == "__main__":
    sys.exit(main())
