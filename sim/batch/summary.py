"""The summary of a sweep (``summary.md``, ``summary.csv``) and its plots, for every vehicle.

A sweep of the quarter bus: per road and controller, mean [5th, 95th percentile] of each
metric over the runs that finished; runs repeated over seeds: mean +/- 95 % confidence interval.

A sweep of the half or full bus (its rows have a ``vehicle``): each controller over the plants,
and against its own nominal bus.

Robustness is measured against the controller's own run on the nominal bus
(the sweep's base config; the row's ``nominal_plant``) on the same road and seed:
for each plant p and metric m (all of them "less is better"), the ratio
r_p = m_p / m_nominal. Per road and controller the summary gives

- ``mean [p5, p95]`` of m over every plant (the nominal one included);
- the nominal value, the spread (the standard deviation of r_p over the
  plants, in % of the nominal value) and the worst case: max_p r_p - 1, in %,
  with the plant that gave it.

A ratio is not formed where the nominal value is 0 or negligible (below 1e-9 of
the metric's largest value on that road: the roll of a symmetric bus on a
symmetric road, the force of the passive bus); the cell then says ``-``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from sim.analysis.report import TITLES

# The metrics of the summary table and its plots, with the report's short titles (abs(F): a "|" splits a cell).
SUMMARY_METRICS = {name: TITLES[name].replace("|F|", "abs(F)") for name in (
    "overshoot_pct", "settling_time_s", "rms_body_acc_m_s2", "peak_body_acc_m_s2", "peak_dynamic_tyre_force_n",
    "peak_force_n", "actuator_energy_j", "wk_rms_body_acc_m_s2", "rms_suspension_travel_m", "rms_tyre_load_ratio")}
# Repeated runs (the same controller, road and plant, the seeds differ): mean +/- 95 % interval.
REPEAT_METRICS = ("wk_rms_body_acc_m_s2", "rms_body_acc_m_s2", "rms_suspension_travel_m", "rms_tyre_load_ratio",
                  "rms_force_n")
_PLOT_METRICS = ("overshoot_pct", "settling_time_s", "rms_body_acc_m_s2", "peak_force_n")

# The figures of the summary: name -> title. Each is a metric of the bus episode or a whole-bus
# figure of sim.batch.rows.BUS_SUMMARY.
VERDICT_METRICS = {
    "rms_heave_acc_m_s2": "RMS heave acc m/s2",
    "max_seat_wk_rms_m_s2": "worst seat Wk RMS m/s2",
    "rms_pitch_acc_rad_s2": "RMS pitch acc rad/s2",
    "rms_roll_rad": "RMS roll rad",
    "rms_roll_acc_rad_s2": "RMS roll acc rad/s2",
    "max_rms_suspension_travel_m": "max RMS travel m",
    "max_rms_tyre_load_ratio": "max RMS Ft/static",
    "max_rms_force_n": "max RMS F N",
    "total_mean_actuator_power_w": "total mean power W",
}
# The figures whose change from the nominal bus the robustness table gives.
ROBUSTNESS_METRICS = ("rms_heave_acc_m_s2", "max_seat_wk_rms_m_s2", "rms_pitch_acc_rad_s2", "rms_roll_rad",
                      "max_rms_suspension_travel_m", "max_rms_tyre_load_ratio")
_NEGLIGIBLE = 1e-9
_COLOURS = {"decoupled": "tab:blue", "coupled": "tab:orange", "passive": "lightgrey"}


def _cell(values: pd.Series, name: str) -> str:
    values = values.dropna()
    if values.empty:
        return "-"
    mean, low, high = values.mean(), np.percentile(values, 5), np.percentile(values, 95)
    return f"{_number(mean)} [{_number(low)}, {_number(high)}]"


def _number(value: float) -> str:
    return f"{value:,.0f}" if abs(value) >= 1000 else f"{value:.3g}"


def summary(table: pd.DataFrame) -> tuple[str, pd.DataFrame]:
    """Markdown and a long table of the figures per road, controller and metric (module text)."""
    return _bus_summary(table) if "vehicle" in table else _quarter_bus_summary(table)


def _quarter_bus_summary(table: pd.DataFrame) -> tuple[str, pd.DataFrame]:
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
    lines += _repeated_runs(table)
    return "\n".join(lines).rstrip() + "\n", pd.DataFrame(records)


def _interval(values: pd.Series) -> float:
    """Half-width of the 95 % confidence interval of the mean (Student's t); NaN for one value."""
    from scipy import stats

    if len(values) < 2:
        return float("nan")
    return float(stats.t.ppf(0.975, len(values) - 1) * values.std(ddof=1) / np.sqrt(len(values)))


def _repeated_runs(table: pd.DataFrame) -> list[str]:
    """Runs that differ only in their seed: each group's mean +/- 95 % interval of ``REPEAT_METRICS``."""
    from sim.batch.plants import PLANT_PARAMETERS

    if "seed" not in table or table["seed"].nunique() < 2:
        return []
    ok = table[table["status"] == "ok"]
    varied = [name for name in (*(c for c in ok if str(c).startswith("road.")), *PLANT_PARAMETERS, "force_limit_n",
                                "duration_s") if name in ok and ok[name].nunique(dropna=False) > 1]
    keys = ["road", "controller", *varied]
    metrics = [name for name in REPEAT_METRICS if name in ok]
    lines = ["### repeated runs: mean ± 95 % confidence interval over the seeds (Student's t)", "",
             "| " + " | ".join([*keys, "seeds"]) + " | " + " | ".join(SUMMARY_METRICS.get(m, TITLES[m]) for m in metrics) + " |",
             "|" + "---|" * len(keys) + "---:|" + "---:|" * len(metrics)]
    for group, rows in ok.groupby(keys, sort=False):
        if rows["seed"].nunique() < 2:
            continue
        group = group if isinstance(group, tuple) else (group,)
        cells = []
        for name in metrics:
            values = rows[name].dropna()
            cells.append("-" if values.empty else f"{_number(values.mean())} ± {_number(_interval(values))}")
        lines.append("| " + " | ".join([*(str(v) for v in group), str(rows['seed'].nunique())]) + " | "
                     + " | ".join(cells) + " |")
    return [*lines, ""]


def _finite_number(value: float) -> str:
    """``_number``, and ``-`` for a value that is not finite (no nominal run, no ratio)."""
    return _number(value) if np.isfinite(value) else "-"


def _case_columns(table: pd.DataFrame) -> list[str]:
    """What a plant's run is matched on with its nominal run: the road, its values and the seed."""
    return ["road", "seed", *sorted(c for c in table.columns if str(c).startswith("road."))]


def ratios(table: pd.DataFrame, metrics) -> pd.DataFrame:
    """r = m / m_nominal of every finished run (module text); NaN where no nominal run or value."""
    ok = table[table["status"] == "ok"]
    keys = [*_case_columns(ok), "controller"]
    # A parameter a road does not have (or one left null) reads None or NaN depending on which runs
    # shared its chunk file: both are "no value" here, or a plant would miss its nominal run.
    keyed = pd.Series([repr(tuple(None if pd.isna(v) else v for v in row)) for row in ok[keys].itertuples(index=False)],
                      index=ok.index, dtype=object)
    nominal = ok[ok["nominal_plant"].astype(bool)]
    nominal_key = keyed[nominal.index]
    out = pd.DataFrame(index=ok.index)
    for name in metrics:
        if name not in ok:
            continue
        reference = pd.Series(nominal[name].to_numpy(), index=nominal_key.to_numpy())
        reference = reference[~reference.index.duplicated()]
        base = keyed.map(reference).astype(float)
        scale = ok.groupby("road")[name].transform(lambda v: np.nanmax(np.abs(v)) if len(v) else np.nan)
        base = base.where(np.abs(base) > _NEGLIGIBLE * scale)
        out[name] = ok[name] / base
    return out


def _plant_name(row, sizes) -> str:
    """The plant group, and the draw where the group has several plants (``#0`` the first)."""
    group = row["plant_group"]
    return f"{group} #{int(row['draw'])}" if sizes.get(group, 1) > 1 else str(group)


def records(table: pd.DataFrame) -> pd.DataFrame:
    """Per road, controller and figure: runs, failed, nominal, mean, p5, p95, std, worst, its plant, and
    the spread and worst change from the nominal bus in %."""
    metrics = [m for m in VERDICT_METRICS if m in table]
    ratio = ratios(table, metrics)
    sizes = table.drop_duplicates(["plant_group", "draw"]).groupby("plant_group").size().to_dict()
    out = []
    for (road, controller), rows in table.groupby(["road", "controller"], sort=False):
        ok = rows[rows["status"] == "ok"]
        nominal = ok[ok["nominal_plant"].astype(bool)]
        for name in metrics:
            values = ok[name].dropna()
            r = ratio.loc[ok.index, name].dropna() if name in ratio else pd.Series(dtype=float)
            worst_at = values.idxmax() if len(values) else None
            out.append({
                "road": road, "controller": controller, "scheme": rows["scheme"].iloc[0], "metric": name,
                "runs": len(rows), "failed": len(rows) - len(ok),
                "nominal": nominal[name].mean() if len(nominal) else np.nan,
                "mean": values.mean() if len(values) else np.nan,
                "p5": np.percentile(values, 5) if len(values) else np.nan,
                "p95": np.percentile(values, 95) if len(values) else np.nan,
                "std": values.std(ddof=0) if len(values) else np.nan,
                "worst": values.max() if len(values) else np.nan,
                "worst_plant": _plant_name(ok.loc[worst_at], sizes) if worst_at is not None else "",
                "spread_pct": 100 * r.std(ddof=0) if len(r) else np.nan,
                "worst_change_pct": 100 * (r.max() - 1) if len(r) else np.nan,
                "worst_change_plant": _plant_name(ok.loc[r.idxmax()], sizes) if len(r) else "",
            })
    return pd.DataFrame(out)


def _bus_summary(table: pd.DataFrame) -> tuple[str, pd.DataFrame]:
    """Markdown (per road: the figures over the plants, then their change from the nominal bus) and the
    long table of ``records``."""
    long = records(table)
    metrics = [m for m in VERDICT_METRICS if m in set(long["metric"])]
    robust = [m for m in ROBUSTNESS_METRICS if m in metrics]
    plants = table.drop_duplicates(["plant_group", "draw"])
    lines = [f"{len(table)} runs of the {table['vehicle'].iloc[0]}: {table['controller'].nunique()} controllers, "
             f"{len(plants)} plants ({int(plants['nominal_plant'].astype(bool).sum())} nominal), "
             f"{int((table['status'] != 'ok').sum())} failed", ""]
    for road, of_road in long.groupby("road", sort=False):
        runs = int(table["road"].eq(road).sum())
        lines += [f"### {road} ({runs} runs): mean [5th, 95th percentile] over the plants", "",
                  "| controller | scheme | runs | failed | " + " | ".join(VERDICT_METRICS[m] for m in metrics) + " |",
                  "|---|---|---:|---:|" + "---:|" * len(metrics)]
        for controller, rows in of_road.groupby("controller", sort=False):
            cell = {r.metric: f"{_finite_number(r.mean)} [{_finite_number(r.p5)}, {_finite_number(r.p95)}]"
                    for r in rows.itertuples()}
            first = rows.iloc[0]
            lines.append(f"| {controller} | {first.scheme} | {first.runs} | {first.failed} | "
                         + " | ".join(cell[m] for m in metrics) + " |")
        lines += ["", f"### {road}: against the same controller on the nominal bus: nominal value; spread (std of "
                      "m/m_nominal over the plants); worst change (plant)", "",
                  "| controller | scheme | " + " | ".join(VERDICT_METRICS[m] for m in robust) + " |",
                  "|---|---|" + "---|" * len(robust)]
        for controller, rows in of_road.groupby("controller", sort=False):
            by = {r.metric: r for r in rows.itertuples()}
            cells = []
            for m in robust:
                r = by[m]
                if np.isfinite(r.worst_change_pct):
                    cells.append(f"{_finite_number(r.nominal)}; ±{r.spread_pct:.1f} %; {r.worst_change_pct:+.1f} % "
                                 f"({r.worst_change_plant})")
                else:
                    cells.append(f"{_finite_number(r.nominal)}; -; worst {_finite_number(r.worst)} ({r.worst_plant})")
            lines.append(f"| {controller} | {rows.iloc[0].scheme} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n", long


def _bus_plots(save, table: pd.DataFrame, swept: tuple[str, ...]) -> None:
    """``robustness.png``: m/m_nominal per controller, roads x figures (whiskers: the best and worst
    plant); ``metrics-vs-<parameter>.png``: RMS heave acceleration and roll against each swept parameter."""
    import matplotlib.pyplot as plt

    ok = table[table["status"] == "ok"]
    metrics = [m for m in ROBUSTNESS_METRICS if m in ok]
    ratio = ratios(table, metrics)
    controllers = list(dict.fromkeys(table["controller"]))
    scheme = dict(zip(table["controller"], table["scheme"]))
    roads = list(dict.fromkeys(table["road"]))
    figure, axes = plt.subplots(len(roads), len(metrics), figsize=(3.6 * len(metrics), 3.2 * len(roads)),
                                squeeze=False)
    for i, road in enumerate(roads):
        on_road = ok["road"] == road
        for j, name in enumerate(metrics):
            axis = axes[i][j]
            data = [ratio.loc[on_road & (ok["controller"] == c), name].dropna().to_numpy() for c in controllers]
            shown = [k for k, d in enumerate(data) if len(d)]
            if shown:
                boxes = axis.boxplot([data[k] for k in shown], positions=[k + 1 for k in shown], whis=(0, 100),
                                     patch_artist=True, widths=0.6, medianprops={"color": "black"})
                for k, box in zip(shown, boxes["boxes"]):
                    box.set_facecolor(_COLOURS.get(scheme[controllers[k]], "white"))
            axis.axhline(1.0, color="grey", lw=0.8)
            axis.set_xticks(range(1, len(controllers) + 1), controllers, rotation=60, fontsize=7)
            axis.set_title(f"{road}: {VERDICT_METRICS[name]}", fontsize=8)
            axis.tick_params(axis="y", labelsize=7)
            axis.grid(alpha=0.3)
        axes[i][0].set_ylabel("m / m on the nominal bus", fontsize=8)
    figure.suptitle("Change from each controller's own nominal-bus run over the perturbed buses (blue: decoupled, "
                    "orange: coupled, grey: passive; boxes 25-75 %, whiskers best and worst plant)", fontsize=9)
    figure.tight_layout()
    save(figure, "robustness.png")
    for parameter in swept:
        if parameter not in ok:
            continue
        names = [m for m in ("rms_heave_acc_m_s2", "rms_roll_rad") if m in ok]
        save(metrics_against(ok, roads, controllers, parameter, {name: VERDICT_METRICS[name] for name in names}, 7),
             f"metrics-vs-{parameter}.png")


def plots(save, table: pd.DataFrame, swept: tuple[str, ...]) -> None:
    """The plots of a sweep, each given to ``save(figure, name)``: for the quarter bus, box plots of the key
    metrics per controller (one figure per road) and each key metric against each swept plant parameter;
    for the bus, ``_bus_plots``."""
    import matplotlib.pyplot as plt

    if "vehicle" in table:  # a bus sweep
        _bus_plots(save, table, swept)
        return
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
        save(figure, f"distribution-{road}.png")
    for parameter in swept:
        save(metrics_against(ok, roads, controllers, parameter,
                             {name: SUMMARY_METRICS[name] for name in ("overshoot_pct", "settling_time_s")}, 8),
             f"metrics-vs-{parameter}.png")


def metrics_against(ok, roads, controllers, parameter: str, labels: dict[str, str], legend_size: float):
    """A figure: each metric of ``labels`` (row) on each road (column) against a swept ``parameter``, a scatter
    of every controller's runs (the quarter bus's and the bus's sweeps)."""
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(len(labels), len(roads), figsize=(5.5 * len(roads), 3.5 * len(labels)),
                                squeeze=False)
    for column, road in enumerate(roads):
        rows = ok[ok["road"] == road]
        for row_index, (name, label) in enumerate(labels.items()):
            axis = axes[row_index][column]
            for controller in controllers:
                mine = rows[rows["controller"] == controller]
                axis.scatter(mine[parameter], mine[name], s=6, label=controller)
            axis.set_xlabel(parameter)
            axis.set_ylabel(label)
            axis.set_title(f"{road} road")
            axis.grid(alpha=0.3)
    axes[0][0].legend(fontsize=legend_size, markerscale=2)
    figure.tight_layout()
    return figure
