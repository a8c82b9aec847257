"""The bus's shipped networks judged on both objectives (issue 24): ``python -m sim.analysis.bus_objectives``.

Every row is one 5-s run of the default config (20 kN per corner, 1 kHz, the lean loop of
``sim.suite.fast_episode``, bit for bit ``python -m sim.run``'s) on the half or full bus, every controller at
every corner:

- ``nn``: the bus's own weights (``controllers/weights/nn_<vehicle>.pt``), feedback-error learning with the P
  teacher, learning on line, as ``python -m sim.run --vehicle V --ctrl nn`` runs it;
- the comfort-trained nn: ``configs/nn_comfort.yaml``'s file for the vehicle (``nn_comfort_<vehicle>.pt``),
  frozen beside its P term, as ``python -m sim.run --vehicle V --ctrl nn --config configs/nn_comfort.yaml``;
- P, PD, PID at the paper's gains, the passive bus and ``full_lqr`` at their configured gains.

Two objectives, each stated where the road defines it:

- **the paper's**: the regulation of the suspension deflection after the road's rise, the worst corner's
  overshoot (max |Y1 - Y2| / road height) and settling (the last time |Y1 - Y2| leaves 2 % of it); on the
  0.1 m step (the paper's road) and the 0.08 m bump, not on ISO C (a random road has no height to settle to);
- **comfort**: the worst seat's Wk-weighted RMS vertical acceleration and VDV.

Beside them the budget each spends: the worst corner's RMS and peak travel and RMS dynamic tyre load over the
static load, and the largest corner RMS force (``sim.analysis.budget.run``'s figures).

``--folder DIR`` adds, after each vehicle's tables, the no-P-term variant's training seeds on both objectives
(``sim.analysis.bus_seed_rows``): the files ``<vehicle>_nop_<k>.pt`` (the travel barrier on) and
``<vehicle>_nop_nb_<k>.pt`` (off) that ``python bench/nn_comfort_bus.py --variant no_p_barrier|no_p --folder DIR``
trains (they are not shipped), each run frozen with no P term; cells mean +/- sd [worst] over the seeds.
"""

from __future__ import annotations

import json
import pathlib
import sys

from sim import cli
from sim.analysis.report import pipe_table, road_tables

PROG = "python -m sim.analysis.bus_objectives"
ROOT = pathlib.Path(__file__).resolve().parents[2]
VEHICLES = ("half_bus", "full_bus")
PAPER_ROADS = ("step", "bump")  # roads with a height for the deflection to settle after
COMFORT_CONFIG = ROOT / "configs" / "nn_comfort.yaml"
HEADER = ("controller", "overshoot % (worst corner)", "settling s (worst corner)", "worst seat Wk RMS m/s2",
          "worst seat VDV m/s1.75", "RMS travel mm", "peak travel mm", "RMS tyre load %", "RMS force kN")


def comfort_overrides(vehicle: str) -> list[str]:
    """The ``--set`` options that run configs/nn_comfort.yaml's network of ``vehicle`` over the default config."""
    from sim.config import load_config

    params = load_config(COMFORT_CONFIG, [f"run.vehicle={vehicle}"]).controllers["nn"]
    weights = pathlib.Path(params["weights"])
    weights = weights if weights.is_absolute() else ROOT / weights
    return [f"controllers.nn.weights={json.dumps(str(weights))}", f"controllers.nn.learn_online={params['learn_online']}",
            f"controllers.nn.kp={params['kp']!r}"]


def rows(vehicle: str) -> list[tuple[str, str, list[str]]]:
    """(label, controller, overrides) of each row on ``vehicle``."""
    return [(f"nn (nn_{vehicle}.pt: FEL, P teacher, learning on line)", "nn", []),
            (f"comfort-trained nn (nn_comfort_{vehicle}.pt, frozen, P term beside)", "nn", comfort_overrides(vehicle)),
            ("p", "p", []), ("pd", "pd", []), ("pid", "pid", []), ("passive", "passive", []),
            ("full_lqr", "full_lqr", [])]


def cells(figures: dict | None, road: str) -> list[str]:
    """A row's cells from ``sim.analysis.budget.run``'s figures (None: the run failed)."""
    if figures is None:
        return ["failed"] * (len(HEADER) - 1)
    if road in PAPER_ROADS:
        settling = figures["settling"]
        paper = [f"{figures['overshoot']:.1f}", "> 5" if settling is None else f"{settling:.3f}"]
    else:
        paper = ["-", "-"]
    return paper + [f"{figures['wk']:.3f}", f"{figures['vdv']:.3f}", f"{1e3 * figures['rms_travel']:.2f}",
                    f"{1e3 * figures['peak_travel']:.1f}", f"{100 * figures['tyre']:.2f}",
                    f"{1e-3 * figures['rms_force']:.2f}"]


def table(vehicle: str, label: str, road: str, road_overrides) -> str:
    from sim.analysis.budget import DURATION_S, run

    body = [[row_label, *cells(run(controller, road, road_overrides, overrides, vehicle=vehicle), road)]
            for row_label, controller, overrides in rows(vehicle)]
    return "\n".join([f"**{vehicle}, {label}, {DURATION_S:g} s**", "", *pipe_table(HEADER, body)])


def main(argv=None) -> int:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--vehicle", choices=VEHICLES, action="append",
                        help="half_bus or full_bus (repeatable; default both)")
    parser.add_argument("--folder", type=pathlib.Path,
                        help="bench/nn_comfort_bus.py's --folder: add its no-P seeds' rows")
    return road_tables(parser, argv, vehicles, table, seed_files, seed_table)


def vehicles(args) -> list[str]:
    return list(dict.fromkeys(args.vehicle or VEHICLES))


def seed_files(args) -> tuple[pathlib.Path | None, dict]:
    """(--folder, each vehicle's seed files there): every file checked before any run, so that bad input is one
    line and nothing printed (``sim.analysis.bus_seed_rows.seed_files``)."""
    from sim.analysis import bus_seed_rows

    return args.folder, ({} if args.folder is None else {v: bus_seed_rows.seed_files(args.folder, v) for v in vehicles(args)})


def seed_table(vehicle: str, roads, found) -> str | None:
    """The no-P seeds' rows of ``vehicle`` after its tables (``sim.analysis.bus_seed_rows.table``), or None."""
    from sim.analysis import bus_seed_rows

    folder, files = found
    return bus_seed_rows.table(vehicle, folder, files[vehicle], roads) if vehicle in files else None


if __name__ == "__main__":
    sys.exit(main())
