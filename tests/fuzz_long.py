"""The fuzzing harness run long (not collected by pytest): every property of
tests/test_fuzz_entry_points.py with ``QB_FUZZ_EXAMPLES`` times its CI examples (default 20),
recording every violation of the contract instead of stopping at the first; prints the cases
tried and the failures found, per property and in all, and exits 1 if there was any.

    python tests/fuzz_long.py [SCALE] [-k SUBSTRING]
"""

from __future__ import annotations

import collections
import os
import pathlib
import re
import sys
import tempfile
import time


def main(argv: list[str]) -> int:
    scale = next((a for a in argv if re.fullmatch(r"[0-9.]+", a)), os.environ.get("QB_FUZZ_EXAMPLES", "20"))
    only = argv[argv.index("-k") + 1] if "-k" in argv else ""
    os.environ["QB_FUZZ_EXAMPLES"] = scale
    os.environ.setdefault("MUJOCO_GL", "egl")
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))
    from tests import fuzz_support as fz
    from tests import test_fuzz_entry_points as properties

    fz.RECORD_ALL = True
    total_started, rows = time.perf_counter(), []
    for name in sorted(n for n in dir(properties) if n.startswith("test_") and only in n):
        with tempfile.TemporaryDirectory(prefix="qb-fuzz-long-") as folder:
            previous = os.getcwd()
            os.chdir(folder)
            tried, found, started = fz.CASES["tried"], len(fz.RECORDED), time.perf_counter()
            try:
                getattr(properties, name)(pathlib.Path(folder))
            except Exception as error:  # noqa: BLE001 - the harness itself failing is a failure too
                fz.RECORDED.append(f"{name}: the property raised {type(error).__name__}: {error}"[:400])
            finally:
                os.chdir(previous)
        rows.append((name, fz.CASES["tried"] - tried, len(fz.RECORDED) - found, time.perf_counter() - started))
        print(f"{name}: {rows[-1][1]} cases, {rows[-1][2]} failures, {rows[-1][3]:.0f} s", flush=True)
    distinct = collections.Counter(re.sub(r"/tmp/\S+", "<path>", message).split(": ", 1)[-1][:160]
                                   for message in fz.RECORDED)
    print(f"\nfuzz_long (scale {scale}): {sum(r[1] for r in rows)} cases tried, {len(fz.RECORDED)} failures found "
          f"({len(distinct)} distinct), {time.perf_counter() - total_started:.0f} s")
    for message in fz.RECORDED[:20]:
        print(f"  {message[:300]}")
    return 1 if fz.RECORDED else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
