"""What ``sim.run`` keeps when it runs again into an earlier run's folder.

``sim.run`` replaces its output folder (``sim.outputs``), and README promises that ``python -m
sim.run --config DIR/config.yaml`` reproduces the run of DIR. A file of the earlier run that the
new run does not write (its ``video.mp4`` or stills when the rerun has no ``--video`` / ``--still``,
a controller's folder of an earlier ``--ctrl all``) belongs to the earlier results, so it is never
deleted in passing:

- it is **kept** when the new run is the same run: its ``config.yaml`` is the earlier one, byte
  for byte, and every ``trace.csv`` it writes equals the earlier one (checked when it has run,
  before the folder is replaced), so the video still shows exactly these results;
- a run with **another config** is refused before any work (``UserError``, exit 2), in one line
  naming those files and how to go on (the options that write them again, or another ``--out``);
- a run with the same config whose traces **differ** from the earlier ones (the code changed
  since) is refused when it has run: the earlier folder stays as it was.
"""

from __future__ import annotations

import pathlib
import shutil
from collections.abc import Iterable, Sequence

from render import options as video_options
from sim.errors import UserError
from sim.outputs import read_manifest

_NAMES_SHOWN = 4


def written_files(names: Sequence[str], video: bool, stills: Iterable[float]) -> set[str]:
    """The files a run of controllers ``names`` may write (relative to its folder), as ``sim.run`` lays them out."""
    media = ([video_options.VIDEO_NAME] if video else []) + [video_options.still_name(t) for t in stills]
    per_run = ["trace.csv", "metrics.json", *media]
    if len(names) == 1:
        return {"config.yaml", *per_run}
    return {"config.yaml", "comparison.md", *(f"{name}/{file}" for name in names for file in per_run)}


def _shown(files: Sequence[str]) -> str:
    more = len(files) - _NAMES_SHOWN
    return ", ".join(files[:_NAMES_SHOWN]) + (f" and {more} more" if more > 0 else "")


def _inside(folder: pathlib.Path, relative: str) -> bool:
    """A plain file of ``folder`` itself: never a manifest's path that leads out of it (``../x``) or a link."""
    path = folder / relative
    return (not path.is_symlink() and path.is_file()
            and path.resolve().is_relative_to(folder.resolve()) and ".." not in pathlib.PurePosixPath(relative).parts)


def files_to_keep(out, config_text: str, written: set[str]) -> list[str]:
    """Before any work: the earlier run's files in ``out`` that this run (``config_text``, writing
    ``written``) does not write, to be kept (``keep``); none when ``out`` holds no earlier run.

    ``out`` must have passed ``sim.outputs.check_output_dir``: every file its manifest lists is unchanged.

    Raises:
        UserError: such files exist and this run's config is not the earlier run's.
    """
    folder = pathlib.Path(out)
    manifest = read_manifest(folder) or {}
    unwritten = sorted(path for path in manifest if path not in written and _inside(folder, path))
    if not unwritten:
        return []
    earlier = folder / "config.yaml"
    if "config.yaml" in manifest and earlier.is_file() and earlier.read_text() == config_text:
        return unwritten
    raise UserError(f"--out {str(out)!r}: holds {_shown(unwritten)} of an earlier run with another config, "
                    "which this run does not write; nothing was changed: give the options that write them "
                    "again (--video, --still T, the same --ctrl) or choose another --out")


def keep(out, staging: pathlib.Path, kept: Sequence[str]) -> None:
    """When the run is done, before ``staging`` replaces ``out``: copies ``kept`` into ``staging``
    if this run's traces are the earlier ones, byte for byte.

    Raises:
        UserError: a trace differs (the code changed since the earlier run); nothing was changed.
    """
    if not kept:
        return
    folder = pathlib.Path(out)
    traces = sorted(p.relative_to(staging).as_posix() for p in staging.rglob("trace.csv"))
    differ = [t for t in traces if not (folder / t).is_file() or (folder / t).read_bytes() != (staging / t).read_bytes()]
    if differ:
        raise UserError(f"--out {str(out)!r}: this run's {_shown(differ)} differs from the earlier run's with the "
                        f"same config (the code changed since?), and its {_shown(list(kept))} would no longer show "
                        "it; nothing was changed: give the options that write them again or choose another --out")
    for relative in kept:
        (staging / relative).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(folder / relative, staging / relative)
