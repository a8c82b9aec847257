"""``python -m sim.run``: runs controllers on a road, prints their metrics, writes their files.

Writes into ``--out DIR`` (default ``runs/<controller>-<road>``):
``trace.csv`` (one row per control step, SI units), ``metrics.json`` and
``config.yaml`` (the full resolved config: ``--config DIR/config.yaml``
reproduces the run), and with ``--video`` / ``--still T`` an MP4 / PNG of it. With ``--ctrl all`` every registered controller runs on
the same road, each into ``DIR/<controller>/``, and ``DIR/comparison.md``
holds the table printed.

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
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--ctrl", help="controller name, or 'all' (default: run.controller of the config)")
    parser.add_argument("--vehicle", help="quarter_bus | half_bus | full_bus (default: run.vehicle of the config; "
                        "the bus's roads: step | bump | pothole | kerb | rig | csv)")
    parser.add_argument("--road", help="road task: step | bump | iso | sine | chirp | bumps | csv (default: run.road of the config)")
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
    import controllers
    from sim.config import dump_config, load_config
    from sim.suite.episode import build_controller, check_controller_sections
    from sim.suite.fast_episode import run_fast_episode
    from sim.analysis.report import comparison_table, metric_table

    for plugin in args.plugin:
        cli.load_plugin(plugin)
    config = load_config(args.config, _overrides(args))
    names = list(controllers.names()) if config.run.controller == "all" else [config.run.controller]
    check_controller_sections(config)
    if config.run.vehicle != "quarter_bus":
        return _run_bus(args, config)
    built = {name: build_controller(config, name) for name in names}  # bad input fails before any work
    _preview_check(config, built)
    limits.check_episodes(config.simulation, len(names))  # --ctrl all holds every trace
    if video_options.wants_rendering(args):
        from models.quarter_bus import compile_model
        from sim.analysis import nonlinear

        model = compile_model(config.plant, config.simulation.timestep_s, config.simulation.integrator,
                              tyre_liftoff=config.nonlinear.tyre_liftoff,
                              bump_stops=nonlinear.bump_stops(config.nonlinear),
                              suspension=nonlinear.suspension_nonlinearity(config.nonlinear),
                              semi_active=nonlinear.semi_active_damper(config.nonlinear))
        video_options.check_video_arguments(args, model, config.simulation.duration_s)
    out = args.out or pathlib.Path("runs") / f"{config.run.controller}-{config.run.road}"
    outputs.check_output_dir(out)
    kept = run_folder.files_to_keep(out, dump_config(config),  # an earlier run's video is never lost
                                    run_folder.written_files(names, args.video, args.still))

    with outputs.staged_output_dir(out, PROG) as staging:
        (staging / "config.yaml").write_text(dump_config(config))
        results = []
        for name in names:
            # The lean loop: bit for bit the dm_control Environment's episode (tests/test_fast_episode.py).
            result = run_fast_episode(config, built[name])
            result.controller = name
            folder = staging if len(names) == 1 else staging / name
            folder.mkdir(exist_ok=True)
            _write_result(folder, result)
            results.append(result)
        video_options.write_video_outputs(args, config, [r for r in results if r.ok], staging,
                                          nested=len(names) > 1)
        table = (comparison_table(results, config.simulation.duration_s) if len(results) > 1
                 else metric_table(results[0], config.simulation.duration_s))
        if len(names) > 1:
            (staging / "comparison.md").write_text(table + "\n")
        run_folder.keep(out, staging, kept)

    print(f"{config.run.road} road, {config.simulation.duration_s:g} s, "
          f"force limit {_limit_text(config.actuator.force_limit_n)}, config {config.source}")
    return _report(table, out, results)


def _run_bus(args, config) -> int:
    """The half or full bus: each controller decoupled, one per corner (controllers/decoupled.py)."""
    import controllers
    from controllers.decoupled import runs_per_corner
    from sim.analysis.bus_metrics import comparison_table, metric_table, metric_units
    from sim.analysis.seats import metric_units as seat_units, seat_comparison_table, seat_table
    from sim.config import dump_config
    from sim.suite.bus_episode import build_bus_controller, run_fast_bus_episode
    from sim.suite.roads import vehicle_road
    from sim.suite.vehicles import compile_bus

    vehicle, road = config.run.vehicle, config.run.road
    from controllers.coupled import COUPLED

    # --ctrl all: every decoupled controller, then the whole-vehicle ones (controllers/coupled.py).
    names = ([n for n in controllers.names() if runs_per_corner(controllers.controller_class(n))] + list(COUPLED)
             if config.run.controller == "all" else [config.run.controller])
    # Bad input fails before any work: a controller that cannot run per corner, the road
    # (a CSV with the wrong number of tracks), values MuJoCo refuses, the video options.
    built = {name: build_bus_controller(config, name) for name in names}
    vehicle_road(config, road, random=config.run.seed)
    _preview_check(config, built)
    model = compile_bus(config)
    if video_options.wants_rendering(args):
        video_options.check_video_arguments(args, model, config.simulation.duration_s)
    out = args.out or pathlib.Path("runs") / f"{vehicle}-{config.run.controller}-{road}"
    outputs.check_output_dir(out)
    kept = run_folder.files_to_keep(out, dump_config(config),  # an earlier run's video is never lost
                                    run_folder.written_files(names, args.video, args.still))

    corners = built[names[0]].corners
    with outputs.staged_output_dir(out, PROG) as staging:
        (staging / "config.yaml").write_text(dump_config(config))
        results = []
        for name in names:
            # The lean loop: bit for bit the dm_control Environment's episode (tests/test_bus_suite.py).
            result = run_fast_bus_episode(config, built[name])
            folder = staging if len(names) == 1 else staging / name
            folder.mkdir(exist_ok=True)
            _write_result(folder, result, {**metric_units(corners), **seat_units(config, len(corners) == 4)}, vehicle)
            results.append(result)
        video_options.write_video_outputs(args, config, [r for r in results if r.ok], staging,
                                          nested=len(names) > 1)
        table = (comparison_table(results, corners, config.simulation.duration_s) if len(results) > 1
                 else metric_table(results[0], corners, config.simulation.duration_s))
        if len(results) == 1 and results[0].ok and config.bus.seats:
            table += "\n\n" + seat_table(results[0].metrics, config)
        elif len(results) > 1 and config.bus.seats:  # --ctrl all: every controller's seats
            table += "\n\n" + seat_comparison_table(results, config)
        if len(names) > 1:
            (staging / "comparison.md").write_text(table + "\n")
        run_folder.keep(out, staging, kept)

    whole = sum(name in COUPLED for name in names)
    scheme = ("decoupled control" if not whole else "whole-vehicle control" if whole == len(names)
              else "decoupled and whole-vehicle control")
    print(f"{vehicle}, {road} road, {config.simulation.duration_s:g} s, {scheme}, force limit "
          f"{_limit_text(config.actuator.force_limit_n)} per corner, config {config.source}")
    return _report(table, out, results)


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
    }
    (folder / "metrics.json").write_text(json.dumps(document, indent=2) + "\n")


if __name__ == "__main__":
    sys.exit(main())
