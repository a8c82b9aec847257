"""The active force that holds Y1 - Y2 at zero on the paper's step: ``python bench/holding_force.py``.

With Y1 = Y2 = Y the body and the wheel ride the tyre together, (m1 + m2) Y'' = k2 (W - Y) +
c2 (W' - Y'), and the actuator must give the body F = m1 Y'' (docs/nn.md). This integrates that
one equation with scipy (DOP853, rtol 1e-11) on the config's road step, written here from its
figures, without the simulator, and prints the peak of F, when it falls, and the tyre force's peak.

    python bench/holding_force.py [--config FILE]
"""

from __future__ import annotations

import argparse
import math
import pathlib
import sys

import numpy as np
from scipy.integrate import solve_ivp

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def holding_force(m1: float, m2: float, k2: float, c2: float, height_m: float, rise_time_s: float,
                  start_s: float = 0.0, duration_s: float = 0.2) -> tuple[float, float, float]:
    """(peak |F| N, its time s, peak |tyre force| N) for Y1 = Y2 on a (1 - cos) step rising from
    ``start_s``, over ``duration_s`` after it (the force has long fallen by then)."""
    def road(t: float) -> tuple[float, float]:
        s = min(max((t - start_s) / rise_time_s, 0.0), 1.0)
        rate = 0.5 * math.pi * height_m * math.sin(math.pi * s) / rise_time_s if 0.0 < s < 1.0 else 0.0
        return 0.5 * height_m * (1.0 - math.cos(math.pi * s)), rate

    def acceleration(t: float, y) -> float:
        w, w_dot = road(t)
        return (k2 * (w - y[0]) + c2 * (w_dot - y[1])) / (m1 + m2)

    end = start_s + duration_s
    times = np.linspace(0.0, end, int(end * 1e6) + 1)  # every microsecond
    solution = solve_ivp(lambda t, y: [y[1], acceleration(t, y)], (0.0, end), [0.0, 0.0], method="DOP853",
                         t_eval=times, rtol=1e-11, atol=1e-14, max_step=rise_time_s / 200)
    acc = np.array([acceleration(t, y) for t, y in zip(solution.t, solution.y.T)])
    peak = int(np.argmax(np.abs(acc)))
    return float(m1 * abs(acc[peak])), float(solution.t[peak]), float((m1 + m2) * np.max(np.abs(acc)))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(ROOT / "configs" / "paper.yaml"))
    args = parser.parse_args(argv)
    from sim.config import load_config
    from sim.errors import UserError

    try:
        config = load_config(args.config)
    except UserError as error:
        print(f"bench/holding_force.py: {error}", file=sys.stderr)
        return 2
    p, step = config.plant, config.roads.step
    force, at, tyre = holding_force(p.m1, p.m2, p.k2, p.c2, step.height_m, step.rise_time_s, step.start_s)
    print(f"step {step.height_m:g} m rising in {step.rise_time_s * 1e3:g} ms, Y1 = Y2 held: "
          f"peak active force {force / 1e3:.1f} kN at t = {at * 1e3:.1f} ms, peak tyre force {tyre / 1e3:.1f} kN")
    return 0


if __name__ == "__main__":
    sys.exit(main())
