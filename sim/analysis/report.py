"""Tables of metrics for the terminal and for markdown files."""

from __future__ import annotations

from collections.abc import Sequence

from sim.analysis.metrics import METRICS

# Short column titles for the comparison table.
_TITLES = {
    "peak_deflection_m": "peak |Y1-Y2| m",
    "overshoot_pct": "overshoot %",
    "settling_time_s": "settling s",
    "rms_body_acc_m_s2": "RMS acc m/s2",
    "peak_body_acc_m_s2": "peak acc m/s2",
    "rms_suspension_travel_m": "RMS travel m",
    "peak_dynamic_tyre_force_n": "peak tyre N",
    "peak_force_n": "peak |F| N",
    "actuator_energy_j": "energy J",
    "wk_rms_body_acc_m_s2": "Wk RMS acc m/s2",
    "vdv_m_s1_75": "VDV m/s1.75",
    "rms_tyre_deflection_m": "RMS tyre defl m",
    "rms_tyre_load_ratio": "RMS Ft/static",
    "tyre_lift_off_fraction": "lift-off frac",
    "rms_force_n": "RMS F N",
    "mean_actuator_power_w": "power W",
    "airborne_time_s": "airborne s",
    "airborne_count": "flights",
}
# Bump stops (sim/analysis/nonlinear.py): in the metrics only when nonlinear.bump_stops is on.
STOP_METRICS = {
    "stop_hits": ("stop hits", "separate runs of rows with Y1 - Y2 beyond either stop"),
    "peak_stop_force_n": ("peak stop N", "max |stop force| of the stops' law on the rows' Y1 - Y2"),
}


def format_value(name: str, value, duration_s: float | None = None) -> str:
    if value is None:
        return f"> {duration_s:g}" if name == "settling_time_s" and duration_s else "not settled"
    if name == "settling_time_s":
        return f"{value:.3f}"
    if abs(value) >= 1000:
        return f"{value:,.0f}"
    return f"{value:.4g}"


def comparison_table(results: Sequence, duration_s: float | None = None) -> str:
    """A markdown table: one row per episode result, one column per metric."""
    header = ["controller", "road", "status", *(_TITLES[name] for name in METRICS)]
    rows = []
    for result in results:
        if result.ok:
            cells = [format_value(name, result.metrics[name], duration_s) for name in METRICS]
        else:
            cells = ["-"] * len(METRICS)
        rows.append([result.controller, result.road, result.status, *cells])
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]

    def line(cells):
        return "| " + " | ".join(str(c).rjust(w) if i > 2 else str(c).ljust(w)
                                 for i, (c, w) in enumerate(zip(cells, widths))) + " |"

    separator = "|" + "|".join(("-" * (w + 1) + ":") if i > 2 else ("-" * (w + 2))
                               for i, w in enumerate(widths)) + "|"
    return "\n".join([line(header), separator, *map(line, rows)])


def metric_table(result, duration_s: float | None = None) -> str:
    """A markdown table of one episode's metrics: one row each, with its definition."""
    rows = [["controller", result.controller, ""], ["road", result.road, ""], ["status", result.status, result.message]]
    for name, (_, definition) in METRICS.items():
        value = format_value(name, result.metrics[name], duration_s) if result.ok else "-"
        rows.append([_TITLES[name], value, definition])
    for name, (title, definition) in STOP_METRICS.items():  # only with nonlinear.bump_stops on
        if result.ok and name in result.metrics:
            rows.append([title, format_value(name, result.metrics[name], duration_s), definition])
    widths = [max(len(r[i]) for r in rows) for i in range(2)]
    lines = [f"| {'metric'.ljust(widths[0])} | {'value'.rjust(widths[1])} | definition |",
             f"|{'-' * (widths[0] + 2)}|{'-' * (widths[1] + 1)}:|------------|"]
    lines += [f"| {a.ljust(widths[0])} | {b.rjust(widths[1])} | {c} |" for a, b, c in rows]
    return "\n".join(lines)
