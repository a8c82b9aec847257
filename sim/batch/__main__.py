"""``python -m sim.batch SWEEP.yaml``: a sweep of episodes, viewer-free, on every core or a Dask cluster.

Reads a sweep file (``sim.batch.sweep``; docs/batch.md), runs its episodes in
chunks (``sim.batch.execute``) and writes into ``--out DIR`` (default
``runs/sweeps/<sweep name>``) the results table, a summary per controller and
plots (``sim.batch.results``). Finished chunks are on disk as they finish:
after Ctrl-C or a killed process the same command computes only what is
missing. Bad input is one line on stderr and exit code 2, before any work.
"""

from __future__ import annotations

import os
import pathlib
import sys
import time

# One BLAS thread: the controllers' designs solve 4-20-wide matrices (full_lqr's Riccati equation, once per
# copy on the quarter bus); a threaded solve on a busy machine costs 16 ms instead of 0.9 (as sim.design).
# Set before numpy is first imported.
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

from sim import cli  # noqa: E402
from sim.errors import UserError  # noqa: E402

PROG = "python -m sim.batch"
_BATCHED_CHUNK = 256  # buses per batched model: per-step Python overhead under a quarter of mj_step
# --backend warp: worlds per MuJoCo Warp model. Its kernel launches cost the same for 1 world or
# 1,000 (docs/warp.md), so chunks are larger; 4,096 five-second episodes hold about 2 GB.
_WARP_CHUNK = 4096
_SINGLE_CHUNK = 4     # episodes per task for controllers run one at a time (~0.25 s each)
INTERRUPTED_EXIT = 130


def build_parser() -> cli.ArgumentParser:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("sweep", type=pathlib.Path, help="sweep file (YAML), e.g. configs/sweeps/robustness.yaml")
    parser.add_argument("--out", type=pathlib.Path, metavar="DIR", help="output folder (default runs/sweeps/<name>)")
    parser.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: every core)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                        help="run on this dask.distributed scheduler's workers instead of locally")
    parser.add_argument("--chunk-size", type=int, metavar="N",
                        help=f"buses per batched model, one task each (default {_BATCHED_CHUNK}; "
                             f"{_WARP_CHUNK} with --backend warp)")
    parser.add_argument("--backend", choices=("c", "warp"), default="c",
                        help="c: MuJoCo's C library on every core (default); warp: MuJoCo Warp on its default "
                             "device, a GPU when there is one (the warp extra; docs/warp.md)")
    parser.add_argument("--force", action="store_true", help="replace the output of a different sweep in --out")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--plugin", action="append", default=[], metavar="MODULE|FILE.py",
                        help="import a module that registers your own controller, here and in every worker "
                             "(repeatable)")
    return parser


def main(argv: list[str] | None = None) -> int:
    return cli.run_entry_point(PROG, build_parser(), argv, _run)


def _run(args) -> int:
    from tqdm import tqdm

    from sim.batch import execute as batch_exec
    from sim.batch import results as batch_results
    from sim.batch import scheduler
    from sim.batch import sweep as sweep_module

    if args.workers is not None and args.workers < 1:
        raise UserError(f"--workers {args.workers}: must be >= 1")
    if args.chunk_size is None:
        args.chunk_size = _WARP_CHUNK if args.backend == "warp" else _BATCHED_CHUNK
    if args.chunk_size < 1:
        raise UserError(f"--chunk-size {args.chunk_size}: must be >= 1")
    if args.workers is not None and args.scheduler:
        raise UserError("--workers and --scheduler exclude each other: the cluster has its own workers")
    if args.scheduler is not None:
        scheduler.parse_address(args.scheduler)  # a typo is told at once, before the sweep is read
    warp = args.backend == "warp"
    if warp:
        from sim.batch import warp_cli

        warp_cli.check_options(args.workers, args.scheduler)  # the package and the options, before the sweep
    elif not args.scheduler and args.workers != 1:
        batch_exec.start_fork_server()  # the workers' imports, beside the sweep's reading below
    plugins = batch_exec.plugin_specs(args.plugin)
    batch_exec.load_plugins(plugins)  # before the sweep names its controllers
    sweep = sweep_module.load_sweep(args.sweep)
    batch_exec.check_controllers(sweep.runs)
    batch_exec.check_roads(sweep.runs)
    if warp:
        lengths = [len(chunk) for chunk in sweep_module.chunks(sweep.runs, args.chunk_size, _SINGLE_CHUNK)]
        device = warp_cli.check(sweep, lengths)
        sweep = warp_cli.as_warp(sweep)  # its own sweep id: a folder never mixes the two backends' chunks
    client = scheduler.connect(args.scheduler) if args.scheduler is not None else None
    try:
        out = args.out or pathlib.Path("runs") / "sweeps" / (args.sweep.stem + "-warp" * warp)
        folder = batch_results.prepare(out, sweep, args.force)
        done = batch_results.done_rows(folder)
        finished = set() if done is None else set(done["run_id"])
        plan = sweep_module.chunks(sweep.runs, args.chunk_size, _SINGLE_CHUNK)
        # A chunk keeps its composition on a resume, so its results are those of an uninterrupted run.
        todo = [chunk for chunk in plan if not all(run.run_id in finished for run in chunk)]
        todo = [tuple(run for run in chunk if run.run_id not in finished) for chunk in todo]
        workers = args.workers or os.cpu_count() or 1
        where = f"scheduler {args.scheduler}" if client else f"{workers} local worker{'s' * (workers > 1)}"
        where = f"MuJoCo Warp's {device} device" if warp else where
        missing = len(sweep.runs) - len(finished & {r.run_id for r in sweep.runs})
        print(f"{args.sweep}: {sweep_module.describe(sweep)}; {missing} "
              f"to run in {len(todo)} chunks on {where}; output {out}/", file=sys.stderr)
        # with --quiet too: it says what the wait is for
        for line in (warp_cli.plan_lines(todo, device) if warp else batch_exec.plan_lines(todo)):
            print(line, file=sys.stderr)
        started = time.perf_counter()
        bar = tqdm(total=sum(len(c) for c in todo), unit="run", disable=args.quiet, file=sys.stderr,
                   smoothing=0.1)

        def on_chunk(chunk, rows) -> None:
            batch_results.write_chunk(folder, sweep_module.chunk_id(chunk), rows)
            bar.update(len(chunk))

        try:
            if warp:
                warp_cli.run_chunks(todo, on_chunk)
            elif client is not None:
                batch_exec.run_dask(client, todo, on_chunk, plugins)
            else:
                batch_exec.run_local(todo, workers, on_chunk, plugins)
        except KeyboardInterrupt:
            bar.close()
            on_disk = batch_results.done_rows(folder)
            remaining = len(sweep.runs) - (0 if on_disk is None else len(on_disk))
            print(f"{PROG}: interrupted; the finished runs are in {out}/chunks, {remaining} are missing: "
                  "run the same command again to compute only those", file=sys.stderr)
            return INTERRUPTED_EXIT
        bar.close()
        elapsed = time.perf_counter() - started
    finally:
        if client is not None:
            client.close()

    table = batch_results.finish(folder, sweep)
    text = batch_results.write_summary(folder, table)
    written = [] if args.no_plots else batch_results.plots(folder, table, sweep.swept_parameters)
    failed = int((table["status"] != "ok").sum())
    ran = sum(len(c) for c in todo)
    rate = f", {ran / elapsed:.1f} runs/s" if ran and elapsed > 0 else ""
    print(text)
    print(f"{len(table)} runs ({ran} run now in {elapsed:.1f} s{rate}), {failed} failed; wrote {out}/results.parquet, "
          f"results.csv, summary.md{', plots/' if written else ''}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
