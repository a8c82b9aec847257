"""The network taught by skyhook, the LQR or the P controller on the half and full bus (issue 24), with seeds.

``python bench/nn_teacher_bus.py``: the comfort teachers (skyhook, LQR) by default, ``--teacher p`` the shipped one's.

Every trained row is ``python -m sim.train --vehicle V --ctrl nn --iterations 50000 --seed k --set
controllers.nn.teacher=T --set controllers.nn.init_seed=k`` (k = 0..4: the training roads and the initial
weights): feedback-error learning on line, as the shipped P-taught bus network is trained, with skyhook (``T =
skyhook``: the feedback force beside the network and its error -c_sky Y1', the config's controllers.nn.c_sky) or the LQR
(``lqr``: -K x of controllers.lqr's default design) in the P controller's place; the one network at every corner
(each corner's copy learns on its own signals, the next episode starts from their mean). It is then run as the
quarter bus's variant is (``bench/nn_variants.py``): beside its teacher, learning on line. Beside them, one run
each at their configured gains: the teacher alone (``skyhook``; ``lqr`` at every corner), the shipped ``nn``
(P-taught, learning on line), ``full_lqr`` and the passive bus (``bench/nn_comfort_bus.py``'s baselines), and
skyhook at 10 and 100 times its c_sky (the teacher made stiff: what the network's force is measured against).

Roads, columns and cells are ``bench/nn_comfort_bus.py``'s: default config (20 kN), 5 s, the 0.08 m bump at
10 m/s and ISO C at 20 m/s; the comfort columns the worst seat's, the others the worst corner's; mean +/- sample
standard deviation [the worst seed]. ``--seeds N`` (default 5), ``--iterations N`` (default 50 000), ``--vehicle
V`` (repeatable, default both), ``--teacher skyhook|lqr|p`` (repeatable, default skyhook and lqr; ``p``: Fig. 3's
P controller, the teacher of the shipped ``nn_half_bus.pt`` and ``nn_full_bus.pt``, whose seed 0 is that file bit for
bit: its spread over seeds), ``--folder DIR`` (keep the trained files, ``<vehicle>_<teacher>_<k>.pt``; a file there
from the same command is used again).
"""

from __future__ import annotations

import contextlib
import json
import pathlib
import resource
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from nn_comfort_bus import BASELINES, VEHICLES, evaluate, print_road_tables, trained_by  # noqa: E402

TEACHERS = ("p", "skyhook", "lqr")
DEFAULT_TEACHERS = ("skyhook", "lqr")  # the comfort teachers; ``p``: the shipped bus network's own training, seeded
ITERATIONS = 50_000  # Table 2's N, the shipped bus network's
# skyhook at these multiples of c_sky: the teacher stiffened towards "hold the body still", which FEL drives the
# network to (docs/nn.md); chosen after a scan of 1.5 to 100, both shown, to compare at the network's force
HIGH_GAINS = (10, 100)


def skyhook_c_sky() -> float:
    """N s/m: the config's controllers.skyhook.c_sky, the skyhook the stiff rows multiply (``evaluate`` runs it)."""
    from sim.config import load_config

    return float(load_config(None).controllers["skyhook"]["c_sky"])


def training_argv(vehicle: str, teacher: str, seed: int, iterations: int, out: pathlib.Path) -> list[str]:
    return ["--vehicle", vehicle, "--ctrl", "nn", "--quiet", "--iterations", str(iterations), "--seed", str(seed),
            "--out", str(out), "--set", f"controllers.nn.teacher={teacher}", "--set",
            f"controllers.nn.init_seed={seed}"]


def taught(path: pathlib.Path, teacher: str) -> list[str]:
    """The overrides that run the trained file beside its teacher, learning on line (the quarter bus's way)."""
    return [f"controllers.nn.teacher={teacher}", f"controllers.nn.weights={json.dumps(str(path))}"]


def main(argv=None) -> int:
    from sim import cli, train

    parser = cli.ArgumentParser(prog="bench/nn_teacher_bus.py", description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="training seeds per row (default 5)")
    parser.add_argument("--iterations", type=int, default=ITERATIONS, help=f"on-line steps (default {ITERATIONS:,})")
    parser.add_argument("--vehicle", choices=VEHICLES, action="append", help="half_bus or full_bus (default both)")
    parser.add_argument("--teacher", choices=TEACHERS, action="append", help="skyhook, lqr or p (default skyhook and lqr)")
    parser.add_argument("--folder", type=pathlib.Path, help="keep the trained files here (and reuse them)")
    args, code = parser.parse_or_exit_code(argv)
    if args is None:
        return code
    if not 1 <= args.seeds <= 100 or not 1 <= args.iterations <= 10_000_000:
        print("bench/nn_teacher_bus.py: --seeds must be in 1..100 and --iterations in 1..10,000,000", file=sys.stderr)
        return 2
    vehicles = list(dict.fromkeys(args.vehicle or VEHICLES))
    teachers = [t for t in TEACHERS if t in (args.teacher or DEFAULT_TEACHERS)]
    started = time.perf_counter()
    tables = {}
    with tempfile.TemporaryDirectory() as scratch:
        folder = args.folder or pathlib.Path(scratch)
        folder.mkdir(parents=True, exist_ok=True)
        for vehicle in vehicles:
            rows = []
            for teacher in teachers:
                runs = []
                for seed in range(args.seeds):  # one training at a time: each is ~10-20 s of one core
                    path = folder / f"{vehicle}_{teacher}_{seed}.pt"
                    options = training_argv(vehicle, teacher, seed, args.iterations, path)
                    if not trained_by(path, options):
                        with contextlib.redirect_stdout(sys.stderr):  # its "trained ..." line: not in the tables
                            code = train.main(options)
                        if code != 0:
                            raise RuntimeError(f"training {vehicle} {teacher} teacher seed {seed} failed ({code})")
                    runs.append(evaluate(vehicle, taught(path, teacher)))
                    print(f"{vehicle}, {teacher} teacher, seed {seed}: {time.perf_counter() - started:.0f} s",
                          file=sys.stderr, flush=True)
                rows.append((f"nn, FEL, {teacher} teacher, {args.iterations:,} steps, learning on line", args.seeds,
                             runs))
            rows += [(label, 1, [evaluate(vehicle, [], name)]) for label, name in BASELINES]
            c_sky = skyhook_c_sky()
            rows += [(f"skyhook, c_sky x {g} ({g * c_sky:,.0f} N s/m)", 1,
                      [evaluate(vehicle, [f"controllers.skyhook.c_sky={g * c_sky!r}"], "skyhook")]) for g in HIGH_GAINS]
            tables[vehicle] = rows
    for vehicle, rows in tables.items():
        by = "the P controller" if teachers == ["p"] else "its teacher" if "p" in teachers else "a comfort teacher"
        print_road_tables(f"nn taught by {by} on the {vehicle.replace('_', ' ')}", rows)
    cpu = resource.getrusage(resource.RUSAGE_SELF)
    print(f"\n({time.perf_counter() - started:.0f} s wall, {cpu.ru_utime:.0f} s user CPU)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
