"""Tables of metrics for the terminal and for markdown files, for any vehicle.

One station: a row per metric (``metric_table``), a column per metric (``comparison_table``).
Several: a column per station and the body's figures below; the comparison shows the worst
station's headline metrics, then the body's.
"""

from __future__ import annotations

from collections.abc import Sequence

from sim.analysis.metrics import BODY_METRICS, METRICS, metric_name

# The roads of the analysis commands' tables (budget, effective, bus_objectives): (label, task, config overrides).
ANALYSIS_ROADS = (("step 0.1 m", "step", ()), ("bump 0.08 m, 10 m/s", "bump", ()),
                  ("ISO C, 20 m/s", "iso", ("roads.iso.road_class=C", "roads.iso.speed_m_s=20.0")))

# Short column titles for the tables.
TITLES = {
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
BODY_TITLES = {
    "rms_heave_acc_m_s2": "RMS heave acc m/s2", "peak_heave_acc_m_s2": "peak heave acc m/s2",
    "rms_pitch_rad": "RMS pitch rad", "peak_pitch_rad": "peak pitch rad",
    "rms_pitch_acc_rad_s2": "RMS pitch acc rad/s2", "peak_pitch_acc_rad_s2": "peak pitch acc rad/s2",
    "rms_roll_rad": "RMS roll rad", "peak_roll_rad": "peak roll rad",
    "rms_roll_acc_rad_s2": "RMS roll acc rad/s2", "peak_roll_acc_rad_s2": "peak roll acc rad/s2",
}
# The comparison table's station columns on several stations: the worst station's value.
_WORST_STATION = ("peak_deflection_m", "rms_body_acc_m_s2", "peak_dynamic_tyre_force_n", "peak_force_n")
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


def markdown(header, rows, left) -> str:
    """A markdown table; the columns in ``left`` are text (left-aligned), the others numbers."""
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]

    def line(cells):
        return "| " + " | ".join(str(c).ljust(w) if i in left else str(c).rjust(w)
                                 for i, (c, w) in enumerate(zip(cells, widths))) + " |"

    separator = "|" + "|".join(("-" * (w + 2)) if i in left else ("-" * (w + 1) + ":")
                               for i, w in enumerate(widths)) + "|"
    return "\n".join([line(header), separator, *map(line, rows)])


def comparison_table(results: Sequence, vehicle, duration_s: float | None = None) -> str:
    """A markdown table, one row per episode result: on one station every metric; on several the worst
    station's headline metrics, then the body's (``vehicle``: a ``models.vehicle.Vehicle``)."""
    from sim.analysis.metrics import body_metric_names

    stations, body = vehicle.station_names, body_metric_names(vehicle)
    columns = list(METRICS) if len(stations) == 1 else list(_WORST_STATION)
    titles = [TITLES[n] for n in METRICS] if len(stations) == 1 else [f"{TITLES[n]} (worst)" for n in _WORST_STATION]
    rows = []
    for result in results:
        if result.ok:
            cells = [format_value(n, max(result.metrics[metric_name(n, s)] for s in stations), duration_s)
                     for n in columns] + [format_value(n, result.metrics[n]) for n in body]
        else:
            cells = ["-"] * (len(columns) + len(body))
        rows.append([result.controller, result.road, result.status, *cells])
    return markdown(["controller", "road", "status", *titles, *(BODY_TITLES[n] for n in body)], rows, {0, 1, 2})


def metric_table(result, vehicle, duration_s: float | None = None) -> str:
    """A markdown table of one episode's metrics: on one station a row each with its definition; on
    several a row per metric with a column per station, then the body's figures."""
    if len(vehicle.stations) > 1:
        return _station_columns_table(result, vehicle, duration_s)
    rows = [["controller", result.controller, ""], ["road", result.road, ""], ["status", result.status, result.message]]
    for name, (_, definition) in METRICS.items():
        value = format_value(name, result.metrics[name], duration_s) if result.ok else "-"
        rows.append([TITLES[name], value, definition])
    for name, (title, definition) in STOP_METRICS.items():  # only with nonlinear.bump_stops on
        if result.ok and name in result.metrics:
            rows.append([title, format_value(name, result.metrics[name], duration_s), definition])
    widths = [max(len(r[i]) for r in rows) for i in range(2)]
    lines = [f"| {'metric'.ljust(widths[0])} | {'value'.rjust(widths[1])} | definition |",
             f"|{'-' * (widths[0] + 2)}|{'-' * (widths[1] + 1)}:|------------|"]
    lines += [f"| {a.ljust(widths[0])} | {b.rjust(widths[1])} | {c} |" for a, b, c in rows]
    return "\n".join(lines)


def _station_columns_table(result, vehicle, duration_s: float | None) -> str:
    from sim.analysis.metrics import body_metric_names

    ok, stations = result.ok, vehicle.station_names
    rows = [[TITLES[name], *((format_value(name, result.metrics[metric_name(name, s)], duration_s) if ok else "-")
                             for s in stations)] for name in METRICS]
    station_table = markdown([f"{result.controller} on {result.road} ({result.status})", *stations], rows, {0})
    body_rows = [[BODY_TITLES[name], format_value(name, result.metrics[name]) if ok else "-",
                  BODY_METRICS[name][2]] for name in body_metric_names(vehicle)]
    table = station_table + "\n\n" + markdown(["body", "value", "definition"], body_rows, {0, 2})
    return table if ok else f"{table}\n\n{result.message}"


def pipe_table(header, rows, text_columns: int = 1) -> list[str]:
    """The lines of a markdown table: the first ``text_columns`` columns text, the others numbers
    (right-aligned); every cell a string as it is, no padding."""
    rule = ["---"] * text_columns + ["---:"] * (len(header) - text_columns)
    return ["| " + " | ".join(header) + " |", "|" + "|".join(rule) + "|", *("| " + " | ".join(r) + " |" for r in rows)]


def road_tables(parser, argv, vehicles_of, table, check=None, after=None) -> int:
    """The ``main`` of an analysis command of one table per vehicle and road: adds ``--road`` (one of
    ``ANALYSIS_ROADS``, or all) to ``parser`` and runs, as ``sim.cli.run_entry_point`` (bad input, a ``UserError``
    anywhere: one line, exit code 2), ``table(vehicle, label, task, overrides)`` for each vehicle of
    ``vehicles_of(args)`` and each road chosen, printed. ``check(args)``: run before the first table, so that what
    it refuses prints nothing; ``after(vehicle, roads, checked)``, with the chosen ``ANALYSIS_ROADS`` rows and
    ``check``'s value: a text printed after each vehicle's tables, or None."""
    from sim import cli

    parser.add_argument("--road", choices=(*(r for _, r, _ in ANALYSIS_ROADS), "all"), default="all",
                        help="which road (default all)")

    def body(args) -> int:
        checked = None if check is None else check(args)
        roads = [r for r in ANALYSIS_ROADS if args.road in ("all", r[1])]
        for vehicle in vehicles_of(args):
            for label, road, overrides in roads:
                print(table(vehicle, label, road, overrides) + "\n", flush=True)
            text = None if after is None else after(vehicle, roads, checked)
            if text is not None:
                print(text + "\n", flush=True)
        return 0

    return cli.run_entry_point(parser.prog, parser, argv, body)
