"""The output folder of a sweep: chunk files, the results table, the summary and the plots.

Layout of ``DIR``::

    .quarter-bus-output the manifest of every file written here (sim.outputs)
    sweep.json          the sweep's id, source, size and code version: another sweep never writes
                        here without --force
    chunks/ID.parquet   the rows of one finished chunk, with their run ids and a checksum of the
                        rows; written to a temporary name, then renamed, so that each file is
                        complete or absent (a damaged one is computed again)
    results.parquet     one row per run, in the sweep's order (and results.csv, the same table)
    summary.md          per road, per controller: the figures over the runs (sim.batch.summary)
    summary.csv         the same figures, one row per road, controller and metric
    plots/*.png         distributions per controller; metrics against each swept parameter
"""

from __future__ import annotations

import hashlib
import json
import pathlib
import sys

import numpy as np
import pandas as pd

from sim import outputs
from sim.batch import summary
from sim.errors import UserError

PROG = "python -m sim.batch"
# What a sweep writes into its folder; anything else there is left alone (sim.outputs).
_WRITTEN_FILES = ("sweep.json", "results.parquet", "results.csv", "summary.md", "summary.csv")
_WRITTEN_FOLDERS = ("chunks/", "plots/")
_CHUNK_KEY = b"quarter_bus_chunk"


def _written_by_a_sweep(relative: str) -> bool:
    return relative in _WRITTEN_FILES or relative.startswith(_WRITTEN_FOLDERS)


def _sweep_info(out: pathlib.Path) -> dict:
    try:
        info = json.loads((out / "sweep.json").read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return {}
    return info if isinstance(info, dict) else {}


def prepare(out: pathlib.Path, sweep, force: bool) -> outputs.OutputFolder:
    """Makes ``out`` ready for ``sweep``: new, the same sweep's (resumed), or another sweep's
    replaced with ``force``, by the rule of ``sim.outputs``: a file this project did not write
    is never removed or overwritten (one that lies where a sweep writes makes it refuse; any
    other is left alone), and ``force`` removes only the files the folder's manifest lists.

    Raises:
        UserError: ``out`` holds another sweep's output and not ``force``, or files in the way.
    """
    from sim.batch.sweep import code_version

    ours = outputs.read_manifest(out) is not None
    info = _sweep_info(out) if ours else {}
    same = bool(info) and info.get("sweep_id") == sweep.sweep_id
    replace = ours and not same and any(out.iterdir())  # another sweep's, or another command's
    if replace and not force:
        if info.get("source") == sweep.source and info.get("code_version") != code_version():
            raise UserError(f"--out {str(out)!r}: holds this sweep's results computed by other code "
                            f"(code {info.get('code_version', 'unrecorded')}, now {code_version()}); "
                            "add --force to compute them again, or choose another --out")
        what = "a different sweep" if info else "another command"
        raise UserError(f"--out {str(out)!r}: holds the output of {what}; "
                        "choose another --out, or add --force to replace it")
    folder = outputs.OutputFolder.open(out, PROG, replace=replace,
                                       may_differ=lambda relative: relative.startswith("chunks/"),
                                       # another's files stay, but only in a sweep's own folder
                                       may_keep=lambda relative: ours and not _written_by_a_sweep(relative))
    folder.write_text("sweep.json", json.dumps({"sweep_id": sweep.sweep_id, "source": sweep.source,
                                                "runs": len(sweep.runs), "code_version": code_version()},
                                               indent=2) + "\n")
    return folder


def _rows_digest(table: pd.DataFrame) -> str:
    """sha256 of a chunk's rows, as they read back: each column's name, dtype and values, numbers
    by their bytes (every float to its last bit, NaN's too), other values by their repr.
    (Printing the table as CSV with 17 digits gave the same guarantee at 40 times the cost: half
    the main process's time in a sweep of 10,000 runs.)"""
    digest = hashlib.sha256()
    for name in table.columns:
        column = table[name]
        digest.update(f"\0{name}\0{column.dtype}\0".encode())
        if column.dtype.kind in "biuf":
            digest.update(np.ascontiguousarray(column.to_numpy()).tobytes())
        else:
            digest.update("\x1f".join(map(repr, column.tolist())).encode())
    return digest.hexdigest()


def write_chunk(folder: outputs.OutputFolder, chunk_id: str, rows: list[dict]) -> None:
    """Writes one chunk's rows with their run ids and the checksum of the rows (complete under
    its name, or not at all)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(pd.DataFrame(rows), preserve_index=False)
    stamp = {"chunk_id": chunk_id, "run_ids": [row["run_id"] for row in rows],
             "rows_sha256": _rows_digest(table.to_pandas())}
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), _CHUNK_KEY: json.dumps(stamp)})
    relative = f"chunks/{chunk_id}.parquet"
    temporary = folder.temporary(relative)
    pq.write_table(table, temporary)
    folder.commit(temporary, relative)


def _read_chunk(path: pathlib.Path) -> pd.DataFrame:
    """The rows of a chunk file, checked against its run ids and its checksum.

    Raises:
        ValueError: why the file cannot be used (unreadable, truncated, or not what it says).
    """
    import pyarrow.parquet as pq
    from sim.batch.sweep import short_digest

    try:
        table = pq.read_table(path)
        stamp = json.loads((table.schema.metadata or {})[_CHUNK_KEY])
        rows = table.to_pandas()
    except KeyError:
        raise ValueError("it holds no checksum") from None
    except Exception as error:  # noqa: BLE001 - pyarrow raises many kinds for a damaged file
        raise ValueError(f"it cannot be read ({type(error).__name__}: {str(error).splitlines()[0][:120]})") from None
    if stamp.get("chunk_id") != path.stem or short_digest(stamp.get("run_ids")) != path.stem:
        raise ValueError("its run ids are not those of its name")
    if "run_id" not in rows or list(rows["run_id"]) != stamp["run_ids"]:
        raise ValueError("its rows are not those of its run ids")
    if _rows_digest(rows) != stamp.get("rows_sha256"):
        raise ValueError("its rows do not match their checksum")
    return rows


def done_rows(folder: outputs.OutputFolder, report=None) -> pd.DataFrame | None:
    """Every row on disk (one per run id), or None when nothing is. A chunk file that cannot be
    read or does not match its run ids and checksum is removed, so that its runs are computed
    again, and ``report`` (default: a line on stderr) says so."""
    report = report or (lambda line: print(line, file=sys.stderr))
    tables = []
    for path in sorted((folder.path / "chunks").glob("[!.]*.parquet")):
        try:
            tables.append(_read_chunk(path))
        except ValueError as reason:
            report(f"{PROG}: chunk {path.name}: {reason}; its runs are computed again")
            folder.remove(f"chunks/{path.name}")
    if not tables:
        return None
    return pd.concat(tables, ignore_index=True).drop_duplicates("run_id")


def finish(folder: outputs.OutputFolder, sweep) -> pd.DataFrame:
    """Writes results.parquet and results.csv from the chunks; returns the table."""
    table = done_rows(folder)
    table = table[table["run_id"].isin({run.run_id for run in sweep.runs})]
    table = table.sort_values("index", kind="stable").reset_index(drop=True)
    table = table[_column_order(table.columns)]
    temporary = folder.temporary("results.parquet")
    table.to_parquet(temporary, index=False)
    folder.commit(temporary, "results.parquet")
    folder.write_text("results.csv", table.to_csv(index=False, float_format="%.17g"))
    return table


def _column_order(columns) -> list[str]:
    """What was run, then what came of it, whatever order the chunks were read in."""
    from sim.analysis.metrics import METRICS
    from sim.batch.plants import PLANT_PARAMETERS

    first = ["run_id", "index", "controller", "road", "seed", "duration_s", "force_limit_n", "plant_group", "draw"]
    roads = sorted(c for c in columns if c.startswith("road."))
    if "vehicle" in columns:  # a bus sweep: its rows come in their own order (sim.batch.rows.result_row)
        last = ["status", "message", "wall_time_s", "code_version"]
        middle = [c for c in columns if c not in (*first, *roads, *last)]
        return [c for c in [*first, *roads] if c in columns] + middle + last
    last = [*PLANT_PARAMETERS, *METRICS, "status", "message", "wall_time_s", "code_version"]
    known = [c for c in [*first, *roads, *last] if c in columns]
    return known + [c for c in columns if c not in known]


def write_summary(folder: outputs.OutputFolder, table: pd.DataFrame) -> str:
    text, long_table = summary.summary(table)
    folder.write_text("summary.md", text)
    folder.write_text("summary.csv", long_table.to_csv(index=False, float_format="%.17g"))
    return text


def plots(folder: outputs.OutputFolder, table: pd.DataFrame, swept: tuple[str, ...]) -> list[pathlib.Path]:
    """The plots of ``sim.batch.summary.plots`` under ``plots/``. Returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []

    def save(figure, name: str) -> None:
        temporary = folder.temporary(f"plots/{name}")
        figure.savefig(temporary, dpi=90, format="png")
        written.append(folder.commit(temporary, f"plots/{name}"))
        plt.close(figure)

    summary.plots(save, table, swept)
    return written
