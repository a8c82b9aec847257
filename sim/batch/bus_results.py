"""The summary and plots of a bus sweep: each controller over the plants, and against its own nominal bus.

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

# The figures of the summary: name -> title. Each is a metric of the bus episode or a whole-bus
# figure of sim.batch.bus_runs.BUS_SUMMARY.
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


def _number(value: float) -> str:
    if not np.isfinite(value):
        return "-"
    return f"{value:,.0f}" if abs(value) >= 1000 else f"{value:.3g}"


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


def summary(table: pd.DataFrame) -> tuple[str, pd.DataFrame]:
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
            cell = {r.metric: f"{_number(r.mean)} [{_number(r.p5)}, {_number(r.p95)}]" for r in rows.itertuples()}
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
                    cells.append(f"{_number(r.nominal)}; ±{r.spread_pct:.1f} %; {r.worst_change_pct:+.1f} % "
                                 f"({r.worst_change_plant})")
                else:
                    cells.append(f"{_number(r.nominal)}; -; worst {_number(r.worst)} ({r.worst_plant})")
            lines.append(f"| {controller} | {rows.iloc[0].scheme} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n", long


def plots(save, table: pd.DataFrame, swept: tuple[str, ...]) -> None:
    """``robustness.png``: m/m_nominal per controller, roads x figures (whiskers: the best and worst
    plant); ``metrics-vs-<parameter>.png``: RMS heave acceleration and roll against each swept parameter."""
    import matplotlib.pyplot as plt

    from sim.batch.results import metrics_against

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
