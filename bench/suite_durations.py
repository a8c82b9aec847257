"""Where the test suite's time goes, from a ``python -m pytest --durations=0`` log (issue 21).

    python -m pytest -q -n 2 -p no:cacheprovider --durations=0 > suite.log 2>&1
    python -m pytest -q -p no:cacheprovider --collect-only -m "not slow" > fast.log
    python bench/suite_durations.py suite.log --fast-ids fast.log --top 40

prints the longest test phases (call, setup, teardown), the total per test file, and, given the fast tier's
collected ids (``--fast-ids``), the split between the fast tier and the slow one. The figures are pytest's wall
times of each phase on its worker: on a loaded machine they grow with the load, so compare logs of the same
machine and load, and quote the suite's CPU time (user + sys of the pytest command) beside them.
"""

from __future__ import annotations

import collections
import pathlib
import re
import sys

from sim.cli import ArgumentParser

_ROW = re.compile(r"^(\d+(?:\.\d+)?)s (call|setup|teardown)\s+(\S.*?)\s*$", re.M)


def phases(text: str) -> list[tuple[float, str, str]]:
    """(seconds, phase, test id) of every row of pytest's durations table in ``text``."""
    return [(float(seconds), phase, test) for seconds, phase, test in _ROW.findall(text)]


def per_file(rows) -> collections.Counter:
    """{test file: its phases' seconds summed}."""
    totals = collections.Counter()
    for seconds, _, test in rows:
        totals[test.split("::")[0]] += seconds
    return totals


def report(rows, top: int, fast: set[str] | None) -> list[str]:
    lines = [f"{len(rows)} phases, {sum(r[0] for r in rows):.1f} s summed over the workers"]
    if fast is not None:
        in_fast = sum(seconds for seconds, _, test in rows if test in fast)
        lines.append(f"fast tier (-m 'not slow', {len(fast)} ids): {in_fast:.1f} s; slow tier: "
                     f"{sum(r[0] for r in rows) - in_fast:.1f} s")
    lines.append(f"longest {top} phases:")
    lines += [f"{seconds:8.2f} {phase:8s} {test}" for seconds, phase, test in sorted(rows, reverse=True)[:top]]
    lines.append(f"longest {top} files:")
    lines += [f"{seconds:8.2f} {name}" for name, seconds in per_file(rows).most_common(top)]
    return lines


def _read(parser, path: str, what: str) -> str:
    try:
        return pathlib.Path(path).read_text(errors="replace")
    except OSError as error:
        parser.error(f"{what} {path!r}: cannot be read ({error.strerror}); give a file pytest's output was written to")


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="python bench/suite_durations.py", description=__doc__.splitlines()[0])
    parser.add_argument("log", help="pytest's output with --durations=0")
    parser.add_argument("--fast-ids", help="pytest --collect-only -q -m 'not slow' output: split the tiers")
    parser.add_argument("--top", type=int, default=40, help="rows of each table (default 40)")
    args = parser.parse_args(argv)
    if args.top < 1:
        parser.error(f"--top {args.top}: must be >= 1")
    rows = phases(_read(parser, args.log, "log"))
    if not rows:
        parser.error(f"log {args.log!r}: no durations rows (run pytest with --durations=0)")
    fast = None
    if args.fast_ids:
        fast = {line.strip() for line in _read(parser, args.fast_ids, "--fast-ids").splitlines() if "::" in line}
    print("\n".join(report(rows, args.top, fast)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
