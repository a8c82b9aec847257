"""``python -m render.compare``: several controllers crossing the same bump, side by side in one MP4.

    python -m render.compare --ctrl passive,pid --road bump --out runs/compare-bump.mp4
    python -m render.compare --vehicle full_bus --ctrl passive,pid --road pothole --camera three_quarter

Each controller runs its own episode on the same road; its view is labelled
with its name, and the live plots of every view share their axes. Up to three
views sit side by side, more are tiled; the video has --video-size. A run that
diverged is left out of the video (its reason is printed) and the exit code is 1.
"""

from __future__ import annotations

import pathlib
import sys

from render import common
from sim import cli
from sim.errors import UserError

PROG = "python -m render.compare"


def build_parser() -> cli.ArgumentParser:
    return common.build_parser(PROG, __doc__.splitlines()[0], "passive,pid",
                               "the MP4 to write (default runs/compare-[<vehicle>-]<road>.mp4)")


def main(argv: list[str] | None = None) -> int:
    return cli.run_entry_point(PROG, build_parser(), argv, _run)


def _run(args) -> int:
    from render import movie, video
    from render.options import still_name

    vehicle = f"{args.vehicle}-" if args.vehicle not in (None, "quarter_bus") else ""
    out = args.out or pathlib.Path("runs") / f"compare-{vehicle}{args.road}.mp4"
    if out.suffix.lower() != ".mp4":
        raise UserError(f"--out {str(out)!r}: the file name must end in .mp4")
    config, built = common.load(args)
    video.check_writable(out, "--out")  # after the options are known good, before any simulation
    results = common.run(config, built)
    failed = [r for r in results if not r.ok]
    for result in failed:  # a diverged trace would freeze its view and swamp the shared axes
        print(f"{PROG}: {result.controller} on {result.road}: {result.message}; left out of the video",
              file=sys.stderr)
    results = [r for r in results if r.ok]
    if not results:
        return 1
    width, height = args.video_size_px
    frames = movie.render_video(config, results, out, width, height, args.video_fps, args.camera)
    written = [out]
    if args.still:
        paths = {t: out.with_name(f"{out.stem}-{still_name(t)}") for t in args.still}
        movie.render_stills(config, results, paths, width, height, args.camera)
        written.extend(paths.values())
    print(f"{', '.join(r.controller for r in results)} on the {args.road} road: {frames} frames of {width}x{height} "
          f"at {args.video_fps:g} fps")
    for path in written:
        print(f"wrote {path}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
