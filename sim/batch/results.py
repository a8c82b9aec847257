"""The output folder of a sweep: chunk files, the results table, the summary and the plots.

Layout of ``DIR``::

    sweep.json          the sweep's id, source and size: another sweep never writes here without --force
    chunks/ID.parquet   the rows of one finished chunk; written to a temporary name, then renamed,
                        so that each file is complete or absent
    results.parquet     one row per run, in the sweep's order (and results.csv, the same table)
    summary.md          per road, per controller: runs, failures, mean [5th, 95th percentile]
    plots/*.png         distributions per controller; metrics against each swept parameter
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil

import numpy as np
import pandas as pd

from sim.errors import UserError

# The metrics of the summary table and its plots, with short titles.
SUMMARY_METRICS = {
    "overshoot_pct": "overshoot %",
    "settling_time_s": "settling s",
    "rms_body_acc_m_s2": "RMS acc m/s2",
    "peak_body_acc_m_s2": "peak acc m/s2",
    "peak_dynamic_tyre_force_n": "peak tyre N",
    "peak_force_n": "peak abs(F) N",
    "actuator_energy_j": "energy J",
}
_PLOT_METRICS = ("overshoot_pct", "settling_time_s", "rms_body_acc_m_s2", "peak_force_n")


def prepare(out: pathlib.Path, sweep, force: bool) -> None:
    """Makes ``out`` ready for ``sweep``: new, the same sweep's (resumed), or cleared with ``force``.

    Raises:
        UserError: ``out`` holds another sweep's output (or anything else) and not ``force``.
    """
    marker = out / "sweep.json"
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {str(out)!r}: exists and is not a folder")
    if out.exists() and any(out.iterdir()):
        same = False
        if marker.is_file():
            try:
                same = json.loads(marker.read_text()).get("sweep_id") == sweep.sweep_id
            except (OSError, ValueError):
                same = False
        if not same and not force:
            raise UserError(f"--out {str(out)!r}: holds the output of a different sweep (or other files); "
                            "choose another --out, or add --force to replace it")
        if not same:
            for name in ("chunks", "plots"):
                shutil.rmtree(out / name, ignore_errors=True)
            for name in ("sweep.json", "results.parquet", "results.csv", "summary.md", "summary.csv"):
                (out / name).unlink(missing_ok=True)
    (out / "chunks").mkdir(parents=True, exist_ok=True)
    for stale in (out / "chunks").glob(".tmp-*"):  # left by a killed run: never complete
        stale.unlink(missing_ok=True)
    _write_atomic(marker, json.dumps({"sweep_id": sweep.sweep_id, "source": sweep.source,
                                      "runs": len(sweep.runs)}, indent=2) + "\n")


def _write_atomic(path: pathlib.Path, text: str) -> None:
    temporary = path.with_name(f".tmp-{path.name}-{os.getpid()}")
    temporary.write_text(text)
    os.replace(temporary, path)


def write_chunk(out: pathlib.Path, chunk_id: str, rows: list[dict]) -> None:
    """Writes one chunk's rows: complete under its name, or not at all."""
    final = out / "chunks" / f"{chunk_id}.parquet"
    temporary = final.with_name(f".tmp-{chunk_id}-{os.getpid()}.parquet")
    pd.DataFrame(rows).to_parquet(temporary, index=False)
    os.replace(temporary, final)


def done_rows(out: pathlib.Path) -> pd.DataFrame | None:
    """Every row on disk (one per run id), or None when nothing is."""
    files = sorted((out / "chunks").glob("[!.]*.parquet"))
    if not files:
        return None
    table = pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)
    return table.drop_duplicates("run_id")


def finish(out: pathlib.Path, sweep) -> pd.DataFrame:
    """Writes results.parquet and results.csv from the chunks; returns the table."""
    table = done_rows(out)
    table = table[table["run_id"].isin({run.run_id for run in sweep.runs})]
    table = table.sort_values("index", kind="stable").reset_index(drop=True)
    table = table[_column_order(table.columns)]
    temporary = out / f".tmp-results-{os.getpid()}.parquet"
    table.to_parquet(temporary, index=False)
    os.replace(temporary, out / "results.parquet")
    _write_atomic(out / "results.csv", table.to_csv(index=False, float_format="%.17g"))
    return table


def _column_order(columns) -> list[str]:
    """What was run, then what came of it, whatever order the chunks were read in."""
    from sim.analysis.metrics import METRICS
    from sim.batch.sweep import PLANT_PARAMETERS

    first = ["run_id", "index", "controller", "road", "seed", "duration_s", "force_limit_n", "plant_group", "draw"]
    roads = sorted(c for c in columns if c.startswith("road."))
    last = [*PLANT_PARAMETERS, *METRICS, "status", "message", "wall_time_s"]
    known = [c for c in [*first, *roads, *last] if c in columns]
    return known + [c for c in columns if c not in known]


def _cell(values: pd.Series, name: str) -> str:
    values = values.dropna()
    if values.empty:
        return "-"
    mean, low, high = values.mean(), np.percentile(values, 5), np.percentile(values, 95)
    return f"{_number(mean)} [{_number(low)}, {_number(high)}]"


def _number(value: float) -> str:
    return f"{value:,.0f}" if abs(value) >= 1000 else f"{value:.3g}"


def summary(table: pd.DataFrame) -> tuple[str, pd.DataFrame]:
    """Markdown (one table per road) and a long table of mean, p5, p95 of every metric per controller.

    Each cell is mean [5th, 95th percentile] over the runs that finished; settling is over the
    runs that settled within the episode, and ``unsettled`` counts the others.
    """
    from sim.analysis.metrics import METRICS

    lines, records = [], []
    order = list(dict.fromkeys(table["controller"]))
    for road, of_road in table.groupby("road", sort=False):
        lines += [f"### {road} ({len(of_road)} runs)", "",
                  "| controller | runs | failed | unsettled | " + " | ".join(SUMMARY_METRICS.values()) + " |",
                  "|---|---:|---:|---:|" + "---:|" * len(SUMMARY_METRICS)]
        for controller in order:
            rows = of_road[of_road["controller"] == controller]
            if rows.empty:
                continue
            ok = rows[rows["status"] == "ok"]
            unsettled = int(ok["settling_time_s"].isna().sum())
            cells = [_cell(ok[name], name) for name in SUMMARY_METRICS]
            lines.append(f"| {controller} | {len(rows)} | {len(rows) - len(ok)} | {unsettled} | "
                         + " | ".join(cells) + " |")
            for name in METRICS:
                values = ok[name].dropna()
                records.append({"road": road, "controller": controller, "metric": name, "runs": len(rows),
                                "failed": len(rows) - len(ok), "values": len(values),
                                "mean": values.mean() if len(values) else np.nan,
                                "p5": np.percentile(values, 5) if len(values) else np.nan,
                                "p95": np.percentile(values, 95) if len(values) else np.nan})
        lines.append("")
    return "\n".join(lines).rstrip() + "\n", pd.DataFrame(records)


def write_summary(out: pathlib.Path, table: pd.DataFrame) -> str:
    text, long_table = summary(table)
    _write_atomic(out / "summary.md", text)
    _write_atomic(out / "summary.csv", long_table.to_csv(index=False, float_format="%.17g"))
    return text


def plots(out: pathlib.Path, table: pd.DataFrame, swept: tuple[str, ...]) -> list[pathlib.Path]:
    """Box plots of the key metrics per controller (one figure per road), and each key metric
    against each swept plant parameter. Returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = out / "plots"
    folder.mkdir(exist_ok=True)
    written = []
    ok = table[table["status"] == "ok"]
    controllers = list(dict.fromkeys(table["controller"]))
    roads = list(dict.fromkeys(table["road"]))
    for road in roads:
        rows = ok[ok["road"] == road]
        figure, axes = plt.subplots(1, len(_PLOT_METRICS), figsize=(4 * len(_PLOT_METRICS), 4))
        for axis, name in zip(axes, _PLOT_METRICS):
            data = [rows.loc[rows["controller"] == c, name].dropna().to_numpy() for c in controllers]
            axis.boxplot(data, whis=(5, 95), showfliers=True, flierprops={"markersize": 2})
            axis.set_xticks(range(1, len(controllers) + 1), controllers, rotation=30)
            axis.set_title(SUMMARY_METRICS[name] + (" (settled runs)" if name == "settling_time_s" else ""))
            axis.grid(alpha=0.3)
        figure.suptitle(f"{road} road: {len(table[table['road'] == road])} runs; boxes 25-75 %, whiskers 5-95 %")
        figure.tight_layout()
        path = folder / f"distribution-{road}.png"
        figure.savefig(path, dpi=90)
        plt.close(figure)
        written.append(path)
    for parameter in swept:
        figure, axes = plt.subplots(2, len(roads), figsize=(5.5 * len(roads), 7), squeeze=False)
        for column, road in enumerate(roads):
            rows = ok[ok["road"] == road]
            for row_index, name in enumerate(("overshoot_pct", "settling_time_s")):
                axis = axes[row_index][column]
                for controller in controllers:
                    mine = rows[rows["controller"] == controller]
                    axis.scatter(mine[parameter], mine[name], s=6, label=controller)
                axis.set_xlabel(parameter)
                axis.set_ylabel(SUMMARY_METRICS[name])
                axis.set_title(f"{road} road")
                axis.grid(alpha=0.3)
        axes[0][0].legend(fontsize=8, markerscale=2)
        figure.tight_layout()
        path = folder / f"metrics-vs-{parameter}.png"
        figure.savefig(path, dpi=90)
        plt.close(figure)
        written.append(path)
    return written
