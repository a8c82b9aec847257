"""The no-P-term comfort-trained network's training seeds on the bus, on both objectives (issue 24):
``python -m sim.analysis.bus_objectives --folder DIR``'s seed table.

The seeds are the files that ``python bench/nn_comfort_bus.py --folder DIR`` trains and keeps (no file of them is
shipped: a training is 2 to 4 minutes of CPU): ``<vehicle>_nop_<k>.pt``, ``--set controllers.nn.kp=0.0`` (the
travel barrier on), and ``<vehicle>_nop_nb_<k>.pt``, with ``--no-barrier`` too. Each file's own training record
is checked against its name before any run; each seed runs frozen with no P term, as it was trained, on the
roads of ``sim.analysis.bus_objectives`` (``sim.analysis.budget.run``'s figures: the worst corner, the worst
seat); a cell is mean +/- sample sd [the worst seed] (``sim.analysis.seed_summary``).
"""

from __future__ import annotations

import json
import pathlib
import re

from sim.analysis.bus_objectives import HEADER, PAPER_ROADS
from sim.analysis.seed_summary import summary
from sim.errors import UserError

# (file tag, row label, the cost's travel barrier): bench/nn_comfort_bus.py's no-P variants, its names
VARIANTS = (("nop", "comfort-trained nn, no P term, frozen", True),
            ("nop_nb", "comfort-trained nn, no P term, no travel barrier, frozen", False))
# budget.run's figure -> (scale, digits) of HEADER's columns after the controller's
FIGURES = (("overshoot", 1.0, ".1f"), ("settling", 1.0, ".3f"), ("wk", 1.0, ".3f"), ("vdv", 1.0, ".3f"),
           ("rms_travel", 1e3, ".2f"), ("peak_travel", 1e3, ".1f"), ("tyre", 100.0, ".2f"), ("rms_force", 1e-3, ".2f"))


def seed_files(folder: pathlib.Path, vehicle: str) -> dict[str, list[pathlib.Path]]:
    """Each variant's seed files of ``vehicle`` in ``folder``, by seed; UserError (one line) where the folder is
    none, holds no seed of ``vehicle``, or a file is not what its name says."""
    from controllers.recurrent_hybrid import WeightsError, load_weights

    if not folder.is_dir():
        raise UserError(f"--folder {str(folder)!r}: not a folder")
    found = {}
    for tag, _, barrier in VARIANTS:
        pattern = re.compile(rf"{vehicle}_{tag}_(\d+)\.pt")
        seeds = sorted((int(m.group(1)), p) for p in folder.iterdir() if (m := pattern.fullmatch(p.name)))
        for seed, path in seeds:
            try:
                training = load_weights(path).get("training") or {}
            except WeightsError as error:
                raise UserError(f"--folder: {error}") from None
            made = (training.get("objective"), training.get("vehicle"), training.get("kp"),
                    (training.get("cost_weights") or {}).get("barrier"), training.get("seed"))
            if made != ("comfort", vehicle, 0.0, barrier, seed):
                raise UserError(f"--folder: {path} is not seed {seed} of the {vehicle}'s no-P variant "
                                f"({'with' if barrier else 'without'} the barrier) that its name says: trained by "
                                f"{training.get('command', 'an unknown command')!r}")
        if seeds:
            found[tag] = [p for _, p in seeds]
    if not found:
        raise UserError(f"--folder {str(folder)!r}: no seed file of the {vehicle} ({vehicle}_nop_<k>.pt or "
                        f"{vehicle}_nop_nb_<k>.pt, as python bench/nn_comfort_bus.py --folder writes them)")
    return found


def frozen(path: pathlib.Path) -> list[str]:
    """The overrides that run a no-P seed as it was trained: frozen, no P term beside it."""
    return [f"controllers.nn.weights={json.dumps(str(path))}", "controllers.nn.learn_online=false",
            "controllers.nn.kp=0.0"]


def row_cells(runs: list[dict | None], road: str) -> list[str]:
    """A variant's cells over its seeds' ``budget.run`` figures (a None: that seed's run failed)."""
    if any(r is None for r in runs):
        failed = [str(k) for k, r in enumerate(runs) if r is None]
        return [f"failed (seed {', '.join(failed)})"] * len(FIGURES)
    out = []
    for name, scale, digits in FIGURES:
        if name in ("overshoot", "settling") and road not in PAPER_ROADS:
            out.append("-")
        else:
            out.append(summary([None if r[name] is None else scale * r[name] for r in runs], digits,
                               name == "settling"))
    return out


def table(vehicle: str, folder: pathlib.Path, files: dict[str, list[pathlib.Path]], roads) -> str:
    """The seed table of ``vehicle``: a row per road and variant found in ``folder``."""
    from sim.analysis.budget import DURATION_S, run

    lines = [f"**{vehicle}, the no-P variant's training seeds in {folder}, {DURATION_S:g} s: mean +/- sd [worst]**",
             "", "| road | " + HEADER[0] + " | seeds | " + " | ".join(HEADER[1:]) + " |",
             "|---|---|---:|" + "---:|" * (len(HEADER) - 1)]
    for road_label, road, road_overrides in roads:
        for tag, label, _ in VARIANTS:
            if tag in files:
                runs = [run("nn", road, road_overrides, frozen(p), vehicle=vehicle) for p in files[tag]]
                lines.append(f"| {road_label} | {label} | {len(runs)} | " + " | ".join(row_cells(runs, road)) + " |")
    return "\n".join(lines)
