"""Pixel hashes of fixed frames: a refactor of render/ keeps every picture (issue 21).

    MUJOCO_GL=egl python bench/render_hashes.py --save /tmp/render-before
    MUJOCO_GL=egl python bench/render_hashes.py --against /tmp/render-before

Draws fixed frames through the project's own entry points (``render.still``, whose views, cameras
and options are those of every video, and the Gymnasium environments' ``render()``) and prints the
sha256 of each frame's pixel array. ``--save`` keeps the hashes and the arrays; ``--against``
compares with a saved run and, for a frame whose hash differs, prints the largest absolute
difference of a channel and how many channels differ. Exit code 1 when any frame differs.
Small frames and 1 s episodes: about a minute on two shared cores (Mesa llvmpipe).
"""

from __future__ import annotations

import argparse
import fnmatch
import hashlib
import json
import os
import pathlib
import sys
import tempfile

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))

SIZE = "640x360"
# name -> (vehicle, controllers, road, camera, times in s, size)
STILLS = {
    "quarter_bump_pid": ("quarter_bus", "pid", "bump", "side", (0.2, 0.35, 0.6), SIZE),
    "half_bump_pid": ("half_bus", "pid", "bump", "side", (0.2, 0.35, 0.6), SIZE),
    "full_bump_pid": ("full_bus", "pid", "bump", "side", (0.2, 0.35, 0.6), SIZE),
    "quarter_bump_pid_720p": ("quarter_bus", "pid", "bump", "side", (0.35,), "1280x720"),
    "full_bump_pid_720p": ("full_bus", "pid", "bump", "side", (0.35,), "1280x720"),
    "quarter_compare": ("quarter_bus", "passive,pid", "bump", "side", (0.35,), SIZE),
    "full_compare": ("full_bus", "passive,pid", "bump", "side", (0.35,), SIZE),  # narrow tiles: wider fov
    "quarter_iso": ("quarter_bus", "passive", "iso", "side", (0.3,), SIZE),
    "quarter_step_three_quarter": ("quarter_bus", "pid", "step", "three_quarter", (0.3,), SIZE),
    "full_pothole_three_quarter": ("full_bus", "pid", "pothole", "three_quarter", (0.5,), SIZE),
    "full_kerb": ("full_bus", "passive", "kerb", "side", (0.5,), SIZE),
    "full_rig": ("full_bus", "passive", "rig", "side", (0.3,), SIZE),
    "half_iso": ("half_bus", "passive", "iso", "side", (0.3,), SIZE),
}
DURATION_S = 1.0


def frames(only: str = "*") -> dict:
    """{frame name: (height, width, 3) uint8} of the cases whose name matches the glob ``only``."""
    import mediapy

    from render import still

    out = {}
    with tempfile.TemporaryDirectory() as folder:
        for name, (vehicle, ctrl, road, camera, times, size) in STILLS.items():
            if not fnmatch.fnmatch(name, only):
                continue
            path = pathlib.Path(folder) / f"{name}.png"
            argv = ["--vehicle", vehicle, "--ctrl", ctrl, "--road", road, "--camera", camera,
                    "--duration", str(DURATION_S), "--video-size", size, "--time", str(times[0]), "--out", str(path)]
            for t in times[1:]:
                argv += ["--still", str(t)]
            code = still.main(argv)
            if code != 0:
                raise SystemExit(f"render.still {' '.join(argv)}: exit code {code}")
            out[f"{name}@{times[0]:g}"] = mediapy.read_image(path)
            for t in times[1:]:
                out[f"{name}@{t:g}"] = mediapy.read_image(path.with_name(f"{path.stem}-{t:g}s.png"))
    if fnmatch.fnmatch("env", only):
        out.update(_env_frames())
    return out


def _env_frames() -> dict:
    """The Gymnasium environment's frames (``render.live``): at rest and after 8 steps of full force."""
    import gymnasium as gym
    import numpy as np

    import sim.envs  # noqa: F401  (registers the ids)

    out = {}
    for env_id in ("quarter_bus/Bump-v0", "quarter_bus/Step-v0"):
        env = gym.make(env_id, render_mode="rgb_array", episode_s=0.5)
        env.reset(seed=3)
        out[f"env {env_id}@rest"] = env.render()
        for _ in range(8):
            env.step(np.array([1.0], dtype=np.float32))
        out[f"env {env_id}@8 steps"] = env.render()
        env.close()
    return out


def main(argv=None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--save", type=pathlib.Path, metavar="DIR", help="keep hashes.json and frames.npz here")
    parser.add_argument("--against", type=pathlib.Path, metavar="DIR", help="compare with a --save folder")
    parser.add_argument("--only", default="*", metavar="GLOB", help="only these cases (names of STILLS, or env)")
    args = parser.parse_args(argv)
    import numpy as np

    drawn = frames(args.only)
    hashes = {name: hashlib.sha256(np.ascontiguousarray(f).tobytes()).hexdigest() for name, f in drawn.items()}
    for name, digest in hashes.items():
        print(f"{digest}  {name} {drawn[name].shape}")
    if args.save:
        args.save.mkdir(parents=True, exist_ok=True)
        (args.save / "hashes.json").write_text(json.dumps(hashes, indent=1) + "\n")
        np.savez_compressed(args.save / "frames.npz", **{k.replace("/", "|"): v for k, v in drawn.items()})
    if not args.against:
        return 0
    before = json.loads((args.against / "hashes.json").read_text())
    arrays = np.load(args.against / "frames.npz")
    differ = 0
    if args.only != "*":  # a subset: only its frames are compared
        before = {name: digest for name, digest in before.items() if name in hashes}
    for name in sorted(set(before) | set(hashes)):
        if before.get(name) == hashes.get(name):
            continue
        differ += 1
        if name not in before or name not in hashes:
            print(f"DIFFERS {name}: only in {'the new run' if name in hashes else 'the saved run'}")
            continue
        old, new = arrays[name.replace("/", "|")].astype(int), drawn[name].astype(int)
        if old.shape != new.shape:
            print(f"DIFFERS {name}: shape {old.shape} -> {new.shape}")
            continue
        delta = np.abs(old - new)
        print(f"DIFFERS {name}: max abs difference {delta.max()}, {int((delta > 0).sum())} of {delta.size} "
              f"channels differ")
    print(f"{len(hashes) - differ} of {len(set(before) | set(hashes))} frames identical")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
