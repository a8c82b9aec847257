"""Video options and the render entry points: every bad input is one line, exit 2, no file left."""

import argparse
import re
import os

os.environ.setdefault("MUJOCO_GL", "egl")  # tests and entry points set it, never an import

import pytest

from models import quarter_bus as qb
from render import backend, compare, options, still, video
from sim.config import load_config
from sim.errors import UserError


@pytest.fixture(scope="module")
def model():
    return qb.compile_model(load_config().plant, 0.001)


def _args(argv):
    parser = argparse.ArgumentParser()
    options.add_video_arguments(parser)
    return parser.parse_args(argv)


@pytest.mark.parametrize("size, message", [
    ("1280", "expected WxH"), ("axb", "expected WxH"), ("641x480", "even"), ("16x16", "32..3840"),
    ("8000x720", "32..3840"), ("1280x0", "height 32..2160"),
], ids=["no-x", "letters", "odd", "tiny", "huge", "zero"])
def test_bad_size(model, size, message):
    with pytest.raises(UserError, match=message):
        options.check_video_arguments(_args(["--video-size", size]), model)


@pytest.mark.parametrize("fps", ["0", "-5", "1000", "nan"])
def test_bad_fps(model, fps):
    with pytest.raises(UserError, match="--video-fps .* must be > 0 and <= 240"):
        options.check_video_arguments(_args(["--video-fps", fps]), model)


def test_unknown_camera_lists_the_cameras(model):
    with pytest.raises(UserError, match="--camera 'top': unknown camera; choose one of: side, three_quarter"):
        options.check_video_arguments(_args(["--camera", "top"]), model)


@pytest.mark.parametrize("t", ["-1", "5", "inf"])
def test_still_outside_the_episode(model, t):
    with pytest.raises(UserError, match=r"--still .*: the time must be in \[0, 5\) s"):
        options.check_video_arguments(_args(["--still", t]), model, duration_s=5.0)


def test_good_arguments_pass_and_parse_the_size(model):
    args = _args(["--video", "--video-size", "320x180", "--camera", "three_quarter"])
    options.check_video_arguments(args, model, 5.0)
    assert args.video_size_px == (320, 180)


def test_unknown_backend_is_one_line(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "vulkan")
    with pytest.raises(backend.RenderBackendError, match="MUJOCO_GL='vulkan' is not an offscreen backend"):
        backend.create_context(64, 64)


def test_missing_backend_names_it_and_what_to_install(monkeypatch):
    monkeypatch.setattr(backend, "_BACKENDS", {"egl": ("no_such_gl_module", "install libegl1")})
    monkeypatch.setenv("MUJOCO_GL", "egl")
    with pytest.raises(backend.RenderBackendError, match=r"^MUJOCO_GL=egl: cannot create .*; install libegl1$"):
        backend.create_context(64, 64)


@pytest.mark.parametrize("entry, argv, message", [
    (compare, ["--video-size", "100x"], "--video-size '100x': expected WxH"),
    (compare, ["--camera", "nope"], "--camera 'nope': unknown camera"),
    (compare, ["--video-fps", "0"], "--video-fps 0: must be > 0"),
    (compare, ["--ctrl", "passive,nonesuch"], "nonesuch"),
    (compare, ["--out", "x.avi"], "must end in .mp4"),
    (still, ["--time", "7"], r"--time 7: the time must be in \[0, 5\) s"),
    (still, ["--out", "x.jpg"], "must end in .png"),
], ids=["size", "camera", "fps", "controller", "suffix", "time", "png"])
def test_entry_point_errors_are_one_line_exit_2(capsys, tmp_path, monkeypatch, entry, argv, message):
    monkeypatch.chdir(tmp_path)
    assert entry.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"{entry.PROG}: error: ")
    assert re.search(message, err), err
    assert list(tmp_path.iterdir()) == []  # nothing written, not even runs/


def test_unwritable_out_is_one_line(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert compare.main(["--out", str(blocker / "x.mp4")]) == 2
    assert "cannot write there" in capsys.readouterr().err


def test_failed_encoding_leaves_no_partial_file(tmp_path):
    def frames():
        import numpy as np
        yield np.zeros((64, 64, 3), np.uint8)
        raise RuntimeError("renderer failed")

    target = tmp_path / "v.mp4"
    with pytest.raises(RuntimeError, match="renderer failed"):
        video.write_video(target, frames(), 64, 64, 10)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.render
def test_sim_run_hook_writes_video_and_still_beside_the_trace(tmp_path):
    from sim.suite.episode import run_episode

    config = load_config(overrides=['run.road="bump"', "simulation.duration_s=0.5"])
    result = run_episode(config, "passive", "bump")
    result.controller = "passive"
    args = _args(["--video", "--video-size", "160x96", "--video-fps", "20", "--still", "0.3"])
    options.check_video_arguments(args, qb.compile_model(config.plant, 0.001), 0.5)
    written = options.write_video_outputs(args, config, [result], tmp_path)
    assert sorted(p.name for p in written) == ["still-0.3s.png", "video.mp4"]
    assert video.read_video(tmp_path / "video.mp4").shape == (10, 96, 160, 3)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["still-0.3s.png", "video.mp4"]


@pytest.mark.render
def test_render_compare_leaves_a_diverged_run_out(tmp_path, capsys):
    from render import compare

    out = tmp_path / "cmp.mp4"
    code = compare.main(["--ctrl", "pid,nn", "--road", "bump", "--config", "configs/paper.yaml", "--duration", "0.5",
                         "--video-size", "320x180", "--video-fps", "10", "--out", str(out)])
    assert code == 1
    captured = capsys.readouterr()
    assert "nn on bump: diverged at t=" in captured.err and "left out of the video" in captured.err
    assert out.exists() and captured.out.startswith("pid on the bump road")


@pytest.mark.parametrize("entry, argv, message", [
    (still, ["--vehicle", "full_bus", "--road", "gravel"], "'gravel' must be one of"),
    (still, ["--vehicle", "lorry"], "lorry"),
    (compare, ["--vehicle", "full_bus", "--road", "pothole", "--camera", "suspension"],
     "--camera 'suspension': unknown camera; choose one of: side, three_quarter"),
    (still, ["--vehicle", "half_bus", "--road", "kerb", "--set", 'roads.kerb.side="right"'], "right"),
], ids=["road", "vehicle", "camera", "kerb-side"])
def test_bus_entry_point_errors_are_one_line_exit_2(capsys, tmp_path, monkeypatch, entry, argv, message):
    monkeypatch.chdir(tmp_path)
    assert entry.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert re.search(re.escape(message), err), err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.render
def test_render_still_of_the_full_bus_on_the_pothole(tmp_path, capsys):
    """--vehicle full_bus runs decoupled control per corner and draws the bus (not the quarter bus)."""
    import mediapy
    import numpy as np

    out = tmp_path / "bus.png"
    code = still.main(["--vehicle", "full_bus", "--ctrl", "pid", "--road", "pothole", "--duration", "0.6",
                       "--time", "0.5", "--video-size", "320x180", "--camera", "three_quarter", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    image = mediapy.read_image(out)
    assert image.shape == (180, 320, 3)
    assert capsys.readouterr().out.strip() == f"wrote {out}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bus.png"]
    assert np.ptp(image[: int(0.7 * 180)].reshape(-1, 3), axis=0).max() > 100  # a picture, not a blank
