"""``python -m render.still``: one frame of an episode as a PNG (several controllers: tiled).

    python -m render.still --ctrl pid --road bump --time 0.35 --out docs/img/pid-bump.png
    python -m render.still --vehicle full_bus --ctrl pid --road pothole --time 0.5 --camera three_quarter

A run that diverges is reported on stderr, no PNG is written, and the exit code is 1.
"""

from __future__ import annotations

import math
import pathlib
import sys

from render import common
from sim import cli
from sim.errors import UserError

PROG = "python -m render.still"


def build_parser() -> cli.ArgumentParser:
    parser = common.build_parser(PROG, __doc__.splitlines()[0], "pid",
                                 "the PNG to write (default runs/still-[<vehicle>-]<ctrl>-<road>-<T>s.png)")
    parser.add_argument("--time", type=float, default=0.35, metavar="T",
                        help="time of the frame in s (default %(default)s: the wheel on the bump)")
    return parser


def main(argv: list[str] | None = None) -> int:
    return cli.run_entry_point(PROG, build_parser(), argv, _run)


def _run(args) -> int:
    from render import movie, video

    if not math.isfinite(args.time):
        raise UserError(f"--time {args.time!r}: must be a finite number of seconds")
    name = args.ctrl.replace(",", "-")
    vehicle = f"{args.vehicle}-" if args.vehicle not in (None, "quarter_bus") else ""
    out = args.out or pathlib.Path("runs") / f"still-{vehicle}{name}-{args.road}-{args.time:g}s.png"
    if out.suffix.lower() != ".png":
        raise UserError(f"--out {str(out)!r}: the file name must end in .png")
    config, built = common.load(args)
    duration = config.simulation.duration_s
    if not 0 <= args.time < duration:
        raise UserError(f"--time {args.time:g}: the time must be in [0, {duration:g}) s")
    video.check_writable(out, "--out")  # after the options are known good, before any simulation
    results = common.run(config, built)
    failed = [r for r in results if not r.ok]
    for result in failed:  # a frame of a diverged run shows a state that means nothing
        print(f"{PROG}: {result.controller} on {result.road}: {result.message}; no still written", file=sys.stderr)
    if failed:
        return 1
    width, height = args.video_size_px
    paths = {args.time: out, **{t: out.with_name(f"{out.stem}-{t:g}s.png") for t in args.still}}
    movie.render_stills(config, results, paths, width, height, args.camera)
    for path in paths.values():
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
