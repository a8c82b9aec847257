"""The bus's networks on the full bus's design axes (issue 24): ``python bench/nn_bus_design.py [--folder DIR]``.

``configs/design/full_iso_c.yaml``'s road (ISO C at 20 m/s, the two tracks coherent) and its verification (3 seeds
of 60 s, ``sim.design.files.road_config``), each network simulated as sim.design's verification simulates a
point, its objectives as the study takes them (``sim.design.verify.bus_worst``: the worst seat's Wk RMS, the
worst corner's RMS travel, tyre load ratio and force): the mean over the seeds with its 95 % interval (Student t
over the 3 seeds, as ``sim.design.verify``). The networks have no exact statistics (nonlinear; the P-taught one
learns on line), so they are simulated, not searched. Rows:

- ``nn``: the full bus's own weights (``nn_full_bus.pt``), P-taught, learning on line (``sim.run``'s default);
- the comfort-trained network, seed 0 of the default command (``nn_comfort_full_bus.pt``, the P term beside),
  frozen, as ``configs/nn_comfort.yaml`` runs it;
- with ``--folder``: the files ``full_bus_nop_nb_<k>.pt`` (no P term, no barrier) and ``full_bus_nop_<k>.pt``
  (no P term, the barrier on) there, seeds of ``python bench/nn_comfort_bus.py --vehicle full_bus --variant no_p
  --variant no_p_barrier --folder DIR``, each simulated alike, then the mean over the seeds +/- their sample
  standard deviation [the worst];
- passive, skyhook, lqr and full_lqr at the config's gains, simulated alike: beside the exact values that
  ``python -m sim.design configs/design/full_iso_c.yaml`` prints for them (docs/design.md), the simulation's own
  bias (the 60-s runs' start-up transient).
"""

from __future__ import annotations

import os

if __name__ == "__main__":  # run as the command only: a test that imports this module must not change the
    # environment its worker's later subprocesses inherit (their BLAS would pick other kernels than its own)
    os.environ.setdefault("OPENBLAS_CORETYPE", "Haswell")  # as bench/nn_comfort_bus.py

import pathlib  # noqa: E402
import re  # noqa: E402
import sys  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

STUDY = ROOT / "configs" / "design" / "full_iso_c.yaml"
OBJECTIVES = (("Wk RMS m/s2 (worst seat)", "wk_rms_body_acc_m_s2", 1.0, ".4f"),
              ("RMS travel mm (worst corner)", "rms_suspension_travel_m", 1e3, ".2f"),
              ("RMS tyre load ratio", "rms_tyre_load_ratio", 1.0, ".4f"),
              ("RMS force N (largest corner)", "rms_force_n", 1.0, ".0f"))
BASELINES = ("passive", "skyhook", "lqr", "full_lqr")


def simulate(study, controller: str, changes: dict) -> list[dict]:
    """The study's objectives of ``controller`` with ``changes`` on each verification seed (full bus)."""
    import numpy as np

    from sim.design.files import road_config
    from sim.design.verify import bus_worst
    from sim.suite.fast_episode import run_fast_bus_episode

    runs = []
    for seed in range(int(study.verify["seeds"])):
        config = road_config(study, controller, changes, seed)
        with np.errstate(all="ignore"):
            result = run_fast_bus_episode(config, controller, "iso", seed, study.vehicle)
        if not result.ok:
            raise RuntimeError(f"{controller} with {changes} on seed {seed}: {result.message}")
        runs.append(bus_worst(result.metrics, config))
    return runs


def interval(values) -> tuple[float, float]:
    """The mean and the half width of its 95 % Student-t interval."""
    import math

    import numpy as np
    from scipy import stats

    values = np.asarray(values, dtype=float)
    return float(values.mean()), float(stats.t.ppf(0.975, len(values) - 1) * values.std(ddof=1) / math.sqrt(len(values)))


def frozen(path: pathlib.Path, kp: float) -> dict:
    return {"controllers.nn.weights": str(path), "controllers.nn.learn_online": False, "controllers.nn.kp": kp}


SEED_VARIANTS = (("nop_nb", "comfort-trained nn, no P term, no travel barrier, frozen"),  # (file tag, row label)
                 ("nop", "comfort-trained nn, no P term, frozen"))


def seed_files(folder: pathlib.Path | None, tag: str = "nop_nb") -> list[pathlib.Path]:
    """The no-P full-bus seeds of the variant ``tag`` in ``folder``, by seed."""
    if folder is None:
        return []
    found = [(int(m.group(1)), p) for p in folder.glob(f"full_bus_{tag}_*.pt")
             if (m := re.fullmatch(rf"full_bus_{tag}_(\d+)\.pt", p.name))]
    return [p for _, p in sorted(found)]


def main(argv=None) -> int:
    from sim import cli

    parser = cli.ArgumentParser(prog="bench/nn_bus_design.py", description=__doc__.splitlines()[0])
    parser.add_argument("--folder", type=pathlib.Path, help="bench/nn_comfort_bus.py's --folder: its no-P full-bus seeds")
    args, code = parser.parse_or_exit_code(argv)
    if args is None:
        return code
    if args.folder is not None and not args.folder.is_dir():
        print(f"bench/nn_bus_design.py: --folder {str(args.folder)!r}: not a folder", file=sys.stderr)
        return 2
    from nn_variants import summary

    from sim.design.study import load_study

    study = load_study(STUDY)
    comfort = ROOT / "controllers" / "weights" / "nn_comfort_full_bus.pt"
    rows = [("nn (nn_full_bus.pt: FEL, P teacher, learning on line)", "nn", {}),
            ("comfort-trained nn, P term beside, seed 0 (nn_comfort_full_bus.pt), frozen", "nn", frozen(comfort, 126143.0))]
    rows += [(f"{name}, the config's gains", name, {}) for name in BASELINES]
    header = "| controller | seeds | " + " | ".join(f"{label} (95 % CI)" for label, *_ in OBJECTIVES) + " |"
    print(f"**on full_iso_c's axes: {study.verify['seeds']} seeds x {study.verify['duration_s']:g} s, simulated**\n")
    print(header + "\n|---|---:|" + "---|" * len(OBJECTIVES))
    for label, controller, changes in rows:
        runs = simulate(study, controller, changes)
        cells = []
        for _, name, scale, digits in OBJECTIVES:
            mean, half = interval([scale * r[name] for r in runs])
            cells.append(f"{mean:{digits}} +- {half:{digits}}")
        print(f"| {label} | {len(runs)} | " + " | ".join(cells) + " |", flush=True)
    found = [(label, seed_files(args.folder, tag)) for tag, label in SEED_VARIANTS]
    if any(files for _, files in found):
        print(f"\n**the no-P variants' training seeds on full_iso_c's axes (the mean of each seed's "
              f"{study.verify['seeds']} runs; across seeds: mean +/- sd [worst])**\n")
        print("| variant | training seeds | " + " | ".join(label for label, *_ in OBJECTIVES) + " |")
        print("|---|---:|" + "---|" * len(OBJECTIVES))
    for label, files in found:
        if not files:
            continue
        means = [{name: interval([r[name] for r in simulate(study, "nn", frozen(path, 0.0))])[0]
                  for _, name, _, _ in OBJECTIVES} for path in files]
        cells = [summary([scale * m[name] for m in means], digits, False) for _, name, scale, digits in OBJECTIVES]
        print(f"| {label} | {len(files)} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
