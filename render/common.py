"""What render.compare and render.still share: their options and the episodes they run."""

from __future__ import annotations

import json
import pathlib

from render import options
from sim import cli
from sim.errors import UserError


def build_parser(prog: str, description: str, default_ctrl: str, out_help: str) -> cli.ArgumentParser:
    parser = cli.ArgumentParser(prog=prog, description=description)
    parser.add_argument("--ctrl", default=default_ctrl, metavar="A,B,...",
                        help="controllers, comma-separated, each in its own labelled view (default %(default)s)")
    parser.add_argument("--vehicle", metavar="NAME",
                        help="quarter_bus | half_bus | full_bus (default: run.vehicle of the config, the quarter bus)")
    parser.add_argument("--road", default="bump", help="road task: every road of sim.run (step | bump | iso | sine | "
                        "chirp | bumps | csv); a half or full bus: step | bump | pothole | kerb | rig | csv "
                        "(default %(default)s)")
    parser.add_argument("--duration", type=float, metavar="S", help="episode length in s")
    parser.add_argument("--seed", type=int, metavar="N", help="episode seed")
    parser.add_argument("--config", type=pathlib.Path, metavar="FILE", help="YAML config over configs/default.yaml")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                        help="override one config value (repeatable)")
    parser.add_argument("--weights", metavar="FILE", help="weights file of the nn controller")
    parser.add_argument("--plugin", action="append", default=[], metavar="MODULE|FILE.py",
                        help="import a module that registers your own controller (repeatable)")
    parser.add_argument("--out", type=pathlib.Path, metavar="FILE", help=out_help)
    options.add_video_arguments(parser, video_flag=False)
    return parser


def controller_names(text: str) -> list[str]:
    names = [name.strip() for name in text.split(",") if name.strip()]
    if not names:
        raise UserError(f"--ctrl {text!r}: give one or more controller names, comma-separated")
    if len(set(names)) != len(names):
        raise UserError(f"--ctrl {text!r}: a controller is named twice")
    return names


def load(args):
    """Resolves the config and builds the controllers: every bad input fails here, before any work.

    Returns:
        (config, {name: controller}).
    """
    from models import quarter_bus as qb
    from sim.config import load_config
    from sim.suite.episode import build_controller, check_controller_sections

    for plugin in args.plugin:
        cli.load_plugin(plugin)
    overrides = list(args.overrides)
    for key, value in (("run.road", args.road), ("run.vehicle", args.vehicle), ("simulation.duration_s", args.duration),
                       ("run.seed", args.seed), ("controllers.nn.weights", args.weights)):
        if value is not None:
            overrides.append(f"{key}={json.dumps(value)}")
    config = load_config(args.config, overrides)
    check_controller_sections(config)
    names = controller_names(args.ctrl)
    if config.run.vehicle == "quarter_bus":
        built = {name: build_controller(config, name) for name in names}
        model = qb.compile_model(config.plant, config.simulation.timestep_s, config.simulation.integrator)
    else:  # a half or full bus: each controller decoupled, one per corner; its road and model checked now
        from sim.suite.episode import build_bus_controller
        from sim.suite.roads import vehicle_road
        from sim.suite.vehicles import compile_bus

        built = {name: build_bus_controller(config, name) for name in names}
        vehicle_road(config, config.run.road, random=config.run.seed)
        model = compile_bus(config)
    options.check_video_arguments(args, model, config.simulation.duration_s)
    if not options.wants_rendering(args):
        from render import backend

        backend.probe(model)  # these entry points always render: no usable OpenGL fails now
    return config, built


def run(config, built: dict) -> list:
    """Runs each controller on the config's road (and vehicle); the results are labelled with their names."""
    from sim.suite.fast_episode import run_fast_bus_episode
    from sim.suite.episode import run_episode

    results = []
    for name, controller in built.items():
        if config.run.vehicle == "quarter_bus":
            result = run_episode(config, controller)
        else:
            result = run_fast_bus_episode(config, controller)
        result.controller = name
        results.append(result)
    return results
