"""``python -m render.ci_artifacts --out artifacts/``: the videos CI renders, and a manifest to check them.

Writes into --out (git-ignored ``artifacts/``):
  bump-pid.mp4                 the PID bus crossing the bump;
  compare-passive-pid.mp4      passive (left) and PID (right) on the same bump;
  full-bus-bump-pid.mp4        the full bus, decoupled PID, crossing the hump (side camera: it pitches);
  manifest.json                for each video: frames, width, height, fps, its views, vehicle and road.
Short and small (2 s, 640x360) so that CI renders them in seconds on a CPU;
tests/test_render_artifacts.py decodes and checks them.
"""

from __future__ import annotations

import json
import pathlib
import sys

from render import backend
from sim import cli, outputs
from sim.errors import UserError

PROG = "python -m render.ci_artifacts"
DURATION_S = 2.0
SIZE = (640, 360)
FPS = 30.0
CAMERA = "side"
VIDEOS = {  # file name -> (vehicle, road, controllers: one view each)
    "bump-pid.mp4": ("quarter_bus", "bump", ("pid",)),
    "compare-passive-pid.mp4": ("quarter_bus", "bump", ("passive", "pid")),
    "full-bus-bump-pid.mp4": ("full_bus", "bump", ("pid",)),
}


def build_parser() -> cli.ArgumentParser:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("artifacts"), metavar="DIR",
                        help="folder to write into (default %(default)s)")
    parser.add_argument("--duration", type=float, default=DURATION_S, metavar="S",
                        help="episode length in s (default %(default)s)")
    return parser


def main(argv: list[str] | None = None) -> int:
    return cli.run_entry_point(PROG, build_parser(), argv, _run)


def _run(args) -> int:
    from models import quarter_bus as qb
    from render import common, movie
    from render.frames import frame_count
    from sim.config import load_config

    if not 0 < args.duration <= 60:
        raise UserError(f"--duration {args.duration:g}: must be in (0, 60] s")
    configs = {vehicle: load_config(overrides=[f'run.vehicle="{vehicle}"', f'run.road="{road}"',
                                               f"simulation.duration_s={args.duration!r}"])
               for vehicle, road, _ in VIDEOS.values()}
    quarter = configs["quarter_bus"]
    backend.probe(qb.compile_model(quarter.plant, quarter.simulation.timestep_s))
    # The folder may hold other CI artifacts: they stay; a file of another's where one of ours goes refuses.
    ours = lambda relative: relative in (*VIDEOS, "manifest.json")  # noqa: E731
    outputs.check_output_dir(args.out, may_keep=lambda relative: not ours(relative))
    results = {}  # (vehicle, controller) -> its episode, run once for every video that shows it
    for vehicle, road, names in VIDEOS.values():
        for result in common.run(configs[vehicle], {n: n for n in names if (vehicle, n) not in results}):
            if not result.ok:
                raise UserError(f"{result.controller} on the {vehicle}'s {road}: {result.message}")
            results[vehicle, result.controller] = result
    width, height = SIZE
    manifest = {}
    folder = outputs.OutputFolder.open(args.out, PROG, may_keep=lambda relative: not ours(relative))
    for file_name, (vehicle, road, names) in VIDEOS.items():  # each file complete under its name, or absent
        temporary = folder.temporary(file_name)
        frames = movie.render_video(configs[vehicle], [results[vehicle, n] for n in names], temporary, width, height,
                                    FPS, CAMERA)
        folder.commit(temporary, file_name)
        columns, tile_w, tile_h = movie.layout(len(names), width, height)
        manifest[file_name] = {"frames": frames, "width": width, "height": height, "fps": FPS,
                               "duration_s": args.duration, "expected_frames": frame_count(args.duration, FPS),
                               "views": list(names), "columns": columns, "tile": [tile_w, tile_h], "camera": CAMERA,
                               "vehicle": vehicle, "road": road}
    folder.write_text("manifest.json", json.dumps(manifest, indent=2) + "\n")
    for file_name, entry in manifest.items():
        print(f"wrote {args.out / file_name}: {entry['frames']} frames of {width}x{height}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
