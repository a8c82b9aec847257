"""Cost of one exact evaluation of a linear design on an ISO road (sim.design.exact), the issue-22 budget.

    python bench/bench_design.py [--calls 500] [--repeats 3]

Prints per design, microseconds (best of the repeats), on the quarter bus, ISO C at 20 m/s, all six
objectives (Wk cascaded):
  1. ``exact_rms`` given the plant and the controller's continuous form (closed loop, poles, band integral);
  2. a whole trial of each family as ``sim.design`` runs it: parameters -> controller -> form -> objectives;
  3. the bare RK4 ``mujoco.mj_step`` of the quarter bus, for scale (what one 1 ms step of a simulation costs);
  4. the full bus (``sim.design.bus``, seven seats, four corners, the two-track road): the integral alone
     (loop given) and a whole trial of each family, both stability checks included, without and with the
     mean actuator power (each corner's force and suspension velocity, their cross-spectrum).
The issue's budget: at most 1 ms per design on the quarter bus, 10 ms on the full bus.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))
# One BLAS thread: these matrices are 4-20 wide, and a threaded solve_triangular on a busy machine costs
# 12 ms instead of 9 us (measured here; scipy 1.17, OpenBLAS): before numpy is imported.
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")


def _per_call_us(function, calls: int, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        started = time.perf_counter()
        for _ in range(calls):
            function()
        best = min(best, time.perf_counter() - started)
    return 1e6 * best / calls


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python bench/bench_design.py", description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=500)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)

    import mujoco

    from models import quarter_bus as qb
    from sim.config import load_config
    from sim.design import exact as ex
    from sim.design import families as fam

    config = load_config()
    road = ex.Road("C", 20.0)
    context = fam.Context.of(config)
    print(f"quarter bus, {road.label}, objectives {', '.join(ex.OBJECTIVES)}; best of {args.repeats} x "
          f"{args.calls} calls")
    for name in ("skyhook", "pid", "lqr"):
        family = fam.FAMILIES[name]
        plant, form = context.design(family, family.defaults(config))
        exact = _per_call_us(lambda: ex.exact_rms(plant, form, road, context.static_load_n), args.calls,
                             args.repeats)
        trial = _per_call_us(lambda: context.evaluate(family, family.defaults(config), [road]), args.calls,
                             args.repeats)
        print(f"  {name:8s} exact_rms {exact:7.1f} us   whole trial {trial:7.1f} us")
    family = fam.FAMILIES["passive"]
    trial = _per_call_us(lambda: context.evaluate(family, family.defaults(config), [road]), args.calls,
                         args.repeats)
    print(f"  passive  whole trial (the plant rebuilt: c1, k1) {trial:7.1f} us")
    model = qb.compile_model(config.plant, config.simulation.timestep_s, config.simulation.integrator)
    data = mujoco.MjData(model)
    step = _per_call_us(lambda: mujoco.mj_step(model, data), 20 * args.calls, args.repeats)
    print(f"  bare mj_step (RK4, 1 ms) {step:.1f} us")
    _full_bus(config, road, max(args.calls // 10, 5), args.repeats)
    return 0


def _full_bus(config, road, calls: int, repeats: int) -> None:
    import numpy as np

    from sim.analysis import frequency as fr
    from sim.design import exact as ex
    from sim.design import families as fam
    from sim.design.bus import BusContext

    context = BusContext.of(config, "full_bus")
    print(f"full bus, {road.label}, {len(context.seats)} seats, objectives {', '.join(ex.OBJECTIVES)}; best of "
          f"{repeats} x {calls} calls")
    for name in ("passive", "skyhook", "pid", "lqr", "full_lqr"):
        family = fam.FAMILIES[name]
        values = family.defaults(config)
        plant, law = context.design(family, values)
        (a, b, c, d), (kx, kz, kr) = fr.continuous_loop(plant, fr.as_law(plant, law))
        rows, names = context._rows(plant, c, d, np.hstack([kx, kz]), kr, tuple(ex.OBJECTIVES))
        integral = _per_call_us(lambda: context.mean_squares(a, b, rows, names, road), calls, repeats)
        trial = _per_call_us(lambda: context.evaluate(family, values, [road]), calls, repeats)
        powered = _per_call_us(lambda: context.evaluate(family, values, [road], (*ex.OBJECTIVES, ex.POWER)), calls,
                               repeats)
        print(f"  {name:8s} integral {integral / 1e3:6.2f} ms   whole trial {trial / 1e3:6.2f} ms   "
              f"with the corners' power {powered / 1e3:6.2f} ms")


if __name__ == "__main__":
    sys.exit(main())
