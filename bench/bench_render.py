"""Rendering speed: ms per frame to render and to encode a video, and the total vs real time.

    python bench/bench_render.py [--size 1280x720] [--fps 30] [--ctrl pid] [--camera side]
    python bench/bench_render.py --vehicle full_bus [--road pothole] [--camera three_quarter]

Runs one episode (the quarter bus on the bump, or a half or full bus with
decoupled control on --road, the pothole by default; its duration from the
config, 5 s by default), then times three things on the same frames:
  render   frames drawn and read back, nothing encoded;
  encode   the frames already in memory encoded to MP4 (libx264, render/video.py);
  total    what ``sim.run --video`` does: render and encode streamed together.
The target is total <= the episode's duration (real time). The load of the
machine is printed too: figures taken while other jobs run are slower (the
render's CPU time, all of llvmpipe's threads, changes less with the load).
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import tempfile
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="1280x720", help="WxH, pixels")
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--ctrl", default="pid")
    parser.add_argument("--camera", default="side")
    parser.add_argument("--vehicle", default="quarter_bus", choices=("quarter_bus", "half_bus", "full_bus"))
    parser.add_argument("--road", help="road task (default: bump for the quarter bus, pothole for a bus)")
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.size.lower().split("x"))

    from render import movie, video
    from render.episodes import Episode
    from render.frames import FrameRenderer, frame_times
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_bus_episode
    from sim.suite.episode import run_episode

    bus = args.vehicle != "quarter_bus"
    road = args.road or ("pothole" if bus else "bump")
    config = load_config(overrides=[f'run.road="{road}"', f'run.vehicle="{args.vehicle}"'])
    started = time.perf_counter()
    result = run_fast_bus_episode(config, args.ctrl, road) if bus else run_episode(config, args.ctrl, road)
    simulate_s = time.perf_counter() - started
    duration = config.simulation.duration_s
    times = frame_times(duration, args.fps)
    load = os.getloadavg()[0]
    print(f"{args.vehicle}, {args.ctrl} on the {road}, {duration:g} s at {args.fps:g} fps: {len(times)} frames of "
          f"{width}x{height}, camera {args.camera}; {os.cpu_count()} CPUs, load average {load:.2f}")
    print(f"simulate  {simulate_s:6.2f} s (not part of the rendering figures)")

    renderer = FrameRenderer(Episode.from_results([result], config), width, height, args.camera)
    with renderer:
        renderer.render(0, 0.0)  # first frame compiles shaders: not timed
        started, cpu_started = time.perf_counter(), time.process_time()
        frames = [renderer.render(0, t).copy() for t in times]
        render_s, render_cpu_s = time.perf_counter() - started, time.process_time() - cpu_started
    with tempfile.TemporaryDirectory() as folder:
        started = time.perf_counter()
        video.write_video(pathlib.Path(folder) / "encode.mp4", frames, width, height, args.fps)
        encode_s = time.perf_counter() - started
        del frames
        started = time.perf_counter()
        movie.render_video(config, [result], pathlib.Path(folder) / "total.mp4", width, height,
                           args.fps, args.camera)
        total_s = time.perf_counter() - started

    n = len(times)
    print(f"scene     {renderer._scene.ngeom} geoms, shadow map {renderer.model.vis.quality.shadowsize} px")
    print(f"render    {render_s:6.2f} s  {1000 * render_s / n:6.1f} ms/frame "
          f"({1000 * render_cpu_s / n:.1f} ms of CPU a frame, all threads: less sensitive to other jobs)")
    print(f"encode    {encode_s:6.2f} s  {1000 * encode_s / n:6.1f} ms/frame")
    verdict = "within" if total_s <= duration else "SLOWER than"
    print(f"total     {total_s:6.2f} s  {1000 * total_s / n:6.1f} ms/frame "
          f"(render + encode streamed, context set-up included): {total_s / duration:.2f} x real time, "
          f"{verdict} real time")
    if bus:
        _against_quarter(result, config, width, height, args)
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0


def _against_quarter(result, config, width, height, args, batches: int = 5, frames: int = 30) -> None:
    """The bus's render against the quarter bus's (PID on the bump, side camera) in this one process.

    Batches of frames alternate between the two, so that other jobs on the machine slow both alike:
    the ratio of their CPU times a frame holds when the wall times do not.
    """
    from render.episodes import Episode
    from render.frames import FrameRenderer
    from sim.config import load_config
    from sim.suite.episode import run_episode

    quarter_config = load_config(overrides=['run.road="bump"'])
    quarter = run_episode(quarter_config, args.ctrl, "bump")
    renderers = {"quarter bus": FrameRenderer(Episode.from_results([quarter], quarter_config), width, height, "side"),
                 args.vehicle.replace("_", " "): FrameRenderer(Episode.from_results([result], config), width, height,
                                                               args.camera)}
    cpu = {name: [] for name in renderers}
    for _ in range(batches):
        for name, renderer in renderers.items():
            renderer._context.make_current()
            renderer.render(0, 0.0)
            started = time.process_time()
            for k in range(frames):
                renderer.render(0, 0.2 + k / args.fps)
            cpu[name].append((time.process_time() - started) / frames)
    for renderer in renderers.values():
        renderer.close()
    (q_name, q), (b_name, b) = ((name, sorted(v)[len(v) // 2]) for name, v in cpu.items())
    print(f"against   {b_name} {1000 * b:.1f} ms of CPU a frame ({args.camera}), {q_name} {1000 * q:.1f} (side), "
          f"alternating in this process: {b / q:.2f} x the quarter bus")


if __name__ == "__main__":
    sys.exit(main())
