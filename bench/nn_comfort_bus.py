"""The comfort-trained network on the half and full bus (issue 24), with seeds: ``python bench/nn_comfort_bus.py``.

Every trained row is ``python -m sim.train --vehicle V --ctrl nn --objective comfort --seed k --set
controllers.nn.init_seed=k`` (k = 0..4: the training roads and the initial weights; the off-line descent of
``sim.suite.comfort_training`` through the linear bus, 2000 gradient steps), the one network at every corner, run
in MuJoCo frozen (``learn_online=false``) beside the P term it was trained with. Three variants (``--variant``),
the quarter bus's three rows: ``p``, the default command (the P term of Fig. 3 beside the network, the travel
barrier on), ``no_p_barrier`` (``--set controllers.nn.kp=0.0``: no P term, the barrier on) and ``no_p``, the
quarter bus's most comfortable one (``--set controllers.nn.kp=0.0 --no-barrier``: no P term, no travel barrier).
Beside them, one run each at their configured gains: the shipped ``nn`` as ``sim.run --ctrl nn`` runs it on that
bus (P-taught, learning on line), ``full_lqr`` (the whole-vehicle LQR), ``lqr`` at every corner, skyhook and the
passive bus. Default config (20 kN), 5 s, on the 0.08 m bump at 10 m/s and ISO C at 20 m/s (the coherent
two-track road, run.seed 0). Cells: mean +/- sample standard deviation [the worst seed: the largest value]
(``bench/nn_variants.py``'s ``summary``); the comfort columns are the worst seat's, the others the worst corner's.

The shipped files ``controllers/weights/nn_comfort_<vehicle>.pt`` are seed 0 of the default command (``p``), a
rule fixed before any seed was evaluated. A training costs minutes (docs/nn.md), so seed 0's row of ``p`` is the
shipped file itself (its recorded command and seed checked) unless ``--retrain-seed-0``, which trains it again and
says whether it gives that file's weights here; the no-P variants have no shipped file and train all their seeds.
``--seeds N`` (default 5), ``--iterations N`` (gradient steps, default 2000), ``--jobs N`` (trainings at once,
default 2), ``--vehicle V`` (default both), ``--variant p|no_p_barrier|no_p`` (repeatable; default all three),
``--folder DIR`` (keep the trained files there, ``<vehicle>_<k>.pt``, ``<vehicle>_nop_<k>.pt`` and
``<vehicle>_nop_nb_<k>.pt``; a file already there from the same command is used again: a long run resumes).
"""

from __future__ import annotations

import os

if __name__ == "__main__":  # run as the command only: a test that imports this module must not change the
    # environment its worker's later subprocesses inherit (their BLAS would pick other kernels than its own)
    os.environ.setdefault("OPENBLAS_CORETYPE", "Haswell")  # as bench/nn_comfort.py: the trainings hang on BLAS's sums

import concurrent.futures  # noqa: E402
import json  # noqa: E402
import pathlib  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from nn_variants import same_weights, summary  # noqa: E402

from sim.suite.comfort_training import DEFAULT_STEPS  # noqa: E402

VEHICLES = ("half_bus", "full_bus")
KP = 126143.0
# name: (row label, kp, sim.train's options beside the default command, file name's tag in --folder)
VARIANTS = {"p": ("comfort-trained nn, P term beside (Fig. 3), frozen", KP, [], ""),
            "no_p_barrier": ("comfort-trained nn, no P term, frozen", 0.0, ["--set", "controllers.nn.kp=0.0"], "nop_"),
            "no_p": ("comfort-trained nn, no P term, no travel barrier, frozen", 0.0,
                     ["--set", "controllers.nn.kp=0.0", "--no-barrier"], "nop_nb_")}
DURATION_S = 5.0
ROADS = (("bump 0.08 m, 10 m/s", "bump", []),
         ("ISO C, 20 m/s", "iso", ["roads.iso.road_class=C", "roads.iso.speed_m_s=20.0"]))
# (column, metric pattern, scale, digits): {c} a corner, {s} a seat; the cell is the worst of them
COLUMNS = (("worst seat Wk RMS m/s2", "seat_{s}_wk_rms_m_s2", 1.0, ".3f"),
           ("worst seat VDV m/s1.75", "seat_{s}_vdv_m_s1_75", 1.0, ".3f"),
           ("RMS travel mm", "{c}_rms_suspension_travel_m", 1e3, ".2f"),
           ("peak travel mm", "{c}_peak_deflection_m", 1e3, ".1f"),
           ("RMS tyre load %", "{c}_rms_tyre_load_ratio", 100.0, ".2f"),
           ("RMS force kN", "{c}_rms_force_n", 1e-3, ".2f"))
BASELINES = (("shipped nn (FEL, P teacher, learning on line)", "nn"), ("full_lqr", "full_lqr"),
             ("lqr (every corner)", "lqr"), ("skyhook", "skyhook"), ("passive", "passive"))


def shipped(vehicle: str) -> pathlib.Path:
    return ROOT / "controllers" / "weights" / f"nn_comfort_{vehicle}.pt"


def training_argv(vehicle: str, seed: int, iterations: int, out: pathlib.Path, variant: str = "p") -> list[str]:
    return ["--vehicle", vehicle, "--ctrl", "nn", "--objective", "comfort", "--quiet", "--iterations", str(iterations),
            "--seed", str(seed), "--out", str(out), "--set", f"controllers.nn.init_seed={seed}", *VARIANTS[variant][2]]


def trained_by(path: pathlib.Path, argv: list[str]) -> bool:
    """Whether ``path`` holds the weights that ``python -m sim.train`` with ``argv`` wrote."""
    import torch

    if not path.exists():
        return False
    return torch.load(path, weights_only=True)["training"]["command"] == " ".join(["python -m sim.train", *argv])


def check_shipped(vehicle: str) -> None:
    """The shipped file is seed 0 of the default command on ``vehicle`` (what seed 0's row stands for)."""
    import torch

    training = torch.load(shipped(vehicle), weights_only=True)["training"]
    if (training.get("vehicle"), training["seed"], training["iterations"], training["kp"]) != (vehicle, 0,
                                                                                              DEFAULT_STEPS, KP):
        raise RuntimeError(f"{shipped(vehicle)} is not seed 0 of the default command: {training['command']}")


def train(vehicle: str, seed: int, iterations: int, out: pathlib.Path, variant: str = "p") -> None:
    """One training, in its own process (the trainings run side by side); a file from the same command is kept."""
    argv = training_argv(vehicle, seed, iterations, out, variant)
    if trained_by(out, argv):
        return
    done = subprocess.run([sys.executable, "-m", "sim.train", *argv], cwd=ROOT,
                          env={**os.environ, "PYTHONPATH": str(ROOT)}, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"training {vehicle} {variant} seed {seed} failed ({done.returncode}): {done.stderr.strip()}")


def evaluate(vehicle: str, overrides: list[str], controller: str = "nn") -> dict[str, dict[str, float]]:
    """Each road's worst-seat and worst-corner figures of ``controller`` on ``vehicle`` (MuJoCo, lean loop)."""
    import numpy as np

    from models import bus as mb
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_bus_episode

    out = {}
    for _, road, road_overrides in ROADS:
        config = load_config(None, [f"run.vehicle={vehicle}", f"run.road={road}",
                                    f"simulation.duration_s={DURATION_S!r}", *road_overrides, *overrides])
        with np.errstate(all="ignore"):
            result = run_fast_bus_episode(config, controller, road, None, vehicle)
        if not result.ok:
            raise RuntimeError(f"{controller} on the {vehicle}'s {road} with {overrides}: {result.message}")
        seats = [seat.name for seat in config.bus.seats]
        out[road] = {metric: max(result.metrics[metric.format(c=c, s=s)] for c in mb.CORNERS[vehicle] for s in seats)
                     for _, metric, _, _ in COLUMNS}
    return out


def frozen(path: pathlib.Path, kp: float = KP) -> list[str]:
    return [f"controllers.nn.weights={json.dumps(str(path))}", "controllers.nn.learn_online=false",
            f"controllers.nn.kp={kp!r}"]


def print_road_tables(title: str, rows) -> None:
    """One markdown table a road of ``ROADS``, headed "``title``, <road>, 5 s"; ``rows``: (label, seeds, runs), a
    run being ``evaluate``'s figures by road (also bench/nn_teacher_bus.py's tables)."""
    for road_label, road, _ in ROADS:
        print(f"\n**{title}, {road_label}, {DURATION_S:g} s**\n")
        print("| controller | seeds | " + " | ".join(c for c, *_ in COLUMNS) + " |")
        print("|---|---:|" + "---|" * len(COLUMNS))
        for label, seeds, runs in rows:
            cells = [summary([scale * r[road][metric] for r in runs], digits, False)
                     for _, metric, scale, digits in COLUMNS]
            print(f"| {label} | {seeds} | " + " | ".join(cells) + " |")


def trained_files(vehicles, variants, seeds: int, own_seed_0: bool, folder: pathlib.Path) -> dict:
    """(vehicle, variant, seed) -> the weights file of that row: in ``folder``, or the shipped file for seed 0 of
    ``p`` unless ``own_seed_0``."""
    paths = {(v, n, k): folder / f"{v}_{VARIANTS[n][3]}{k}.pt" for v in vehicles for n in variants for k in range(seeds)}
    if not own_seed_0 and "p" in variants:
        for vehicle in vehicles:
            check_shipped(vehicle)
            paths[(vehicle, "p", 0)] = shipped(vehicle)
    return paths


def main(argv=None) -> int:
    from sim import cli

    parser = cli.ArgumentParser(prog="bench/nn_comfort_bus.py", description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="training seeds per vehicle (default 5)")
    parser.add_argument("--iterations", type=int, default=DEFAULT_STEPS, help=f"gradient steps (default {DEFAULT_STEPS})")
    parser.add_argument("--jobs", type=int, default=2, help="trainings at once (default 2)")
    parser.add_argument("--vehicle", choices=VEHICLES, action="append", help="half_bus or full_bus (default both)")
    parser.add_argument("--variant", choices=tuple(VARIANTS), action="append",
                        help="p (the P term beside, the barrier on), no_p_barrier (no P term, the barrier on) or "
                             "no_p (neither); repeatable, default all three")
    parser.add_argument("--retrain-seed-0", action="store_true", help="train seed 0 again (else: the shipped file)")
    parser.add_argument("--folder", type=pathlib.Path, help="keep the trained files here (and reuse them)")
    args, code = parser.parse_or_exit_code(argv)
    if args is None:
        return code
    if not 1 <= args.seeds <= 100 or not 1 <= args.iterations <= 100_000 or not 1 <= args.jobs <= 64:
        print("bench/nn_comfort_bus.py: --seeds must be in 1..100, --iterations in 1..100,000 and --jobs in 1..64",
              file=sys.stderr)
        return 2
    import torch

    vehicles = list(dict.fromkeys(args.vehicle or VEHICLES))
    variants = [n for n in VARIANTS if n in (args.variant or VARIANTS)]
    started = time.perf_counter()
    own_seed_0 = args.retrain_seed_0 or args.iterations != DEFAULT_STEPS
    with tempfile.TemporaryDirectory() as scratch:
        folder = args.folder or pathlib.Path(scratch)
        folder.mkdir(parents=True, exist_ok=True)
        paths = trained_files(vehicles, variants, args.seeds, own_seed_0, folder)
        todo = [(v, n, k, p) for (v, n, k), p in paths.items() if p.parent == folder]
        kept = sum(trained_by(p, training_argv(v, k, args.iterations, p, n)) for v, n, k, p in todo)
        with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
            for future in [pool.submit(train, v, k, args.iterations, p, n) for v, n, k, p in todo]:
                future.result()
        cpu = resource.getrusage(resource.RUSAGE_CHILDREN)
        print(f"{len(todo) - kept} trainings run ({kept} found in --folder, {len(paths) - len(todo)} shipped): "
              f"{time.perf_counter() - started:.0f} s wall, {cpu.ru_utime:.0f} s user CPU", file=sys.stderr, flush=True)
        tables = {}
        for vehicle in vehicles:
            rows, costs = [], []
            for variant in variants:
                label, kp, _, _ = VARIANTS[variant]
                runs, first, last = [], [], []
                for seed in range(args.seeds):
                    path = paths[(vehicle, variant, seed)]
                    if (variant, seed) == ("p", 0) and own_seed_0 and args.iterations == DEFAULT_STEPS \
                            and shipped(vehicle).exists():
                        same = same_weights(path, shipped(vehicle))
                        print(f"note: seed 0 {'gives' if same else 'does NOT give'} {shipped(vehicle).name}'s "
                              "weights here", file=sys.stderr)
                    training = torch.load(path, weights_only=True)["training"]
                    first.append(training["cost_first"])
                    last.append(training["cost_last"])
                    runs.append(evaluate(vehicle, frozen(path, kp)))
                rows.append((label, args.seeds, runs))
                if variant == "p":
                    rows.append(("its seed 0 (the default command: the shipped file)", 1, runs[:1]))
                costs.append((label.removeprefix("comfort-trained nn, ").removesuffix(", frozen"), first, last))
            rows += [(label, 1, [evaluate(vehicle, [], name)]) for label, name in BASELINES]
            tables[vehicle] = (rows, costs)
            print(f"{vehicle}: {time.perf_counter() - started:.0f} s", file=sys.stderr, flush=True)
    for vehicle in vehicles:
        rows, costs = tables[vehicle]
        print_road_tables(f"comfort-trained nn on the {vehicle.replace('_', ' ')}", rows)
        print(f"\n**the training cost on the {vehicle.replace('_', ' ')} (16 training roads, 2 s each), before and "
              "after the descent**\n")
        print("| variant | seeds | cost at the initial weights | cost after training |")
        print("|---|---:|---|---|")
        for label, first, last in costs:
            print(f"| {label} | {len(first)} | {summary(first, '.4g', False)} | {summary(last, '.4g', False)} |")
    print(f"\n({time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
