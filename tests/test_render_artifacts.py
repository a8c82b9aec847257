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

pytestmark = pytest.mark.render

DURATION_S = 1.0
AFTER_BUMP_S = 0.6  # the bump (2 m ahead, 3 m long, 10 m/s) is behind the wheel after 0.5 s


CI_FOLDER = pathlib.Path(__file__).resolve().parent.parent / "artifacts"
# every test reads the module fixture, whose fresh half renders the videos: 3.6 s of CPU (pyproject.toml markers)
pytestmark = pytest.mark.slow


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


def _body_height_px(frames, tile):
    """Row of the body paint's centroid in the upper middle of each frame (image rows grow downwards).

    Only the orange body shell is counted, so the scrolling road, posts and tyre
    marks (which move whatever the bus does) do not enter it.
    """
    w, h = tile
    upper = frames[:, : int(0.45 * h), int(0.2 * w): int(0.8 * w)].astype(int)
    red, green, blue = upper[..., 0], upper[..., 1], upper[..., 2]
    paint = (red > 150) & (green > 90) & (green < 170) & (blue < 80)
    rows = np.arange(upper.shape[1])[None, :, None]
    return (paint * rows).sum(axis=(1, 2)) / np.maximum(paint.sum(axis=(1, 2)), 1)


def _Y1_at_frames(controller, manifest_entry):
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_episode

    config = load_config(overrides=[f"simulation.duration_s={manifest_entry['duration_s']!r}"])
    trace = run_fast_episode(config, controller, "bump").trace
    t = np.arange(manifest_entry["frames"]) / manifest_entry["fps"]
    return trace.Y1[np.minimum(np.round(t / (trace.t[1] - trace.t[0])).astype(int), len(trace) - 1)]


def test_the_bus_in_the_video_moves_as_the_simulation_says(artifacts):
    """The body's height in the frames follows the PID run's Y1 (and not the passive run's):
    consecutive frames differ where the bus moves, and only as the bus moves."""
    _, manifest, videos = artifacts
    entry = manifest["bump-pid.mp4"]
    height = _body_height_px(videos["bump-pid.mp4"], entry["tile"])
    assert np.ptp(height) > 3.0, f"the body hardly moves in the video ({np.ptp(height):.2f} px)"
    own = np.corrcoef(height, _Y1_at_frames("pid", entry))[0, 1]
    other = np.corrcoef(height, _Y1_at_frames("passive", entry))[0, 1]
    assert own < -0.85, f"the body's height does not follow the simulated Y1 (correlation {own:.2f})"
    assert own < other - 0.3, f"the video fits another run as well ({own:.2f} against {other:.2f})"


def test_passive_and_pid_differ_at_the_same_instant_after_the_bump(artifacts):
    _, manifest, videos = artifacts
    entry = manifest["compare-passive-pid.mp4"]
    assert entry["views"] == ["passive", "pid"] and entry["columns"] == 2
    frame = videos["compare-passive-pid.mp4"][int(AFTER_BUMP_S * ci_artifacts.FPS)]
    passive = _bus_region(frame, entry["tile"], 0, entry["columns"])
    pid = _bus_region(frame, entry["tile"], 1, entry["columns"])
    difference = np.abs(passive - pid).mean()
    assert difference > 1.0, f"the passive and the PID bus look alike after the bump ({difference:.2f})"


BUS_VIDEO = "full-bus-bump-pid.mp4"


def _body_line(frames):
    """Slope (image rows per column) and middle row of the body's side, per frame.

    In each column the body's upper paint runs from the roof edge down to the
    skirt; the midpoint of those two edges, fitted with a straight line over the
    ~480 columns that the body covers in nearly every frame, resolves a fraction
    of a pixel. The bus's front is on the left of the side view, so a nose-down
    pitch makes the slope negative, and heave up makes the middle row smaller.
    """
    h = frames.shape[1]
    upper = frames[:, : int(0.45 * h)].astype(int)
    red, green, blue = upper[..., 0], upper[..., 1], upper[..., 2]
    paint = (red > 150) & (green > 90) & (green < 170) & (blue < 80)
    columns = np.where(paint.any(axis=1).mean(axis=0) > 0.9)[0]
    assert len(columns) > 200, f"the body is not in the upper middle of the frames ({len(columns)} columns)"
    lo, hi = columns.min() + 8, columns.max() - 8
    x = np.arange(lo, hi) - 0.5 * (lo + hi)
    slopes, middles = [], []
    for frame in paint[:, :, lo:hi]:
        seen = frame.any(axis=0)
        top = np.argmax(frame, axis=0)
        bottom = frame.shape[0] - np.argmax(frame[::-1], axis=0)
        slope, middle = np.polyfit(x[seen], 0.5 * (top + bottom)[seen].astype(float), 1)
        slopes.append(slope)
        middles.append(middle)
    return np.array(slopes), np.array(middles), hi - lo


def _bus_trace_at_frames(controller, entry, shift_s=0.0):
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_bus_episode

    config = load_config(overrides=[f'run.vehicle="{entry["vehicle"]}"',
                                    f"simulation.duration_s={entry['duration_s']!r}"])
    trace = run_fast_bus_episode(config, controller, entry["road"]).trace
    t = np.arange(entry["frames"]) / entry["fps"] + shift_s
    rows = np.clip(np.round(t / (trace.t[1] - trace.t[0])).astype(int), 0, len(trace) - 1)
    return trace.pitch[rows], trace.Z[rows]


def test_the_full_bus_in_the_video_pitches_and_heaves_as_the_simulation_says(artifacts):
    """The body's tilt in the frames follows the PID run's pitch and its height the heave Z; a passive
    run, or the same run 0.1 s early or late, fits worse: the frames show this run's motion, in time."""
    _, manifest, videos = artifacts
    entry = manifest[BUS_VIDEO]
    assert (entry["vehicle"], entry["road"], entry["camera"]) == ("full_bus", "bump", "side")
    slopes, middles, span = _body_line(videos[BUS_VIDEO])
    assert np.ptp(slopes) * span > 3.0, f"the body hardly pitches in the video ({np.ptp(slopes) * span:.2f} px)"
    assert np.ptp(middles) > 1.0, f"the body hardly heaves in the video ({np.ptp(middles):.2f} px)"
    pitch, heave = _bus_trace_at_frames("pid", entry)
    own_pitch, own_heave = np.corrcoef(slopes, pitch)[0, 1], np.corrcoef(middles, heave)[0, 1]
    assert own_pitch < -0.9, f"the body's tilt does not follow the simulated pitch (correlation {own_pitch:.2f})"
    assert own_heave < -0.9, f"the body's height does not follow the simulated heave (correlation {own_heave:.2f})"
    for other, shift in (("passive", 0.0), ("pid", 0.1), ("pid", -0.1)):
        other_pitch = np.corrcoef(slopes, _bus_trace_at_frames(other, entry, shift)[0])[0, 1]
        assert own_pitch < other_pitch - 0.1, \
            f"the video fits {other} shifted {shift:+g} s as well ({own_pitch:.2f} against {other_pitch:.2f})"


def test_no_temporary_file_is_left(artifacts):
    folder, manifest, _ = artifacts
    from sim.outputs import MARKER  # the project's manifest of what it wrote (sim.outputs)

    assert sorted(p.name for p in folder.iterdir()) == sorted([*manifest, "manifest.json", MARKER])
