"""The full-bus replay is the simulated motion: joints from the trace, the road under each wheel its W_c."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # tests and entry points set it, never an import

import numpy as np
import pytest

from models import bus
from render import bus_scene
from render.bus_frames import BusEpisode, BusFrameRenderer
from sim.config import load_config
from sim.suite.bus_episode import run_fast_bus_episode


@pytest.fixture(scope="module", params=["pothole", "bump"])
def episode(request):
    config = load_config(overrides=['run.vehicle="full_bus"', "simulation.duration_s=1.5"])
    result = run_fast_bus_episode(config, "pid", request.param)
    assert result.ok, result.message
    return BusEpisode.from_results([result], config)[0]


def test_the_body_above_each_wheel_moves_by_its_traced_Y1(episode):
    """Set from Z, pitch and roll, the body point above corner c rises by the trace's Y1_c (ISO 8855 signs),
    and each wheel by Y2_c: what is drawn is what was simulated."""
    with BusFrameRenderer([episode], 64, 64, "side") as renderer:
        model, data = renderer.model, renderer.data
        imu = {c: model.site(bus.corner_name(c, "body_imu")).id for c in episode.corners}
        wheel = {c: model.body(bus.corner_name(c, "wheel")).id for c in episode.corners}
        renderer.set_state(0, 0.0)
        rest_imu = {c: data.site_xpos[imu[c], 2] for c in episode.corners}
        rest_wheel = {c: data.xpos[wheel[c], 2] for c in episode.corners}
        moved = 0.0
        for t in np.arange(0.0, 1.5, 0.05):
            row = episode.row(t)
            renderer.set_state(0, t)
            for c in episode.corners:
                y1 = episode.trace[f"Y1_{c}"][row]
                # Y1_c is the linearised motion; the rotation's second-order terms are ~x theta^2 / 2.
                assert data.site_xpos[imu[c], 2] - rest_imu[c] == pytest.approx(y1, abs=2e-5)
                assert data.xpos[wheel[c], 2] - rest_wheel[c] == pytest.approx(episode.trace[f"Y2_{c}"][row],
                                                                               abs=1e-12)
                moved = max(moved, abs(y1))
        assert moved > 1e-3, "the episode hardly moves the body: the check above proves nothing"


def test_the_drawn_road_under_each_wheel_is_its_traced_W(episode):
    """The track profiles the road is built from (sampled every 0.1 m) at distance s ahead of the front axle
    are W_front(s / v); scrolled by v t, the profile under each wheel is that wheel's W_c of the trace
    (the rear ones wheelbase / speed later)."""
    geometry = bus.corner_geometry_m(episode.params)
    speed, tracks = bus_scene.travelled_road(episode.road, episode.corners, geometry)
    front_x = max(x for x, _ in geometry.values())
    t = episode.t
    for c in episode.corners:
        track = tracks["left" if c.endswith("l") else "right"]
        s = speed * t + geometry[c][0] - front_x
        drawn = bus_scene._profile(track, s, speed)
        np.testing.assert_allclose(drawn, episode.trace[f"W_{c}"], atol=1e-12)
    assert np.ptp(episode.trace["W_rl"]) > 0.01


def test_the_rig_is_no_travelled_road():
    """The four-post rig puts one road under every wheel at once: drawn as moving plates, not a road."""
    config = load_config(overrides=['run.vehicle="full_bus"', "simulation.duration_s=0.5"])
    result = run_fast_bus_episode(config, "passive", "rig")
    (episode,) = BusEpisode.from_results([result], config)
    assert bus_scene.travelled_road(episode.road, episode.corners, bus.corner_geometry_m(episode.params)) is None


def test_sim_run_hook_writes_a_full_bus_video_and_still(tmp_path):
    """options.write_video_outputs, which sim.run --vehicle full_bus --video calls, draws a bus result."""
    import argparse

    from render import options, video
    from sim.suite.vehicles import compile_bus

    config = load_config(overrides=['run.vehicle="full_bus"', 'run.road="pothole"', "simulation.duration_s=0.5"])
    result = run_fast_bus_episode(config, "passive", "pothole")
    parser = argparse.ArgumentParser()
    options.add_video_arguments(parser)
    args = parser.parse_args(["--video", "--video-size", "160x96", "--video-fps", "20", "--still", "0.3",
                              "--camera", "three_quarter"])
    options.check_video_arguments(args, compile_bus(config), 0.5)
    written = options.write_video_outputs(args, config, [result], tmp_path)
    assert sorted(p.name for p in written) == ["still-0.3s.png", "video.mp4"]
    frames = video.read_video(tmp_path / "video.mp4")
    assert frames.shape == (10, 96, 160, 3)
    assert np.abs(np.diff(frames.astype(int), axis=0)).mean(axis=(1, 2, 3)).min() > 0  # the road scrolls
