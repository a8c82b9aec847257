"""The replay of every vehicle is its simulated motion: joints from the trace, the road under each wheel its W."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # tests and entry points set it, never an import

import mujoco
import numpy as np
import pytest

from render.episodes import Episode, stage
from render.frames import FrameRenderer
from render.overlay import column
from render.road_meshes import profile
from render.scene import Scene, element
from sim.config import load_config

DURATION_S = 1.5  # the bump and the pothole are behind the rear wheels by then (6 m wheelbase, 10 m/s)


def _result(vehicle: str, controller: str, road: str, duration_s: float = DURATION_S):
    config = load_config(overrides=[f'run.vehicle="{vehicle}"', f"simulation.duration_s={duration_s}"])
    if vehicle == "quarter_bus":
        from sim.suite.fast_episode import run_fast_episode

        result = run_fast_episode(config, controller, road)
    else:
        from sim.suite.fast_episode import run_fast_bus_episode

        result = run_fast_bus_episode(config, controller, road)
    assert result.ok, result.message
    return result, config


@pytest.fixture(scope="module", params=[("quarter_bus", "bump"), ("quarter_bus", "iso"), ("half_bus", "bump"),
                                        ("full_bus", "pothole"), ("full_bus", "bump")], ids="-".join)
def episode(request):
    vehicle, road = request.param
    result, config = _result(vehicle, "pid", road)
    return Episode.from_results([result], config)[0]


@pytest.mark.render
def test_the_body_above_each_station_moves_by_its_traced_Y1(episode):
    """Set from the trace (Z, pitch and roll; the quarter bus's Y1), the body point above station s rises by
    the trace's Y1_s (ISO 8855 signs), and each wheel by Y2_s: what is drawn is what was simulated."""
    vehicle = episode.stage.vehicle
    with FrameRenderer([episode], 64, 64, "side") as renderer:
        model, data = renderer.model, renderer.data
        stations = vehicle.station_names
        imu = {s: model.site(element(s, "body_imu")).id for s in stations}
        wheel = {s: model.body(element(s, "wheel")).id for s in stations}
        renderer.set_state(0, 0.0)
        rest_imu = {s: data.site_xpos[imu[s], 2] for s in stations}
        rest_wheel = {s: data.xpos[wheel[s], 2] for s in stations}
        moved = 0.0
        for t in np.arange(0.0, DURATION_S, 0.05):
            row = episode.row(t)
            renderer.set_state(0, t)
            for s in stations:
                y1 = column(episode.trace, vehicle.column("Y1", s))[row]
                # Y1_s is the linearised motion; the rotation's second-order terms are ~x theta^2 / 2.
                assert data.site_xpos[imu[s], 2] - rest_imu[s] == pytest.approx(y1, abs=2e-5)
                assert data.xpos[wheel[s], 2] - rest_wheel[s] == pytest.approx(
                    column(episode.trace, vehicle.column("Y2", s))[row], abs=1e-12)
                moved = max(moved, abs(y1))
        assert moved > 1e-3, "the episode hardly moves the body: the check above proves nothing"


@pytest.mark.render
def test_the_drawn_road_under_each_wheel_is_its_traced_W(episode):
    """The track profiles the road is built from, at distance s ahead of the front wheels, are W_front(s / v);
    scrolled by v t, the profile under each wheel is that wheel's W_s of the trace (a rear one wheelbase /
    speed later; the quarter bus's one wheel at x = 0)."""
    shared = episode.stage
    vehicle, road = shared.vehicle, shared.road
    scene = Scene(shared.params, 64, 64, road, episode.duration_s)
    data = mujoco.MjData(scene.model)
    mujoco.mj_kinematics(scene.model, data)
    for s in vehicle.stations:
        x = data.xpos[scene.model.body(element(s.name, "wheel")).id, 0]  # the wheel's place in the world
        track = road.tracks["right" if s.y_m < 0 and "right" in road.tracks else "left"]
        distance = road.speed_m_s * episode.t + x - road.front_x_m
        drawn = profile(track, distance, road.speed_m_s, scene.world.level_behind)
        np.testing.assert_allclose(drawn, column(episode.trace, vehicle.column("W", s.name)), atol=1e-12)
    front = max(s.x_m for s in vehicle.stations)
    delayed = [s.name for s in vehicle.stations if s.x_m < front] or vehicle.station_names  # quarter bus: its one
    assert max(np.ptp(column(episode.trace, vehicle.column("W", s))) for s in delayed) > 0.01


def test_the_rig_is_no_travelled_road():
    """The four-post rig puts one road under every wheel at once: drawn as moving plates, not a road."""
    config = load_config(overrides=['run.vehicle="full_bus"', "simulation.duration_s=0.5"])
    assert stage(config, "rig", "full_bus").road is None
    assert stage(config, "bump", "full_bus").road is not None


@pytest.mark.render
@pytest.mark.parametrize("vehicle, camera", [("quarter_bus", "side"), ("full_bus", "three_quarter")])
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_sim_run_hook_writes_a_video_and_still(tmp_path, vehicle, camera):
    """options.write_video_outputs, which sim.run --video calls, draws a result of every vehicle."""
    import argparse

    from render import options, video

    road = "bump" if vehicle == "quarter_bus" else "pothole"
    result, config = _result(vehicle, "passive", road, 0.5)
    parser = argparse.ArgumentParser()
    options.add_video_arguments(parser)
    args = parser.parse_args(["--video", "--video-size", "160x96", "--video-fps", "20", "--still", "0.3",
                              "--camera", camera])
    shared = stage(config, road, vehicle)
    options.check_video_arguments(args, Scene(shared.params, 160, 96, shared.road, 0.5).model, 0.5)
    written = options.write_video_outputs(args, config, [result], tmp_path)
    assert sorted(p.name for p in written) == ["still-0.3s.png", "video.mp4"]
    frames = video.read_video(tmp_path / "video.mp4")
    assert frames.shape == (10, 96, 160, 3)
    assert np.abs(np.diff(frames.astype(int), axis=0)).mean(axis=(1, 2, 3)).min() > 0  # the road scrolls
