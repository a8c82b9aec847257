"""``python -m sim.design STUDY.yaml``: Pareto fronts of linear controllers from the exact stationary statistics.

Reads a design study (``sim.design.study``; docs/design.md), searches each family with Optuna's
NSGA-II sampler in Optuna's journal file in the output folder (a killed study resumes: the same command
runs only the missing trials), draws the LQ front (``sim.design.lq``), simulates the final front
points in MuJoCo (``sim.design.verify``) and writes into ``--out DIR`` (default
``runs/design/<study name>``) the fronts (CSV, Parquet), a config per front point, the figures and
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
JOURNAL = "study.journal"  # the trials (sim.design.journal): a rerun resumes from them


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
                                       may_differ=lambda r: r == JOURNAL)  # appended to by Optuna's journal
    folder.write_text("study.json", json.dumps({"digest": study.digest, "source": study.source}, indent=2) + "\n")
    if not (out / JOURNAL).exists():
        folder.write_bytes(JOURNAL, b"")  # an empty journal is an empty storage; recorded, then Optuna's
    return folder


def _run(args) -> int:
    from tqdm import tqdm

    from sim.design import exact as ex
    from sim.design import files, lq, search, summary, verify
    from sim.design.families import FAMILIES, context_for
    from sim.design.study import load_study

    study = load_study(args.study, args.vehicle)
    out = args.out or pathlib.Path("runs") / "design" / study.name
    folder = _prepare(out, study, args.force)
    storage = search.open_storage((out / JOURNAL).resolve())
    total = int(study.search["trials"]) * len(study.families)
    print(f"{args.study}: {len(study.families)} families x {study.search['trials']} trials on "
          f"{'; '.join(r.label for r in study.roads)}; output {out}/", file=sys.stderr)
    bar = tqdm(total=total, unit="design", disable=args.quiet, file=sys.stderr)
    fronts, counts, feasible_rows = {}, {}, {}
    for family in study.families:
        trials = search.run_family(study, family, storage, progress=lambda *_: bar.update(1))
        chosen = search.front(trials, study.objectives)
        fronts[family] = [{"parameters": t.user_attrs["parameters"], "objectives": t.user_attrs["objectives"],
                           "constraints": t.user_attrs["constraints"]} for t in chosen]
        good = [t for t in trials if search.feasible(t)]
        feasible_rows[family] = [t.user_attrs["objectives"] for t in good]
        counts[family] = {"trials": len(trials), "stable": sum(bool(t.user_attrs["stable"]) for t in trials),
                          "feasible": len(good)}
    bar.close()
    context = context_for(study)
    bus = study.vehicle != "quarter_bus"
    lq_front = [] if bus else lq.lq_front(context, study)  # the LQ limit: the quarter bus's (docs/design.md)
    references = []
    for family in ["passive", *[f for f in study.families if f != "passive"]]:
        values = FAMILIES[family].defaults(study.config)
        result = search.score(context, study, family, values)
        if result["stable"]:
            label = "passive bus (Table 1)" if family == "passive" else f"{family}, the config's gains"
            references.append({"family": family, "label": label, "parameters": values, **result})
    passive = references[0]["objectives"]
    if not args.no_verify and study.verify["points"] > 0 and not bus:  # the NN as shipped, on the same axes (simulated)
        simulated = verify.simulated_reference(study, "nn", tuple(ex.OBJECTIVES))
        margins = {c.name: c.sigmas * simulated[c.objective] / c.limit - 1.0 for c in study.constraints}
        references.append({"family": "nn", "label": f"nn as shipped (simulated, {study.verify['seeds']} seeds)",
                           "parameters": {}, "stable": True, "objectives": simulated, "constraints": margins})

    written = files.write_table(folder, "fronts", files.table(
        [files.point(f, r["parameters"], r["objectives"], r["constraints"], "front") for f, rows in fronts.items()
         for r in rows]))
    written += files.write_table(folder, "lq_front", files.table(
        [files.point("lqr", r["parameters"], r["objectives"], r["constraints"], "lq_front") for r in lq_front]))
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
    verification = []
    if not args.no_verify and study.verify["points"] > 0:
        names = verify.objectives_checked(study)
        picks = [(f, p) for f, rows in fronts.items() for p in search.spread(rows, int(study.verify["points"]))]
        for family, chosen in tqdm(picks, unit="point", disable=args.quiet, file=sys.stderr, desc="MuJoCo"):
            verification += verify.verify_point(study, family, chosen["parameters"], names)
        written += files.write_table(folder, "verification", files.table(verification))
    text = summary.markdown(study, counts, fronts, references, summary.verdicts(feasible_rows, passive),
                            verification, len(lq_front))
    folder.write_text("summary.md", text)
    print(text)
    print(f"wrote {out}/: {', '.join(written[:6])}{' ...' if len(written) > 6 else ''}, summary.md "
          f"({sum(len(r) for r in fronts.values())} front points)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
