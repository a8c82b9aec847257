"""How far ``--backend warp``'s float32 traces are from the C float64 loop's: the table of docs/warp.md.

    python bench/warp_agreement.py [--duration 1.0] [--integrator RK4]
    python bench/warp_agreement.py --vehicle half_bus|full_bus [--duration 1.2]

Three quarter buses (Table 1's and two with m1, m2, k1, k2, c1, c2 moved by 10-50 %), each a
world of one MuJoCo Warp model on Warp's default device, against the same three in the C batched
loop (``run_batched_episodes``, bit for bit the episode loop), for passive, PID and skyhook on
the step, the bump and an ISO road. Each cell is the largest |Warp - C| over the three copies as
a fraction of that copy's C peak of the column (passive's F is zero in both: not shown), and the
relative difference of the RMS body acceleration. These are float32 rounding: measured figures
of this machine's Warp device, not constants (tests/test_warp_backend.py holds them to 5e-5).

``--vehicle half_bus`` or ``full_bus``: three buses (the base config's, one 20 % heavier with its
centre of mass 0.5 m back, one at 8.5 t with it 0.3 m forward and its rear left spring at
70 kN/m), each on the step, the bump (the half bus) or the pothole (the full bus, under the left
track) and an ISO road, all nine in one Warp chunk per controller (``sim.batch.warp_body_loop``) against the C batched
loop (``BatchedEpisodes``, bit for bit the episode loop). A cell is then the largest error over
the three buses and every corner of the column (``Y1`` is ``Y1_fl``, ``Y1_fr``, ...), and the
relative difference of the heave's RMS acceleration. Its default 1.2 s lets the rear wheels
(a wheelbase, 0.6 s at 10 m/s, behind) cross the step and the bump.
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
    parser.add_argument("--duration", type=float, help="episode length, s (default 1; a bus 1.2)")
    parser.add_argument("--integrator", default="RK4", choices=("RK4", "Euler", "implicit", "implicitfast"),
                        help="both backends' integrator (default RK4, the configs')")
    parser.add_argument("--vehicle", default="quarter_bus", choices=("quarter_bus", "half_bus", "full_bus"))
    args = parser.parse_args(argv)
    if args.vehicle != "quarter_bus":
        args.duration = 1.2 if args.duration is None else args.duration
        if args.integrator != "RK4":
            parser.error("--integrator: the bus's batched loop is RK4")
    args.duration = 1.0 if args.duration is None else args.duration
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
    if args.vehicle != "quarter_bus":
        return _bus_table(args.vehicle, args.duration, wp.get_device())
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


# The bus's three buses (module text) and its roads: the bump under both tracks, the pothole under the left one.
BUS_PLANTS = ([], ["bus.mass_kg=12000", "bus.cg_x_m=-0.5"],
              ["bus.mass_kg=8500", "bus.cg_x_m=0.3", "bus.corners.rl.k1=70000"])
BUS_ROADS = {"half_bus": ("step", "bump", "iso"), "full_bus": ("step", "pothole", "iso")}


def bus_copies(vehicle: str, duration: float, roads=None):
    """(configs, roads): each of ``BUS_PLANTS`` on each road of ``roads`` (default ``BUS_ROADS``'), one copy each."""
    from sim.config import load_config

    base = [f"run.vehicle={vehicle}", f"simulation.duration_s={duration!r}"]
    pairs = [(load_config(None, base + plant), road) for road in (roads or BUS_ROADS[vehicle]) for plant in BUS_PLANTS]
    return [config for config, _ in pairs], [road for _, road in pairs]


def bus_errors(reference, warp) -> dict[str, float]:
    """{column: the largest |Warp - C| / C peak over the copies and the corners; NaN where the C peak is 0}."""
    worst: dict[str, float] = {}
    for c, w in zip(reference, warp):
        for column in c.trace.columns:
            if column in ("t", "time_s"):
                continue
            a, b = np.asarray(c.trace[column]), np.asarray(w.trace[column])
            peak = np.abs(a).max()
            base = column.rsplit("_", 1)[0] if column.rsplit("_", 1)[-1] in c.corners else column
            error = np.abs(a - b).max() / peak if peak > 0 else np.nan
            worst[base] = np.fmax(worst.get(base, np.nan), error)
    return worst


def _bus_table(vehicle: str, duration: float, device) -> int:
    from sim.batch import warp_body_loop
    from sim.batch.batched import BatchedEpisodes

    configs, roads = bus_copies(vehicle, duration)
    seeds = [0] * len(configs)
    print(f"{vehicle}, {duration:g}-s episodes, RK4, 3 buses, Warp device {device}: max |Warp - C| / C peak "
          "over the buses and corners")
    shown = None
    for controller in ("passive", "pid", "skyhook"):
        reference = BatchedEpisodes(configs, configs[0], controller, roads, seeds, vehicle).run_batched()
        warp = warp_body_loop.run(configs, configs[0], controller, roads, seeds, vehicle)
        for road in BUS_ROADS[vehicle]:
            pick = [i for i, r in enumerate(roads) if r == road]
            worst = bus_errors([reference[i] for i in pick], [warp[i] for i in pick])
            if shown is None:
                shown = [c for c in worst if not c.startswith(("W", "time", "t"))]
                print("| road | controller | " + " | ".join(shown) + " | RMS heave acc, relative |")
                print("|---|---|" + "---:|" * (len(shown) + 1))
            rms = max(abs(warp[i].metrics["rms_heave_acc_m_s2"] / reference[i].metrics["rms_heave_acc_m_s2"] - 1)
                      for i in pick)
            cells = ["-" if np.isnan(worst[c]) else f"{worst[c]:.1e}" for c in shown]
            print(f"| {road} | {controller} | " + " | ".join(cells) + f" | {rms:.1e} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
