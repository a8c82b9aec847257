"""``python -m sim.design STUDY.yaml``: Pareto fronts of linear controllers from the exact stationary statistics.

Reads a design study (``sim.design.study``; docs/design.md), searches each family with Optuna's
NSGA-II sampler in its own journal file in the output folder (a killed study resumes: the same command
runs only the missing trials), the families on ``--workers`` local processes or a dask cluster
(``--scheduler``; ``sim.design.parallel``: the same outputs either way), draws the LQ front
(``sim.design.lq``), simulates the final front points in MuJoCo (``sim.design.verify``) and writes into
``--out DIR`` (default ``runs/design/<study name>``) the fronts (CSV, Parquet), a config per front point, the figures and
summary.md. Bad input is one line and exit code 2 before any work; a study whose every design is
infeasible says so and exits 1.
"""

from __future__ import annotations

import os
import pathlib
import sys

# One BLAS thread: the matrices are 4-20 wide; a threaded solve on a busy machine costs a thousand times
# more (bench/bench_design.py). Set before numpy is first imported.
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

from sim import cli  # noqa: E402
from sim.errors import UserError  # noqa: E402

PROG = "python -m sim.design"
NO_FEASIBLE_EXIT = 1
JOURNALS = "study"  # study/<family>.journal: each family's trials (sim.design.journal); a rerun resumes from them


def journal_name(family: str) -> str:
    return f"{JOURNALS}/{family}.journal"


def _is_journal(relative: str) -> bool:
    return relative.startswith(f"{JOURNALS}/") and relative.endswith(".journal")


def build_parser() -> cli.ArgumentParser:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("study", type=pathlib.Path, help="design study file (YAML), e.g. configs/design/quarter_iso_c.yaml")
    parser.add_argument("--out", type=pathlib.Path, metavar="DIR", help="output folder (default runs/design/<name>)")
    parser.add_argument("--vehicle", metavar="V", help="the vehicle, replacing the study's (quarter_bus, half_bus, "
                        "full_bus)")
    parser.add_argument("--force", action="store_true", help="replace the output of a different study in --out")
    parser.add_argument("--no-verify", action="store_true", help="skip the MuJoCo runs of the front points")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--workers", type=int, metavar="N", help="local worker processes for the families' searches "
                        "and the MuJoCo runs (default: every core; 1: all in this process)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                        help="run them on this dask.distributed scheduler's workers instead of locally")
    return parser


def main(argv: list[str] | None = None) -> int:
    return cli.run_entry_point(PROG, build_parser(), argv, _run)


def _prepare(out: pathlib.Path, study, force: bool):
    import json

    from sim import outputs

    ours = outputs.read_manifest(out) is not None
    info = {}
    if ours and (out / "study.json").is_file():
        try:
            info = json.loads((out / "study.json").read_text())
        except ValueError:
            info = {}
    same = info.get("digest") == study.digest
    replace = ours and not same and any(out.iterdir())
    if replace and not force:
        what = "a different study (or this one edited)" if info else "another command"
        raise UserError(f"--out {str(out)!r}: holds the output of {what}; choose another --out, or add --force "
                        "to replace it")
    folder = outputs.OutputFolder.open(out, PROG, replace=replace,
                                       may_differ=_is_journal)  # appended to by Optuna's journal
    folder.write_text("study.json", json.dumps({"digest": study.digest, "source": study.source}, indent=2) + "\n")
    for family in study.families:
        if not (out / journal_name(family)).exists():
            folder.write_bytes(journal_name(family), b"")  # an empty journal is an empty storage; recorded first
    return folder


def _replace_journal(folder, relative: str, data: bytes) -> None:
    """A family's journal as a dask worker handed it back, renamed into place whole. Like the local workers'
    appends it is not recorded in the manifest (a journal may differ from what was recorded), so the
    manifest is the same whichever way the study ran."""
    temporary = folder.temporary(relative)
    temporary.write_bytes(data)
    os.replace(temporary, folder.path / relative)


def _check_options(args) -> None:
    """--workers and --scheduler, before the study is read (sim.batch's rules and messages)."""
    from sim.batch import scheduler

    if args.workers is not None and args.workers < 1:
        raise UserError(f"--workers {args.workers}: must be >= 1")
    if args.workers is not None and args.scheduler:
        raise UserError("--workers and --scheduler exclude each other: the cluster has its own workers")
    if args.scheduler is not None:
        scheduler.parse_address(args.scheduler)  # a typo is told at once


def _search(study, out, folder, workers, client, bar) -> dict:
    """{family: its ``search.family_result``}, every family's search a task (``sim.design.parallel``)."""
    from sim.design import parallel

    families = list(study.families)
    if client is None:
        tasks = [(parallel.search_here, (study, f, str((out / journal_name(f)).resolve()))) for f in families]
    else:
        tasks = [(parallel.search_remote, (study, f, (out / journal_name(f)).read_bytes())) for f in families]

    def done(index, result):
        if client is not None:  # the worker's journal, written here (the cluster shares no files with us)
            result, journal = result
            _replace_journal(folder, journal_name(families[index]), journal)
            bar.update(result["ran"])

    results = parallel.run_tasks(tasks, workers, client, on_tick=lambda: bar.update(1), on_done=done)
    return {f: (r[0] if client is not None else r) for f, r in zip(families, results)}


def _run(args) -> int:
    from sim.batch import scheduler
    from sim.design.study import load_study

    _check_options(args)
    study = load_study(args.study, args.vehicle)
    client = scheduler.connect(args.scheduler) if args.scheduler is not None else None
    try:
        return _study(args, study, client)
    finally:
        if client is not None:
            client.close()


def _study(args, study, client) -> int:
    from tqdm import tqdm

    from sim.design import files, lq, parallel, search, summary
    from sim.design.families import FAMILIES, context_for
    from sim.design.simulated import is_simulated

    out = args.out or pathlib.Path("runs") / "design" / study.name
    folder = _prepare(out, study, args.force)
    workers = args.workers or parallel.default_workers()
    total = int(study.search["trials"]) * len(study.families)
    where = f"scheduler {args.scheduler}" if client else f"{workers} local process{'es' * (workers > 1)}"
    print(f"{args.study}: {len(study.families)} families x {study.search['trials']} trials on "
          f"{'; '.join(r.label for r in (*study.roads, *study.transient_roads))} ({where}); output {out}/",
          file=sys.stderr)
    if study.nonlinear:
        print(f"{args.study}: {summary.nonlinear_line(study)}", file=sys.stderr)
    bar = tqdm(total=total, unit="design", disable=args.quiet, file=sys.stderr)
    results = _search(study, out, folder, workers, client, bar)
    bar.close()
    fronts = {f: r["front"] for f, r in results.items()}
    counts = {f: r["counts"] for f, r in results.items()}
    feasible_rows = {f: r["feasible"] for f, r in results.items()}
    context = context_for(study)
    # The LQ front, on stationary objectives alone: the quarter bus's swept lqr, the bus's swept full_lqr (a
    # reference curve there, not a bound: docs/design.md)
    lq_front = [] if study.transient_roads or study.nonlinear else lq.lq_front(context, study)
    references = []
    for family in ["passive", *[f for f in study.families if f != "passive"]]:
        values = FAMILIES[family].defaults(study.config)
        result = search.score(context, study, family, values)
        if result["stable"]:
            label = ("passive bus (Table 1" + (", simulated)" if study.nonlinear else ")")) if family == "passive" \
                else f"{family}, the config's gains" + \
                (" (simulated)" if is_simulated(study, family) else "")
            references.append({"family": family, "label": label, "parameters": values, **result})
    passive = references[0]["objectives"]
    simulated, verification = _simulate(args, study, fronts, workers, client)
    if simulated is not None:  # the NN as shipped, on the same axes (simulated)
        margins = {c.name: c.sigmas * simulated[c.objective] / c.limit - 1.0 for c in study.constraints}
        references.append({"family": "nn", "label": f"nn as shipped (simulated, {study.verify['seeds']} seeds)",
                           "parameters": {}, "stable": True, "objectives": simulated, "constraints": margins})

    written = files.write_table(folder, "fronts", files.table(
        [files.point(f, r["parameters"], r["objectives"], r["constraints"], "front") for f, rows in fronts.items()
         for r in rows]))
    written += files.write_table(folder, "lq_front", files.table(
        [files.point(lq.front_family(study.vehicle), r["parameters"], r["objectives"], r["constraints"], "lq_front")
         for r in lq_front]))
    written += files.write_table(folder, "references", files.table(
        [files.point(r["family"], r["parameters"], r["objectives"], r["constraints"], r["label"])
         for r in references]))
    if not any(fronts.values()):
        text = summary.markdown(study, counts, fronts, references, [], [], len(lq_front))
        folder.write_text("summary.md", text + "\nEvery design is infeasible: no front.\n")
        print(f"{PROG}: every design of every family is infeasible under the constraints "
              f"({', '.join(c.name for c in study.constraints)}): no front; wrote {out}/summary.md", file=sys.stderr)
        return NO_FEASIBLE_EXIT
    written += files.write_configs(folder, study, fronts)
    if not args.no_plots:
        written += files.write_figures(folder, study, fronts, lq_front, references)
    if verification is not None:
        written += files.write_table(folder, "verification", files.table(verification))
    verification = verification or []
    verdicts = summary.verdicts(feasible_rows, passive) if study.roads and not study.transient_roads else []
    text = summary.markdown(study, counts, fronts, references, verdicts, verification, len(lq_front), lq_front)
    folder.write_text("summary.md", text)
    print(text)
    print(f"wrote {out}/: {', '.join(written[:6])}{' ...' if len(written) > 6 else ''}, summary.md "
          f"({sum(len(r) for r in fronts.values())} front points)")
    return 0


def _simulate(args, study, fronts, workers, client):
    """(the NN's simulated objectives or None, the verification rows or None): every MuJoCo run of the study,
    the NN (quarter bus) and each family's verification points, as independent tasks (``sim.design.parallel``)."""
    from tqdm import tqdm

    from sim.design import exact as ex
    from sim.design import parallel, search, verify
    from sim.design.simulated import is_simulated

    if args.no_verify or study.verify["points"] <= 0 or not study.roads:  # (the exact values are the ISO roads')
        return None, None
    nn = study.vehicle == "quarter_bus"
    names = verify.objectives_checked(study)
    picks = [(f, p) for f, rows in fronts.items() if not is_simulated(study, f)  # (simulated: no exact value)
             for p in search.spread(rows, int(study.verify["points"]))]
    tasks = [(verify.simulated_reference, (study, "nn", ex.DESIGN_OBJECTIVES))] if nn else []
    tasks += [(verify.verify_point_kept, (study, family, chosen["parameters"], names)) for family, chosen in picks]
    bar = tqdm(total=len(tasks), unit="point", disable=args.quiet, file=sys.stderr, desc="MuJoCo")
    results = parallel.run_tasks(tasks, workers, client, on_done=lambda *_: bar.update(1))
    bar.close()
    rows = [row for result in results[1 if nn else 0:] for row in result]
    for family, chosen in [p for p, result in zip(picks, results[1 if nn else 0:]) if result and not result[0]["seeds"]]:
        print(f"{PROG}: {family} verification point {chosen['parameters']}: its runs failed (no simulated value, "
              "not inside; the fronts are kept)", file=sys.stderr)
    return (results[0] if nn else None), rows


if __name__ == "__main__":
    sys.exit(main())
