"""What robust stability costs: docs/robust.md's table of hinf and h2 against LQR on the bump and ISO C.

    python -m sim.analysis.robust_price [--set KEY=VALUE ...]

Quarter bus, default config (20 kN actuator, 5 s; ISO 8608 class C at 20 m/s, seed 0), each run as
``python -m sim.run --road ROAD --ctrl C --set controllers.C.preset=P`` runs it (the same lean loop,
``sim.suite.fast_episode``): lqr, then hinf in its three nominal and three robust presets, then h2 in
its (its robust presets hold by the small-gain bound checked after the synthesis, docs/robust.md). Printed per run: the Wk-weighted and
plain RMS body acceleration, the peak suspension travel, the RMS tyre deflection, the RMS and peak force.

``--vehicle half_bus`` or ``full_bus``: the same controllers one per corner (each corner's design the quarter
bus's), with full_lqr beside lqr, on the bus's pothole and the two-track ISO C road (20 m/s, seed 0); printed:
the worst seat's Wk RMS acceleration, the body's RMS heave, pitch (and roll) accelerations, and the worst
corner's peak travel, RMS tyre deflection, RMS and peak force.
"""

from __future__ import annotations

import sys

from sim import cli
from sim.analysis.report import pipe_table

PROG = "python -m sim.analysis.robust_price"
ROADS = {"bump": "bump", "iso C": "iso"}
BUS_ROADS = {"pothole": "pothole", "iso C": "iso"}
VEHICLES = ("quarter_bus", "half_bus", "full_bus")
NOMINAL = ("comfort", "balanced", "road_holding")
ROBUST = ("robust_comfort", "robust_balanced", "robust_road_holding")  # controllers.robust_design.ROBUST_PRESETS
RUNS = (("lqr", None), *(("hinf", p) for p in (*NOMINAL, *ROBUST)), *(("h2", p) for p in (*NOMINAL, *ROBUST)))
COLUMNS = {"Wk RMS acc m/s2": "wk_rms_body_acc_m_s2", "RMS acc m/s2": "rms_body_acc_m_s2",
           "peak travel m": "peak_deflection_m", "RMS tyre deflection m": "rms_tyre_deflection_m",
           "RMS F N": "rms_force_n", "peak F N": "peak_force_n"}
# The bus's: a body metric, or the worst ("seat"/"corner") of the seats' or corners' metric of that name.
BUS_COLUMNS = {"worst seat Wk RMS m/s2": ("seat", "wk_rms_m_s2"), "RMS heave acc m/s2": ("body", "rms_heave_acc_m_s2"),
               "RMS pitch acc rad/s2": ("body", "rms_pitch_acc_rad_s2"),
               "RMS roll acc rad/s2": ("body", "rms_roll_acc_rad_s2"),
               "peak travel m": ("corner", "peak_deflection_m"), "RMS tyre deflection m": ("corner", "rms_tyre_deflection_m"),
               "RMS F N": ("corner", "rms_force_n"), "peak F N": ("corner", "peak_force_n")}


def columns(vehicle: str) -> list[str]:
    """The printed columns of ``vehicle``'s table (the half bus has no roll)."""
    if vehicle == "quarter_bus":
        return list(COLUMNS)
    return [c for c in BUS_COLUMNS if vehicle == "full_bus" or "roll" not in c]


def _bus_values(metrics: dict, config) -> dict:
    from models.bus import CORNERS
    from sim.analysis.seats import seat_positions_m

    out = {}
    for column in columns(config.run.vehicle):
        where, name = BUS_COLUMNS[column]
        if where == "body":
            out[column] = metrics[name]
            continue
        names = seat_positions_m(config) if where == "seat" else CORNERS[config.run.vehicle]
        out[column] = max(metrics[f"{where}_{n}_{name}" if where == "seat" else f"{n}_{name}"] for n in names)
    return out


def rows(overrides: list[str], vehicle: str = "quarter_bus") -> list[dict]:
    """One dict per road and run: the road, the controller's label and the values of ``columns(vehicle)``."""
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_episode

    bus = vehicle != "quarter_bus"
    runs = (RUNS[0], ("full_lqr", None), *RUNS[1:]) if bus else RUNS
    table = []
    for label, road in (BUS_ROADS if bus else ROADS).items():
        for name, preset in runs:
            preset_override = [] if preset is None else [f"controllers.{name}.preset={preset}"]
            config = load_config(None, [*overrides, f"run.vehicle={vehicle}", *preset_override])
            result = run_fast_episode(config, name, road, 0, vehicle=vehicle)
            if not result.ok:
                raise RuntimeError(f"{name} {preset} on {label}: {result.message}")
            values = _bus_values(result.metrics, config) if bus else {c: result.metrics[k] for c, k in COLUMNS.items()}
            table.append({"road": label, "controller": name if preset is None else f"{name} {preset}", **values})
    return table


def markdown(table: list[dict], vehicle: str = "quarter_bus") -> str:
    names = columns(vehicle)
    return "\n".join(pipe_table(["road", "controller", *names],
                                 [[row["road"], row["controller"], *(f"{row[c]:.4g}" for c in names)] for row in table], 2))


def main(argv=None) -> int:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a config override")
    parser.add_argument("--vehicle", default="quarter_bus", help=f"one of {', '.join(VEHICLES)} (default quarter_bus)")

    def body(args) -> int:
        if args.vehicle not in VEHICLES:
            parser.error(f"--vehicle: {args.vehicle!r} is not a vehicle; allowed: {', '.join(VEHICLES)}")
        table = rows(args.set, args.vehicle)  # bad input stops here, before anything is printed
        where = "bus's pothole" if args.vehicle != "quarter_bus" else "bump"
        print(f"{args.vehicle.replace('_', ' ')}, default config, 5 s; {where}, ISO C at 20 m/s, seed 0")
        print(markdown(table, args.vehicle), flush=True)
        return 0

    return cli.run_entry_point(PROG, parser, argv, body)


if __name__ == "__main__":
    sys.exit(main())
