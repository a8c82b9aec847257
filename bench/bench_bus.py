"""A 5-s full-bus decoupled-PID episode through ``sim.run``'s loop next to the bare ``mj_step`` loop of
the same model, measured in the same run.

    python bench/bench_bus.py [--vehicle full_bus] [--road pothole] [--ctrl pid] [--repeats R] [--breakdown]

Prints, per physics step (best of R repeats, each one whole 5-s episode = 5000 steps at 1 ms):
  bare mj_step        mujoco.mj_step on the compiled bus model, nothing else
  lean loop           sim.suite.fast_episode.run_fast_bus_episode's control loop (result.cpu_time_s):
                      road plates, four PID corners, trace rows
  lean episode        the whole call sim.run makes: environment build, loop, trace and metrics
  dm_control episode  sim.suite.episode.run_episode (the Environment; bit for bit the lean one)
and each one's ratio to the bare step. Target (issue 10): the lean episode <= 3x the bare loop.
``--breakdown`` also prints the CPU cost of each piece of the lean loop's step, us per call.

Each figure is the process's CPU time (``time.process_time``), so that the other
programs of a shared machine, which take the cores away for a while, do not
count; the wall-clock figures are printed beside them. The repeats interleave
the four, so a slow moment of the machine costs each alike.
"""

from __future__ import annotations

import argparse
import os
import sys
import time


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vehicle", default="full_bus", choices=("half_bus", "full_bus"))
    parser.add_argument("--road", default="pothole")
    parser.add_argument("--ctrl", default="pid")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--breakdown", action="store_true", help="also time each piece of the lean loop's step")
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")

    import mujoco

    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_bus_episode
    from sim.suite.episode import run_episode as run_bus_episode
    from sim.suite.vehicles import compile_bus

    config = load_config(None, [f"run.vehicle={args.vehicle}", "simulation.duration_s=5.0"])
    simulation = config.simulation
    steps = round(simulation.duration_s / simulation.timestep_s)
    model = compile_bus(config)
    data = mujoco.MjData(model)

    def bare() -> None:
        mujoco.mj_resetDataKeyframe(model, data, model.key("rest").id)
        for _ in range(steps):
            mujoco.mj_step(model, data)

    def timed(body):
        cpu, wall = time.process_time(), time.perf_counter()
        value = body()
        return time.process_time() - cpu, time.perf_counter() - wall, value

    names = ("bare mj_step", "lean loop", "lean episode", "dm_control episode")
    cpu = {name: [] for name in names}
    wall = {name: [] for name in names}
    for _ in range(args.repeats):  # interleaved, so that a busy moment costs every figure alike
        for name, body in (("bare mj_step", bare),
                           ("lean episode", lambda: run_fast_bus_episode(config, args.ctrl, args.road, 0)),
                           ("dm_control episode", lambda: run_bus_episode(config, args.ctrl, args.road, 0))):
            seconds, elapsed, result = timed(body)
            cpu[name].append(seconds)
            wall[name].append(elapsed)
            if name == "lean episode":
                if not result.ok:
                    print(f"bench_bus: the episode failed: {result.message}", file=sys.stderr)
                    return 1
                cpu["lean loop"].append(result.cpu_time_s)
                wall["lean loop"].append(result.wall_time_s)

    base, base_wall = min(cpu["bare mj_step"]), min(wall["bare mj_step"])
    print(f"{args.vehicle}, {args.road} road, {_scheme(args.ctrl)} {args.ctrl}, {simulation.duration_s:g} s = {steps} steps "
          f"(RK4, dt {simulation.timestep_s:g} s), best of {args.repeats}, load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"{'what':<20} {'CPU s':>8} {'us/step':>8} {'x bare':>7}   {'wall s':>8} {'x bare':>7}")
    for name in names:
        seconds, elapsed = min(cpu[name]), min(wall[name])
        print(f"{name:<20} {seconds:8.4f} {seconds / steps * 1e6:8.2f} {seconds / base:7.2f}   "
              f"{elapsed:8.4f} {elapsed / base_wall:7.2f}")
    ratio = min(cpu["lean episode"]) / base
    print(f"sim.run's episode is {ratio:.2f}x the bare mj_step loop (target <= 3x): {'met' if ratio <= 3 else 'NOT met'}")
    if args.breakdown:
        _breakdown(config, args)
    return 0


def _scheme(name: str) -> str:
    from controllers.coupled import is_coupled

    return "whole-vehicle" if is_coupled(name) else "decoupled"


def _breakdown(config, args) -> None:
    """CPU time of each piece of the lean loop's step (``EpisodeLoop.run`` and ``step``), best of 5 x 20 000 calls."""
    import timeit

    import mujoco

    from controllers.decoupled import Decoupled
    from sim.suite.episode import call_bus_controller, resolve_bus_controller
    from sim.suite.fast_episode import EpisodeLoop
    from sim.suite.tasks import actuate, load

    controller = resolve_bus_controller(config, args.ctrl, args.vehicle)
    env = load(args.vehicle, args.road, {"config": config, "random": 0, "record": True})
    env.reset()
    loop = EpisodeLoop(env, True, 1)
    model, data = loop.model, loop.data
    decoupled = isinstance(controller, Decoupled)
    observe = loop.corner_observation if decoupled else loop.observation
    call = controller.corner_forces if decoupled else controller
    observation = observe()
    forces = actuate(call(observation), loop.corners, config.actuator.force_limit_n, None, 0.0)

    def record():
        loop._record(forces)  # noqa: SLF001 - the loop's own piece
        loop.rows = 0

    pieces = {
        "bare mj_step": lambda: mujoco.mj_step(model, data),
        "mj_RungeKutta": lambda: mujoco.mj_RungeKutta(model, data, 4),
        "mj_forward": lambda: mujoco.mj_forward(model, data),
        "mj_forwardSkip (accelerations)": lambda: mujoco.mj_forwardSkip(model, data, mujoco.mjtStage.mjSTAGE_VEL, 1),
        "mj_checkPos, Vel, Acc": lambda: (mujoco.mj_checkPos(model, data), mujoco.mj_checkVel(model, data),
                                          mujoco.mj_checkAcc(model, data)),
        "road plates (StationLayout.drive_road)": loop.drive_road,
        f"decoupled {args.ctrl} (every corner)" if decoupled else f"{_scheme(args.ctrl)} {args.ctrl}": lambda: call_bus_controller(
            call, observation),
        "observation" + (" (corner sensors)" if decoupled else ""): observe,
        "trace row (its source copied)": record,
        "actuate (checks, limit)": lambda: actuate(forces, loop.corners, config.actuator.force_limit_n, None, 0.0),
    }
    print(f"{'piece of the step':<36} {'CPU us/call':>11}")
    for name, body in pieces.items():
        best = min(timeit.repeat(body, number=20000, repeat=5, timer=time.process_time)) / 20000 * 1e6
        print(f"{name:<36} {best:11.2f}")
    print("(road plates timed at one t: both of its road evaluations are done; the loop reuses the last step's)")


if __name__ == "__main__":
    sys.exit(main())
