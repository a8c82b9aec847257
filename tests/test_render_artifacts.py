"""The CI videos: they decode (with ffmpeg; mediapy.read_video 1.2.7 cannot drive ffmpeg 9), have the frames and size asked, and show what the simulation did.

Checks a fresh run of ``render.ci_artifacts`` (1 s episodes, 640x360: a few
seconds on a CPU), and the videos that ``.ci/run`` rendered into ``artifacts/``
(skipped, with the reason printed, where that folder has not been rendered).
Rendering needs an OpenGL backend (MUJOCO_GL=egl: libegl1 + libgl1-mesa-dri);
without one these tests fail with the backend's one-line message, never skip.
"""

import json
import os
import pathlib

os.environ.setdefault("MUJOCO_GL", "egl")  # tests and entry points set it, never an import

import numpy as np
import pytest

from render import ci_artifacts, video

DURATION_S = 1.0
AFTER_BUMP_S = 0.6  # the bump (2 m ahead, 3 m long, 10 m/s) is behind the wheel after 0.5 s


CI_FOLDER = pathlib.Path(__file__).resolve().parent.parent / "artifacts"


@pytest.fixture(scope="module", params=["fresh", "ci"])
def artifacts(request, tmp_path_factory):
    if request.param == "fresh":
        folder = tmp_path_factory.mktemp("artifacts")
        code = ci_artifacts.main(["--out", str(folder), "--duration", str(DURATION_S)])
        assert code == 0, "render.ci_artifacts failed: see its one-line error above"
    else:
        folder = CI_FOLDER
        if not (folder / "manifest.json").exists():
            pytest.skip(f"{folder} holds no CI videos: .ci/run renders them with "
                        "`python -m render.ci_artifacts --out artifacts/` before the tests")
    manifest = json.loads((folder / "manifest.json").read_text())
    videos = {name: video.read_video(folder / name) for name in manifest}  # decodes, or raises
    return folder, manifest, videos


def _bus_region(frame, tile, index=0, columns=1):
    """The middle of view ``index``, where the bus and the wheel are and no overlay is drawn."""
    w, h = tile
    r, c = divmod(index, columns)
    view = frame[r * h:(r + 1) * h, c * w:(c + 1) * w]
    return view[int(0.15 * h):int(0.55 * h), int(0.3 * w):int(0.7 * w)].astype(int)


@pytest.mark.parametrize("name", list(ci_artifacts.VIDEOS))
def test_video_decodes_with_frames_and_size_asked(artifacts, name):
    _, manifest, videos = artifacts
    entry, frames = manifest[name], videos[name]
    assert entry["frames"] == entry["expected_frames"] == round(entry["duration_s"] * ci_artifacts.FPS)
    assert frames.shape == (entry["expected_frames"], entry["height"], entry["width"], 3)
    assert (entry["width"], entry["height"]) == ci_artifacts.SIZE


def test_consecutive_frames_differ_where_the_bus_moves(artifacts):
    _, manifest, videos = artifacts
    frames = videos["bump-pid.mp4"]
    tile = manifest["bump-pid.mp4"]["tile"]
    fps = ci_artifacts.FPS
    for t in (0.25, 0.35, 0.45):  # the wheel on the bump
        k = int(t * fps)
        change = np.abs(_bus_region(frames[k + 1], tile) - _bus_region(frames[k], tile)).mean()
        assert change > 1.0, f"frames {k} and {k + 1} are alike where the bus moves ({change:.2f})"


def test_passive_and_pid_differ_at_the_same_instant_after_the_bump(artifacts):
    _, manifest, videos = artifacts
    entry = manifest["compare-passive-pid.mp4"]
    assert entry["views"] == ["passive", "pid"] and entry["columns"] == 2
    frame = videos["compare-passive-pid.mp4"][int(AFTER_BUMP_S * ci_artifacts.FPS)]
    passive = _bus_region(frame, entry["tile"], 0, entry["columns"])
    pid = _bus_region(frame, entry["tile"], 1, entry["columns"])
    difference = np.abs(passive - pid).mean()
    assert difference > 1.0, f"the passive and the PID bus look alike after the bump ({difference:.2f})"


def test_no_temporary_file_is_left(artifacts):
    folder, manifest, _ = artifacts
    assert sorted(p.name for p in folder.iterdir()) == sorted([*manifest, "manifest.json"])
