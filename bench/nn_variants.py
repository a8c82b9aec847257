"""The network's input set and its training signal (teacher), measured with seeds (issue 24): ``python bench/nn_variants.py``.

Rows (quarter bus, configs/default.yaml: 20 kN, 1 kHz; the network learning on line in every run):

- the input sets, each trained by ``python -m sim.train`` as the shipped weights are (feedback-error
  learning with the P controller as teacher, 50 000 on-line steps, Table 2's N): the deflection alone
  (Fig. 3), the deflection and its rate, and today's four inputs (with the body velocity and
  acceleration). Seed k trains ``--seed k --set controllers.nn.init_seed=k`` (the random roads and the
  initial weights); seed 0 of today's inputs is the shipped ``nn_default.pt``'s command, and the
  script checks that it gives that file's weights (seeds are not picked after looking: all are shown).
- the training signal: today's network taught by skyhook instead of P (``controllers.nn.teacher=skyhook``:
  the feedback force beside the network and its error are -c_sky Y1', c_sky 18 400 N s/m, trained the
  same way: a comfort teacher), or by the LQR (``teacher=lqr``: -K x of controllers.lqr's default design), the same network not trained (``controllers.nn.weights=null``, initial
  weights from ``init_seed`` k, learning on line from the first step); and, one run each (no seed), the
  P controller alone (no network), skyhook (the comfort teacher) and LQR, with their configured gains.

Each is run on the 0.1 m step, the 0.08 m bump at 10 m/s and ISO 8608 class C at 20 m/s, 5 s. Cells are
mean +/- sample standard deviation over the seeds, then the worst seed in brackets: comfort (Wk RMS body
acceleration, VDV), the paper's objective (deflection overshoot % of the road height, settling: the last
time |Y1 - Y2| > 2 % of it; "> 5" not settled, counted as 5 s in the mean, which is then a lower bound
">="), and the budget (RMS travel, RMS force). ``--seeds N`` (default 5), ``--iterations N`` (default 50 000).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

DROP = "=null"
INPUT_SETS = (  # (label, --set options of controllers.nn.inputs)
    ("deflection alone (Fig. 3)", [f"controllers.nn.inputs.{k}{DROP}" for k in
                                   ("suspension_velocity", "body_velocity", "body_acceleration")]),
    ("deflection and its rate", [f"controllers.nn.inputs.{k}{DROP}" for k in ("body_velocity", "body_acceleration")]),
    ("today's: deflection, rate, body velocity, body acceleration", []),
)
ROADS = (("step 0.1 m", "step", []), ("bump 0.08 m, 10 m/s", "bump", []),
         ("ISO C, 20 m/s", "iso", ["roads.iso.road_class=C", "roads.iso.speed_m_s=20.0"]))
# (column, metric, scale, digits, the worse end: max)
COLUMNS = (("Wk RMS m/s2", "wk_rms_body_acc_m_s2", 1.0, ".3f"), ("VDV m/s1.75", "vdv_m_s1_75", 1.0, ".3f"),
           ("overshoot %", "overshoot_pct", 1.0, ".1f"), ("settling s", "settling_time_s", 1.0, ".3f"),
           ("RMS travel mm", "rms_suspension_travel_m", 1e3, ".2f"), ("RMS force kN", "rms_force_n", 1e-3, ".2f"))
SHIPPED = ROOT / "controllers" / "weights" / "nn_default.pt"
DURATION_S = 5.0

from sim.analysis.seed_summary import summary  # noqa: E402,F401 (the bench scripts import it from here)


def evaluate(overrides: list[str], controller: str = "nn") -> dict[str, dict]:
    """Each road's metrics of ``controller`` with these overrides."""
    import numpy as np

    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_episode

    out = {}
    for _, road, road_overrides in ROADS:
        config = load_config(None, [f"run.road={road}", f"simulation.duration_s={DURATION_S!r}", *road_overrides,
                                    *overrides])
        with np.errstate(all="ignore"):
            result = run_fast_episode(config, controller, road, None)
        if not result.ok:
            raise RuntimeError(f"{controller} on {road} with {overrides}: {result.message}")
        out[road] = result.metrics
    return out


def same_weights(path: pathlib.Path, other: pathlib.Path) -> bool:
    import torch

    a, b = (torch.load(p, weights_only=True)["weights"] for p in (path, other))
    return all(torch.equal(a[k], b[k]) for k in a)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="training seeds per row (default 5)")
    parser.add_argument("--iterations", type=int, default=50_000, help="on-line training steps (default 50 000)")
    args = parser.parse_args(argv)
    if not 1 <= args.seeds <= 100 or not 1 <= args.iterations <= 10_000_000:
        print("bench/nn_variants.py: --seeds must be in 1..100 and --iterations in 1..10,000,000", file=sys.stderr)
        return 2
    from sim import train

    started = time.perf_counter()
    rows = []  # (label, seeds, [per-seed metrics by road])
    with tempfile.TemporaryDirectory() as folder:
        for label, inputs in (*INPUT_SETS, *((f"today's inputs", [f"controllers.nn.teacher={teacher}"])
                                         for teacher in ("skyhook", "lqr"))):
            runs = []
            for seed in range(args.seeds):
                path = pathlib.Path(folder) / f"w{len(rows)}_{seed}.pt"
                options = [*inputs, f"controllers.nn.init_seed={seed}"]
                code = train.main(["--quiet", "--iterations", str(args.iterations), "--seed", str(seed), "--out",
                                   str(path), *sum((["--set", o] for o in options), [])])
                if code != 0:
                    raise RuntimeError(f"training {label} seed {seed} failed ({code})")
                if not inputs and seed == 0 and args.iterations == 50_000 and not same_weights(path, SHIPPED):
                    print(f"note: seed 0 of today's inputs does not reproduce {SHIPPED.name} here", file=sys.stderr)
                runs.append(evaluate([*inputs, f"controllers.nn.weights={json.dumps(str(path))}"]))
                print(f"{label}, seed {seed}: {time.perf_counter() - started:.0f} s", file=sys.stderr, flush=True)
            teacher = next((o.split("=")[1] for o in inputs if o.startswith("controllers.nn.teacher=")), "P")
            rows.append((f"{label}; FEL, {teacher} teacher, {args.iterations:,} steps", args.seeds, runs))
    untrained = [evaluate(["controllers.nn.weights=null", f"controllers.nn.init_seed={seed}"])
                 for seed in range(args.seeds)]
    rows.append(("today's inputs, not trained (initial weights, learning on line)", args.seeds, untrained))
    rows += [("P alone (no network)", 1, [evaluate([], "p")]), ("skyhook (the comfort teacher)", 1,
             [evaluate([], "skyhook")]), ("lqr", 1, [evaluate([], "lqr")])]
    for road_label, road, _ in ROADS:
        print(f"\n**nn inputs and teachers, {road_label}, {DURATION_S:g} s**\n")
        print("| network | seeds | " + " | ".join(c for c, *_ in COLUMNS) + " |")
        print("|---|---:|" + "---|" * len(COLUMNS))
        for label, seeds, runs in rows:
            cells = [summary([scale * r[road][metric] if r[road][metric] is not None else None for r in runs],
                             digits, metric == "settling_time_s") for _, metric, scale, digits in COLUMNS]
            print(f"| {label} | {seeds} | " + " | ".join(cells) + " |")
    print(f"\n({time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
