"""What robust stability costs: docs/robust.md's table of hinf and h2 against LQR on the bump and ISO C.

    python -m sim.analysis.robust_price [--set KEY=VALUE ...]

Quarter bus, default config (20 kN actuator, 5 s; ISO 8608 class C at 20 m/s, seed 0), each run as
``python -m sim.run --road ROAD --ctrl C --set controllers.C.preset=P`` runs it (the same lean loop,
``sim.suite.fast_episode``): lqr, then hinf in its three nominal and three robust presets, then h2 in
its (its robust presets hold by the small-gain bound checked after the synthesis, docs/robust.md). Printed per run: the Wk-weighted and
plain RMS body acceleration, the peak suspension travel, the RMS tyre deflection, the RMS and peak force.
"""

from __future__ import annotations

import sys

from sim import cli

PROG = "python -m sim.analysis.robust_price"
ROADS = {"bump": "bump", "iso C": "iso"}
NOMINAL = ("comfort", "balanced", "road_holding")
ROBUST = ("robust_comfort", "robust_balanced", "robust_road_holding")  # controllers.robust_design.ROBUST_PRESETS
RUNS = (("lqr", None), *(("hinf", p) for p in (*NOMINAL, *ROBUST)), *(("h2", p) for p in (*NOMINAL, *ROBUST)))
COLUMNS = {"Wk RMS acc m/s2": "wk_rms_body_acc_m_s2", "RMS acc m/s2": "rms_body_acc_m_s2",
           "peak travel m": "peak_deflection_m", "RMS tyre deflection m": "rms_tyre_deflection_m",
           "RMS F N": "rms_force_n", "peak F N": "peak_force_n"}


def rows(overrides: list[str]) -> list[dict]:
    """One dict per road and run: the road, the controller's label and the metrics of ``COLUMNS``."""
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_episode

    table = []
    for label, road in ROADS.items():
        for name, preset in RUNS:
            preset_override = [] if preset is None else [f"controllers.{name}.preset={preset}"]
            config = load_config(None, [*overrides, *preset_override])
            result = run_fast_episode(config, name, road, 0)
            if not result.ok:
                raise RuntimeError(f"{name} {preset} on {label}: {result.message}")
            table.append({"road": label, "controller": name if preset is None else f"{name} {preset}",
                          **{column: result.metrics[key] for column, key in COLUMNS.items()}})
    return table


def markdown(table: list[dict]) -> str:
    lines = ["| road | controller | " + " | ".join(COLUMNS) + " |",
             "|---|---|" + "---:|" * len(COLUMNS)]
    for row in table:
        lines.append(f"| {row['road']} | {row['controller']} | " + " | ".join(f"{row[c]:.4g}" for c in COLUMNS) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a config override")

    def body(args) -> int:
        table = rows(args.set)  # bad input stops here, before anything is printed
        print("quarter bus, default config, 5 s; ISO C at 20 m/s, seed 0")
        print(markdown(table), flush=True)
        return 0

    return cli.run_entry_point(PROG, parser, argv, body)


if __name__ == "__main__":
    sys.exit(main())
