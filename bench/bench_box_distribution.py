"""Cost of one call of the modal skyhook's redistribution after saturation (controllers/box_distribution.py).

    python bench/bench_box_distribution.py [--calls 20000] [--repeats 5]

Prints, on the default full bus at the default 20 kN limit, per call, microseconds (best of the repeats):
  1. pinv(T) Q clipped per corner (the ``saturation: clip`` option, what runs when no corner saturates);
  2. ``BoxDistribution`` on a Q within the box (it returns pinv(T) Q: the same work and one comparison);
  3. ``BoxDistribution`` on a saturating Q (the 81 active sets searched);
  4. the bare RK4 ``mujoco.mj_step`` of the full bus, for scale: what one 1 ms control period costs the physics.
docs/coupled.md quotes (1) and (3).
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))


def _per_call_us(function, argument, calls: int, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        started = time.perf_counter()
        for _ in range(calls):
            function(argument)
        best = min(best, time.perf_counter() - started)
    return 1e6 * best / calls


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python bench/bench_box_distribution.py",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)

    import mujoco
    import numpy as np

    from controllers.box_distribution import BoxDistribution
    from controllers.coupled_base import corner_to_modal_map
    from sim.config import load_config
    from sim.suite.vehicles import bus_parameters, compile_vehicle

    config = load_config(None, ["run.vehicle=full_bus"])
    limit = config.actuator.force_limit_n
    t = corner_to_modal_map(bus_parameters(config, "full_bus"))
    pinv = np.linalg.pinv(t)
    box = BoxDistribution(t, limit)
    inside = t @ np.array([0.3, -0.2, 0.1, 0.25]) * limit
    saturating = t @ np.array([1.5, 0.5, 0.5, -0.5]) * limit  # the by-hand case of tests/test_box_distribution.py
    assert np.abs(pinv @ inside).max() <= limit < np.abs(pinv @ saturating).max()

    model = compile_vehicle(config)
    data = mujoco.MjData(model)
    step = _per_call_us(lambda _: mujoco.mj_step(model, data), None, args.calls, args.repeats)
    clip = _per_call_us(lambda q: np.clip(pinv @ q, -limit, limit), saturating, args.calls, args.repeats)
    within = _per_call_us(box, inside, args.calls, args.repeats)
    searched = _per_call_us(box, saturating, args.calls, args.repeats)
    print(f"full bus, {limit:g} N per corner, per call (best of {args.repeats} x {args.calls:,} calls):")
    print(f"  pinv(T) Q and the clip                  {clip:8.2f} us")
    print(f"  BoxDistribution, Q within the box       {within:8.2f} us  = {within / clip:5.2f}x the clip")
    print(f"  BoxDistribution, a saturating Q         {searched:8.2f} us  = {searched / clip:5.2f}x the clip")
    print(f"  bare mj_step of the full bus            {step:8.2f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
