"""Frozen goldens of every vehicle's outputs, so that a refactor can show it keeps results.

    python bench/goldens.py freeze [--goldens FILE] [--only PATTERN] [--keep DIR]
    python bench/goldens.py check  [--goldens FILE] [--only PATTERN] [--keep DIR]

``freeze`` runs each case below (the commands a user runs: every controller on every road of
every vehicle through ``sim.run --ctrl all``, the benchmark tables, the frequency responses, a
small sweep of each vehicle, the validation tables) in a temporary folder and records, per output file, its sha256;
of a ``metrics.json`` and a sweep's ``results.csv`` it also keeps the numbers, so that ``check``
can say by how much a changed file moved (its largest relative difference) instead of only that
it changed. ``check`` runs the same cases and compares: byte for byte, except the fields that
name the code (a sweep's ``run_id`` and ``code_version``) and wall-clock times, which are left
out of both. It prints one line per case and exits 1 when any differs.

Pictures and videos (``.png``, ``.mp4``) are not compared: matplotlib and ffmpeg are not this
project's code, and every number a figure draws is in a compared CSV beside it. ``--keep DIR``
keeps every case's output there, to diff a changed file against a freeze made on the old commit.

Freeze and check on the same machine: the last bits of LAPACK's results depend on the machine (its
CPU, the libraries' builds), and so do the traces of every controller designed with scipy (LQR,
preview LQR) and of the bus's two-track ISO road. Measured: goldens frozen by an earlier session on
another machine of this project and checked here on the same commit differ by 2e-12 to 3e-10
relative in the half bus's traces and metrics (more in figures that are zero but for rounding: its
pitch on the in-phase rig, 1e-11 rad/s^2), and the full bus's differ likewise. On one machine the
runs repeat to the bit.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import fnmatch
import hashlib
import io
import json
import math
import os
import pathlib
import re
import sys
import tempfile

_ROOT = pathlib.Path(__file__).resolve().parent.parent
_DEFAULT_GOLDENS = _ROOT / "bench" / "goldens.json"
_SKIPPED_SUFFIXES = (".png", ".mp4", ".parquet")  # parquet: its CSV twin is compared
_SKIPPED_NAMES = (".quarter-bus-output",  # the manifest: the hashes of the files compared here
                  "sweep.json")           # a sweep's id and code version: they name the code
# Name the code or the clock, not the result (sim.run's "loop": the loop that ran the same episode).
_CODE_COLUMNS = ("run_id", "code_version", "wall_time_s", "loop")

_SMALL_SWEEP = """
duration_s: 1.0
controllers: [passive, pid, skyhook]
roads: {{{road}: {{}}}}
vehicle: {vehicle}
plants:
  - name: nominal
  - name: m2
    m2: {{values: [-0.1, 0.1]}}
"""


def cases() -> dict[str, tuple[str, list[str]]]:
    """{case name: (module, argv)}; ``{out}`` in argv is the case's output folder."""
    from sim.config import VEHICLE_NAMES, VEHICLE_ROADS

    found = {}
    for vehicle in VEHICLE_NAMES:
        for road in VEHICLE_ROADS[vehicle]:
            found[f"run/{vehicle}/{road}"] = ("sim.run", ["--vehicle", vehicle, "--road", road, "--ctrl", "all",
                                                      "--out", "{out}"])
        found[f"benchmark/{vehicle}"] = ("sim.benchmark", ["--vehicle", vehicle, "--seeds", "2", "--out", "{out}"])
        road = "bump" if vehicle == "quarter_bus" else "pothole"
        found[f"batch/{vehicle}"] = ("sim.batch", ["{sweep}", "--out", "{out}", "--workers", "1", "--quiet",
                                                  "--no-plots", "--sweep-text",
                                                  _SMALL_SWEEP.format(vehicle=vehicle, road=road)])
    found["frequency/quarter_bus"] = ("sim.frequency", ["--out", "{out}"])
    found["validate/all"] = ("sim.validate", ["--quiet"])  # its tables are what it prints
    return found


def _run_case(module: str, argv: list[str], out: pathlib.Path, root: str) -> str:
    """Runs one command's ``main`` in this process; returns what it printed on stdout, with this
    checkout's path written as ``root`` (the freeze's checkout: where a checkout lies is no result)."""
    import importlib

    out.mkdir(parents=True, exist_ok=True)
    if "--sweep-text" in argv:  # a sweep file written beside the output, not in the checkout
        at = argv.index("--sweep-text")
        sweep = out.parent / f"{out.name}.yaml"
        sweep.write_text(argv[at + 1])
        argv = argv[:at] + argv[at + 2:]
        argv = [str(sweep) if a == "{sweep}" else a for a in argv]
    argv = [str(out / "result") if a == "{out}" else a for a in argv]
    main = importlib.import_module(module if module != "sim.batch" else "sim.batch.__main__").main
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed), contextlib.redirect_stderr(io.StringIO()):
        code = main(argv)
    if code != 0:
        raise SystemExit(f"goldens: {module} {' '.join(argv)} exited {code}")
    if module == "sim.batch":  # its table is summary.md; the line after it has the wall-clock time
        return ""
    text = printed.getvalue().replace(str(out), "{out}").replace(str(_ROOT), root)
    if module == "sim.benchmark":  # its last line ends with the wall-clock time: "wrote .../benchmark.md (381 s)"
        text = re.sub(r"^(wrote .*benchmark\.md) \(\d+ s\)$", r"\1", text, flags=re.MULTILINE)
    return text


def _without_code(data):
    if isinstance(data, dict):
        return {k: _without_code(v) for k, v in data.items() if k not in _CODE_COLUMNS}
    return [_without_code(v) for v in data] if isinstance(data, list) else data


def _numbers(path: pathlib.Path):
    """The comparable numbers of a file (JSON leaves, CSV cells), without the code's columns."""
    if path.suffix == ".json":
        return _without_code(json.loads(path.read_text()))
    rows = list(csv.DictReader(io.StringIO(path.read_text())))
    return [{k: v for k, v in row.items() if k not in _CODE_COLUMNS} for row in rows]


def _comparable_bytes(path: pathlib.Path) -> bytes:
    if path.suffix == ".json" or (path.suffix == ".csv" and path.name.startswith("results")):
        return json.dumps(_numbers(path), sort_keys=True).encode()
    return path.read_bytes()


def _record(folder: pathlib.Path, printed: str) -> dict:
    files = {"stdout": {"sha256": hashlib.sha256(printed.encode()).hexdigest()}}
    for path in sorted(folder.rglob("*")):
        if not path.is_file() or path.suffix in _SKIPPED_SUFFIXES or path.name in _SKIPPED_NAMES:
            continue
        if path.suffix == ".yaml" and path.parent == folder:  # the sweep file this tool wrote
            continue
        entry = {"sha256": hashlib.sha256(_comparable_bytes(path)).hexdigest()}
        if path.name == "metrics.json" or path.name == "results.csv":
            entry["numbers"] = _numbers(path)
        files[path.relative_to(folder).as_posix()] = entry
    return files


def _largest_difference(old, new) -> float:
    """The largest relative difference between the numbers of two parsed files (inf: not alike)."""
    if isinstance(old, dict) and isinstance(new, dict):
        if old.keys() != new.keys():
            return math.inf
        return max((_largest_difference(old[k], new[k]) for k in old), default=0.0)
    if isinstance(old, list) and isinstance(new, list):
        if len(old) != len(new):
            return math.inf
        return max((_largest_difference(a, b) for a, b in zip(old, new)), default=0.0)
    try:
        a, b = float(old), float(new)
    except (TypeError, ValueError):
        return 0.0 if old == new else math.inf
    if a == b or (math.isnan(a) and math.isnan(b)):
        return 0.0
    return abs(a - b) / max(abs(a), abs(b))


def _compare(name: str, old: dict, new: dict) -> list[str]:
    problems = []
    for file in sorted(old.keys() | new.keys()):
        if file not in new or file not in old:
            problems.append(f"{name}: {file} {'missing' if file not in new else 'new'}")
        elif old[file]["sha256"] != new[file]["sha256"]:
            detail = ""
            if "numbers" in old[file]:
                detail = f" (largest relative difference {_largest_difference(old[file]['numbers'], new[file]['numbers']):.3g})"
            problems.append(f"{name}: {file} differs{detail}")
    return problems


def _read_goldens(path: pathlib.Path) -> dict | None:
    """The goldens in ``path`` ({"cases": {}} when it does not exist); None for any other file."""
    if not path.exists():
        return {"cases": {}}
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    return data if isinstance(data, dict) and isinstance(data.get("cases"), dict) else None


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("freeze", "check"))
    parser.add_argument("--goldens", type=pathlib.Path, default=_DEFAULT_GOLDENS)
    parser.add_argument("--only", default="*", help="cases whose name matches this glob (e.g. 'run/full_bus/*')")
    parser.add_argument("--keep", type=pathlib.Path, help="keep each case's output in this folder")
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.chdir(_ROOT)  # relative paths of the shipped configs resolve as in the checkout
    selected = {n: c for n, c in cases().items() if fnmatch.fnmatch(n, args.only)}
    if not selected:
        print(f"goldens: --only {args.only!r} matches no case", file=sys.stderr)
        return 2
    goldens = _read_goldens(args.goldens)
    if goldens is None:  # never overwrite (or read as goldens) a file this tool did not write
        print(f"goldens: --goldens {str(args.goldens)!r}: not a goldens file of this tool; choose another path",
              file=sys.stderr)
        return 2
    if args.action == "check" and not goldens["cases"]:
        print(f"goldens: {args.goldens} holds no goldens; run freeze first", file=sys.stderr)
        return 2
    problems = []
    with tempfile.TemporaryDirectory() as scratch:
        root = args.keep or pathlib.Path(scratch)
        for name, (module, case_argv) in selected.items():
            folder = root / name.replace("/", "-")
            recorded = _record(folder, _run_case(module, case_argv, folder, goldens.setdefault("root", str(_ROOT))))
            if args.action == "freeze":
                goldens["cases"][name] = recorded
                print(f"froze {name}: {len(recorded)} files", flush=True)
            elif name not in goldens["cases"]:
                problems.append(f"{name}: no golden")
            else:
                found = _compare(name, goldens["cases"][name], recorded)
                problems += found
                print(f"{name}: {'identical' if not found else f'{len(found)} files differ'}", flush=True)
    if args.action == "freeze":
        args.goldens.write_text(json.dumps(goldens, indent=1, sort_keys=True) + "\n")
        print(f"wrote {args.goldens}")
        return 0
    for line in problems:
        print(line)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.path.insert(0, str(_ROOT))
    sys.exit(main())
