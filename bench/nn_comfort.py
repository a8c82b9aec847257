"""The paper's network trained on the comfort objective directly (issue 24), with seeds: ``python bench/nn_comfort.py``.

Every trained row is ``python -m sim.train --ctrl nn --objective comfort --seed k --set
controllers.nn.init_seed=k`` (k = 0..4: the training roads and the initial weights; the off-line descent of
``sim.suite.comfort_training``, 2000 gradient steps), with the P term of Fig. 3 beside the network
(``controllers.nn.kp`` 126 143 N/m, the default) or without it (``--set controllers.nn.kp=0.0``), and without it
and without the cost's travel barrier (``--no-barrier``), each run in
MuJoCo by ``controllers.nn`` frozen (``learn_online=false``) beside the same P term. Beside them, one run each:
the shipped ``nn`` (P-taught by feedback-error learning, learning on line, as ``sim.run --ctrl nn`` runs it),
skyhook, the LQR and the passive bus, at their configured gains. Default config (20 kN), 5 s, on the 0.1 m
step, the 0.08 m bump at 10 m/s and ISO C at 20 m/s (run.seed 0). Cells: mean +/- sample standard deviation
[the worst seed: the largest value] (``bench/nn_variants.py``'s ``summary``).

The shipped file ``controllers/weights/nn_comfort.pt`` is seed 0 with the P term, the default command's, a
rule fixed before any seed was evaluated; seed 0's row is that file itself (its recorded command checked;
tests/test_nn_comfort.py trains it again and compares the weights) unless ``--retrain-seed-0``, which trains it
again and says whether it gives that file's weights here. ``--seeds N`` (default 5), ``--iterations N``
(gradient steps, default 2000; another count trains seed 0 too), ``--jobs N`` (processes, default 2: the
trainings are independent, one thread each).
"""

from __future__ import annotations

import os

# The trainings' outcomes hang on the last bits of BLAS's sums: a seed near the edge of two basins
# ends in one or the other (docs/nn.md: how far the kernels OpenBLAS picks by itself move the table).
# OpenBLAS's Haswell kernels, chosen before numpy loads (a user's own choice is kept), make the
# table the same in every environment of an x86-64 machine.
os.environ.setdefault("OPENBLAS_CORETYPE", "Haswell")

import argparse  # noqa: E402
import contextlib  # noqa: E402
import json  # noqa: E402
import pathlib  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from nn_variants import ROADS, evaluate, same_weights, summary  # noqa: E402

from sim.suite.comfort_training import DEFAULT_STEPS  # noqa: E402

KP = 126143.0
VARIANTS = (("P term beside (Fig. 3)", KP, []), ("no P term", 0.0, []),  # (label, kp, sim.train options)
            ("no P term, no travel barrier", 0.0, ["--no-barrier"]))
COLUMNS = (("Wk RMS m/s2", "wk_rms_body_acc_m_s2", 1.0, ".3f"), ("VDV m/s1.75", "vdv_m_s1_75", 1.0, ".3f"),
           ("overshoot %", "overshoot_pct", 1.0, ".1f"), ("settling s", "settling_time_s", 1.0, ".3f"),
           ("RMS travel mm", "rms_suspension_travel_m", 1e3, ".2f"),
           ("peak travel mm", "peak_deflection_m", 1e3, ".1f"),
           ("RMS tyre load %", "rms_tyre_load_ratio", 100.0, ".2f"), ("RMS force kN", "rms_force_n", 1e-3, ".2f"))
SHIPPED = ROOT / "controllers" / "weights" / "nn_comfort.pt"
HELD_OUT_SEED = 100  # training_roads(100): roads no row was trained on (the rows train on seeds 0..4)


def held_out_cost(overrides: list[str], controller: str = "nn") -> dict[str, float]:
    """The training cost's terms of ``controller`` run in MuJoCo (fast_episode) on the held-out roads, 2 s each."""
    import numpy as np
    import torch

    from sim.config import load_config
    from sim.suite import comfort_cost as cc
    from sim.suite.comfort_training import training_roads
    from sim.suite.fast_episode import run_fast_episode

    config = load_config(None, ["simulation.duration_s=2.0", *overrides])
    columns = {"deflection": [], "tyre_deflection": [], "force": [], "body_acc": []}
    for road in training_roads(HELD_OUT_SEED, 2.0):
        with np.errstate(all="ignore"):
            result = run_fast_episode(config, controller, "step", 0, road_profile=road)
        if not result.ok:
            raise RuntimeError(f"{controller} on a held-out road with {overrides}: {result.message}")
        trace = result.trace
        for name, values in (("deflection", trace["Y1"] - trace["Y2"]), ("tyre_deflection", trace["Y2"] - trace["W"]),
                             ("force", trace["F"]), ("body_acc", trace["body_acc"])):
            columns[name].append(values)
    run = {name: torch.as_tensor(np.array(values).T) for name, values in columns.items()}
    h = torch.as_tensor(cc.impulse_response(cc.wk_state_space(1.0 / config.simulation.control_period_s),
                                            run["force"].shape[0]))
    return {name: float(value) for name, value in cc.cost_terms(run, h, cc.CostWeights()).items()}


def frozen(path: pathlib.Path, kp: float) -> list[str]:
    return [f"controllers.nn.weights={json.dumps(str(path))}", "controllers.nn.learn_online=false",
            f"controllers.nn.kp={kp!r}"]


DESIGN_STUDY = ROOT / "configs" / "design" / "quarter_iso_c.yaml"
DESIGN_OBJECTIVES = ("wk_rms_body_acc_m_s2", "rms_suspension_travel_m", "rms_tyre_load_ratio", "rms_force_n")


def design_point(changes: dict, controller: str = "nn") -> dict[str, float]:
    """``controller`` on sim.design's axes as its verification simulates a point: the study's road (ISO C, 20
    m/s), its seeds (3) of 60 s each (``sim.design.files.road_config``), the mean of each objective."""
    import numpy as np

    from sim.design.files import road_config
    from sim.design.study import load_study
    from sim.suite.fast_episode import run_fast_episode

    study = load_study(DESIGN_STUDY)
    runs = [run_fast_episode(road_config(study, controller, changes, seed), controller, "iso", seed).metrics
            for seed in range(int(study.verify["seeds"]))]
    return {name: float(np.mean([m[name] for m in runs])) for name in DESIGN_OBJECTIVES}


def check_shipped() -> None:
    """The shipped file is seed 0 of the P-term row's command (what seed 0's row stands for unless retrained)."""
    import torch

    training = torch.load(SHIPPED, weights_only=True)["training"]
    if ((training["objective"], training["seed"], training["iterations"], training["kp"],
         training["cost_weights"].get("barrier", True)) != ("comfort", 0, DEFAULT_STEPS, KP, True)
            or training["started_from"] != "init_seed=0, init_scale=0.1"):
        raise RuntimeError(f"{SHIPPED} is not seed 0 with the P term: {training['command']}")


def trained_row(kp: float, options: list[str], seed: int, iterations: int, path: pathlib.Path | None,
                folder: str) -> dict:
    """One seed of a trained row: its training (``path`` None: train into ``folder``; else that file, the shipped
    one), its runs in MuJoCo and its costs before and after the descent. A job of the pool: nothing shared."""
    import torch

    from sim import train

    note = None
    if path is None:
        path = pathlib.Path(folder) / f"{kp!r}_{'_'.join(options)}_{seed}.pt"
        with contextlib.redirect_stdout(sys.stderr):  # its "trained ..." line: progress, not a table
            code = train.main(["--ctrl", "nn", "--objective", "comfort", "--quiet", "--iterations", str(iterations),
                               "--seed", str(seed), "--out", str(path), "--set", f"controllers.nn.init_seed={seed}",
                               "--set", f"controllers.nn.kp={kp!r}", *options])
        if code != 0:
            raise RuntimeError(f"training kp={kp!r} {options} seed {seed} failed ({code})")
        if kp == KP and not options and seed == 0 and iterations == DEFAULT_STEPS and SHIPPED.exists():
            note = (f"note: seed 0 with the P term {'gives' if same_weights(path, SHIPPED) else 'does NOT give'} "
                    f"{SHIPPED.name}'s weights here")
    training = torch.load(path, weights_only=True)["training"]
    run = evaluate(frozen(path, kp))
    run["held_out"] = held_out_cost(frozen(path, kp))
    run["design"] = design_point({"controllers.nn.weights": str(path), "controllers.nn.learn_online": False,
                                  "controllers.nn.kp": kp})
    return {"run": run, "first": training["cost_first"], "last": training["cost_last"], "note": note}


def baseline_row(name: str) -> dict:
    """One run of a controller at its configured gains (a job of the pool)."""
    run = evaluate([], name)
    run["held_out"] = held_out_cost([], name)
    run["design"] = design_point({}, name)
    return {"run": run}


def one_thread() -> None:
    """A worker's set-up: one torch thread (its BLAS's too: OMP_NUM_THREADS, set before the worker started)."""
    import torch

    torch.set_num_threads(1)


def run_jobs(jobs: list[tuple], workers: int, started: float) -> list[dict]:
    """Each (label, function, *arguments) run, the results in the jobs' order. ``workers`` > 1: in as many spawned
    processes, each on one thread (the trainings are independent and single-threaded: two of them on two cores
    halve the wall time and print the same tables, measured to the digit, docs/nn.md); 1: here, one by one."""
    def progress(label: str) -> None:
        print(f"{label}: {time.perf_counter() - started:.0f} s", file=sys.stderr, flush=True)

    if workers == 1:
        results = []
        for label, function, *arguments in jobs:
            results.append(function(*arguments))
            progress(label)
        return results
    import concurrent.futures
    import multiprocessing

    threads = {name: "1" for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
    saved = {name: os.environ.get(name) for name in threads}
    os.environ.update(threads)  # the spawned workers inherit it: their BLAS starts with one thread
    try:
        with concurrent.futures.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                                    initializer=one_thread) as pool:
            futures = {pool.submit(function, *arguments): label for label, function, *arguments in jobs}
            try:
                for future in concurrent.futures.as_completed(futures):
                    future.result()  # a failed job stops the script here, its error printed
                    progress(futures[future])
            except BaseException:
                pool.shutdown(cancel_futures=True)  # the queued jobs are dropped, the two running ones end
                raise
            return [future.result() for future in futures]
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="training seeds per row (default 5)")
    parser.add_argument("--iterations", type=int, default=DEFAULT_STEPS,
                        help=f"gradient steps (default {DEFAULT_STEPS})")
    parser.add_argument("--jobs", type=int, default=2, help="processes the runs share (default 2; 1: this one)")
    parser.add_argument("--retrain-seed-0", action="store_true",
                        help=f"train seed 0 with the P term again (else: {SHIPPED.name}, its recorded command checked)")
    args = parser.parse_args(argv)
    if not 1 <= args.seeds <= 100 or not 1 <= args.iterations <= 100_000 or not 1 <= args.jobs <= 64:
        print("bench/nn_comfort.py: --seeds must be in 1..100, --iterations in 1..100,000 and --jobs in 1..64",
              file=sys.stderr)
        return 2
    started = time.perf_counter()
    shipped_seed_0 = not args.retrain_seed_0 and args.iterations == DEFAULT_STEPS
    if shipped_seed_0:
        check_shipped()
    baselines = (("shipped nn (FEL, P teacher, learning on line)", "nn"), ("skyhook", "skyhook"), ("lqr", "lqr"),
                 ("passive", "passive"))
    with tempfile.TemporaryDirectory() as folder:
        jobs = [(f"{label}, seed {seed}", trained_row, kp, options, seed, args.iterations,
                 SHIPPED if shipped_seed_0 and kp == KP and not options and seed == 0 else None, folder)
                for label, kp, options in VARIANTS for seed in range(args.seeds)]
        jobs.sort(key=lambda job: job[6] is not None)  # the trainings first: the pool's tail is then short runs
        jobs += [(label, baseline_row, name) for label, name in baselines]
        results = dict(zip((job[0] for job in jobs), run_jobs(jobs, args.jobs, started)))
    for result in results.values():
        if result.get("note"):
            print(result["note"], file=sys.stderr)
    rows, costs = [], []
    for label, _, _ in VARIANTS:
        seeds = [results[f"{label}, seed {seed}"] for seed in range(args.seeds)]
        rows.append((f"comfort-trained nn, {label}, frozen", args.seeds, [r["run"] for r in seeds]))
        costs.append((label, [r["first"] for r in seeds], [r["last"] for r in seeds]))
    rows += [(label, 1, [results[label]["run"]]) for label, _ in baselines]
    for road_label, road, _ in ROADS:
        print(f"\n**comfort-trained nn, {road_label}, 5 s**\n")
        print("| controller | seeds | " + " | ".join(c for c, *_ in COLUMNS) + " |")
        print("|---|---:|" + "---|" * len(COLUMNS))
        for label, seeds, runs in rows:
            cells = [summary([scale * r[road][metric] if r[road][metric] is not None else None for r in runs],
                             digits, metric == "settling_time_s") for _, metric, scale, digits in COLUMNS]
            print(f"| {label} | {seeds} | " + " | ".join(cells) + " |")
    terms = ("total", "comfort", "travel", "tyre", "force", "stop")
    print(f"\n**the training cost on held-out roads (training_roads({HELD_OUT_SEED}), 16 roads of 2 s), run in "
          "MuJoCo**\n")
    print("| controller | seeds | " + " | ".join(f"J {t}" if t == "total" else t for t in terms) + " |")
    print("|---|---:|" + "---|" * len(terms))
    for label, seeds, runs in rows:
        print(f"| {label} | {seeds} | " + " | ".join(summary([r["held_out"][t] for r in runs], ".4f", False)
                                                    for t in terms) + " |")
    print(f"\n**on sim.design's axes: {DESIGN_STUDY.relative_to(ROOT)}'s road and verification (ISO C 20 m/s, "
          "3 seeds of 60 s, the mean), simulated**\n")
    print("| controller | seeds | " + " | ".join(f"`{name}`" for name in DESIGN_OBJECTIVES) + " |")
    print("|---|---:|" + "---|" * len(DESIGN_OBJECTIVES))
    for label, seeds, runs in rows:
        print(f"| {label} | {seeds} | " + " | ".join(summary([r["design"][name] for r in runs], ".4g", False)
                                                    for name in DESIGN_OBJECTIVES) + " |")
    print("\n**the training cost (16 training roads, 2 s each), before and after the descent**\n")
    print("| variant | seeds | cost at the initial weights | cost after training |")
    print("|---|---:|---|---|")
    for label, first, last in costs:
        print(f"| {label} | {len(first)} | {summary(first, '.4g', False)} | {summary(last, '.4g', False)} |")
    print(f"\n({time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
