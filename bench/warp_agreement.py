"""How far ``--backend warp``'s float32 traces are from the C float64 loop's: the table of docs/warp.md.

    python bench/warp_agreement.py [--duration 1.0] [--integrator RK4]

Three quarter buses (Table 1's and two with m1, m2, k1, k2, c1, c2 moved by 10-50 %), each a
world of one MuJoCo Warp model on Warp's default device, against the same three in the C batched
loop (``run_batched_episodes``, bit for bit the episode loop), for passive, PID and skyhook on
the step, the bump and an ISO road. Each cell is the largest |Warp - C| over the three copies as
a fraction of that copy's C peak of the column (passive's F is zero in both: not shown), and the
relative difference of the RMS body acceleration. These are float32 rounding: measured figures
of this machine's Warp device, not constants (tests/test_warp_backend.py holds them to 5e-5).
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))

COLUMNS = ("Y1", "Y1_dot", "Y2", "Y2_dot", "F", "body_acc")


def _plants(p):
    return [p, dataclasses.replace(p, m1=p.m1 * 1.2, k1=p.k1 * 0.8, c2=p.c2 * 1.5),
            dataclasses.replace(p, m1=p.m1 * 0.8, m2=p.m2 * 1.1, c1=p.c1 * 1.2, k2=p.k2 * 0.9)]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=1.0, help="episode length, s (default 1)")
    parser.add_argument("--integrator", default="RK4", choices=("RK4", "Euler", "implicit", "implicitfast"),
                        help="both backends' integrator (default RK4, the configs')")
    args = parser.parse_args(argv)
    if not args.duration > 0:
        parser.error("--duration must be > 0")
    from sim.batch import warp_loop
    from sim.batch.batched import run_batched_episodes
    from sim.batch.warp_backend import require_warp
    from sim.config import load_config
    from sim.errors import UserError

    try:
        wp, _ = require_warp()
    except UserError as error:
        print(f"warp_agreement: {error}", file=sys.stderr)
        return 2
    config = load_config(None, [f"simulation.duration_s={args.duration!r}", f"simulation.integrator={args.integrator}"])
    plants = _plants(config.plant)
    print(f"{args.duration:g}-s episodes, {args.integrator}, 3 plants, Warp device {wp.get_device()}: "
          "max |Warp - C| / C peak")
    print("| road | controller | " + " | ".join(COLUMNS) + " | RMS body acc, relative |")
    print("|---|---|" + "---:|" * (len(COLUMNS) + 1))
    for road in ("step", "bump", "iso"):
        for controller in ("passive", "pid", "skyhook"):
            try:
                reference = run_batched_episodes(config, plants, controller, road, 0)
            except UserError as error:  # a run too short for the bump, ...
                print(f"warp_agreement: {error}", file=sys.stderr)
                return 2
            warp = warp_loop.run(config, plants, controller, road, 0)
            cells = []
            for column in COLUMNS:
                peaks = [np.abs(getattr(c.trace, column)).max() for c in reference]
                if min(peaks) == 0:
                    cells.append("-")
                    continue
                errors = [np.abs(getattr(c.trace, column) - getattr(w.trace, column)).max() / peak
                          for c, w, peak in zip(reference, warp, peaks)]
                cells.append(f"{max(errors):.1e}")
            rms = max(abs(w.metrics["rms_body_acc_m_s2"] / c.metrics["rms_body_acc_m_s2"] - 1)
                      for c, w in zip(reference, warp))
            print(f"| {road} | {controller} | " + " | ".join(cells) + f" | {rms:.1e} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
