"""The nonlinear plant's verdict (issue 22, docs/design.md): each family's best design of
configs/design/quarter_nonlinear_seeds.yaml at a budget, simulated again on fresh road seeds.

The study (bump stops and tyre lift-off on, ISO C at 30 m/s) picks each family's front on the mean of 3
seeds of 60 s; the pick at a budget is then the best of its sample, biased low by the seeds it was picked
on. Here each picked design (its ``configs/<family>_<k>.yaml`` from the study's output) runs on seeds the
study did not use (3, 4, ...), beside Table 1's passive bus on the same seeds, and the table gives the
mean, standard deviation and range of its Wk RMS body acceleration, and the same design's Wk on the linear
plant (the two switches off) on the same seeds: how much of the verdict the nonlinearities make.

    python bench/nonlinear_verdict.py                  # runs the study first (about 5 min of CPU), then 10 seeds
    python bench/nonlinear_verdict.py --from DIR       # the study's output folder of an earlier run
"""

from __future__ import annotations

import pathlib
import subprocess
import sys
import tempfile

import numpy as np
import pandas as pd

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

STUDY = "configs/design/quarter_nonlinear_seeds.yaml"
WK, TRAVEL, FORCE = "wk_rms_body_acc_m_s2", "rms_suspension_travel_m", "rms_force_n"
FIRST_FRESH_SEED = 3  # the study ran seeds 0, 1, 2


def picks(folder: pathlib.Path, travel_budget: float, force_budget: float | None) -> list[tuple[str, int, dict]]:
    """(family, k, front row) of each family's lowest-Wk front point within the budgets."""
    fronts = pd.read_csv(folder / "fronts.csv")
    chosen = []
    for family, rows in fronts[fronts["kind"] == "front"].groupby("family", sort=False):
        rows = rows.reset_index(drop=True)  # k along the front: configs/<family>_<k>.yaml (sim.design.files)
        mask = rows[TRAVEL] <= travel_budget
        if force_budget is not None:
            mask &= rows[FORCE] <= force_budget
        within = rows[mask]
        if len(within):
            k = int(within[WK].idxmin())
            chosen.append((family, k, rows.loc[k].to_dict()))
    return chosen


def simulate(config_path: pathlib.Path | None, controller: str, seeds: range, linear: bool = False) -> np.ndarray:
    """(seeds, 3) of Wk, travel and force of ``controller`` under the config (None: the study's base plant);
    ``linear``: with the nonlinear switches off (the same design on the paper's linear plant)."""
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_episode

    switches = [f"nonlinear.{name}={'false' if linear else 'true'}" for name in ("bump_stops", "tyre_liftoff")]
    config = load_config(config_path or ROOT / "configs/design/nonlinear_plant.yaml",
                         overrides=["roads.iso.road_class=C", "roads.iso.speed_m_s=30.0",
                                    "simulation.duration_s=60.0", *switches])
    values = []
    for seed in seeds:
        result = run_fast_episode(config, controller, "iso", seed)
        if not result.ok:
            raise SystemExit(f"{controller} on seed {seed}: the episode failed ({result.status})")
        values.append([result.metrics[WK], result.metrics[TRAVEL], result.metrics.get(FORCE, 0.0)])
    return np.array(values)


def _cell(values: np.ndarray) -> str:
    return f"{values.mean():.4g} +/- {values.std(ddof=1):.2g} [{values.min():.4g}, {values.max():.4g}]"


def main(argv=None) -> int:
    from sim.cli import ArgumentParser  # errors in one line, exit code 2

    parser = ArgumentParser(prog="bench/nonlinear_verdict.py", description=__doc__.splitlines()[0])
    parser.add_argument("--from", dest="folder", type=pathlib.Path, help="the study's output folder (default: run it)")
    parser.add_argument("--seeds", type=int, default=10, help="fresh seeds per design (default 10)")
    args = parser.parse_args(argv)
    if args.seeds < 2:
        parser.error("--seeds must be at least 2 (a spread needs two runs)")
    with tempfile.TemporaryDirectory() as scratch:
        folder = args.folder
        if folder is None:
            folder = pathlib.Path(scratch) / "study"
            subprocess.run([sys.executable, "-m", "sim.design", STUDY, "--out", str(folder)], cwd=ROOT, check=True,
                           stdout=subprocess.DEVNULL)
        if not (folder / "fronts.csv").is_file():
            parser.error(f"--from {folder}: no fronts.csv there (the output folder of python -m sim.design {STUDY})")
        seeds = range(FIRST_FRESH_SEED, FIRST_FRESH_SEED + args.seeds)
        passive = simulate(None, "passive", seeds)
        passive_linear = simulate(None, "passive", seeds, linear=True)
        reference = pd.read_csv(folder / "references.csv")
        travel_budget = float(reference.loc[reference["family"] == "passive", TRAVEL].iloc[0])
        print(f"Seeds {seeds.start}-{seeds.stop - 1} (60 s each), ISO C 30 m/s, bump stops and tyre lift-off on. "
              f"Table 1's passive bus: Wk {_cell(passive[:, 0])}, travel {_cell(passive[:, 1])}; on the linear "
              f"plant (the switches off, the same seeds) Wk {_cell(passive_linear[:, 0])}, travel "
              f"{_cell(passive_linear[:, 1])}.\n")
        for title, force_budget in (("at the passive bus's RMS travel", None), ("at an RMS force <= 1 kN", 1000.0)):
            print(f"Each family's best design {title} (picked on the study's seeds 0-2), on the fresh seeds:\n")
            print("| family | design | study's Wk (seeds 0-2) | Wk RMS, m/s^2: mean +/- sd [range] | "
                  "/ passive | RMS travel, m | RMS force, N | linear plant's Wk, same seeds |")
            print("|---|---|---|---|---|---|---|---|")
            chosen = picks(folder, travel_budget, force_budget)
            for family, k, row in chosen:
                path = folder / "configs" / f"{family}_{k:03d}.yaml"
                runs, linear = simulate(path, family, seeds), simulate(path, family, seeds, linear=True)
                design = ", ".join(f"{name[6:]} {row[name]:.4g}" for name in row
                                   if name.startswith("param_") and pd.notna(row[name]))
                print(f"| {family} | {design} | {row[WK]:.4g} | {_cell(runs[:, 0])} | "
                      f"{runs[:, 0].mean() / passive[:, 0].mean():.3f} | {runs[:, 1].mean():.4g} | "
                      f"{runs[:, 2].mean():.4g} | {linear[:, 0].mean():.4g} |")
            outside = sorted(set(pd.read_csv(folder / "fronts.csv")["family"]) - {family for family, _, _ in chosen})
            print(f"\nNo front point within this budget: {', '.join(outside)}.\n" if outside else "")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
