"""The tables of ``python -m sim.benchmark``: the main table of every vehicle, the ISO roads' tables.

The main table is one row per scenario and controller of ``Column`` cells, functions of the run's
metrics, its corners and its seats (the quarter bus: one station "", no seats). The ISO roads'
tables set the exact stationary values beside the seeds' mean and 95 % interval: the quarter
bus's from ``sim.analysis.stationary``, the bus's from ``sim.analysis.stationary_sampled`` (both the
1 kHz sampled loop the runs are), with each seat against the quarter bus's figure and the three models
on the same road (seed-free, the 1 kHz loop's too).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from sim.analysis.report import pipe_table


# -- the figures of a row: functions of (metrics, corners, seats) ----------------------------
TIE = 1e-9  # seats this close (relative) to the worst are as bad: a symmetric road's left and right seats


def worst_seats(metrics: dict, seats, name: str = "wk_rms_m_s2") -> list[str]:
    """The seats with the largest ``seat_<s>_<name>`` (every one within ``TIE`` of it), in ``seats``' order."""
    if not seats:
        return []
    top = max(metrics[f"seat_{s}_{name}"] for s in seats)
    return [s for s in seats if metrics[f"seat_{s}_{name}"] >= top * (1.0 - TIE)]


def worst_seat(metrics: dict, seats, name: str = "wk_rms_m_s2") -> str | None:
    """The first of ``worst_seats``, or None when the bus has no seats."""
    return next(iter(worst_seats(metrics, seats, name)), None)


def _over_seats(name: str) -> Callable:
    return lambda m, corners, seats: max((m[f"seat_{s}_{name}"] for s in seats), default=None)


def _over_corners(name: str) -> Callable:
    return lambda m, corners, seats: max(m[f"{c}_{name}"] for c in corners)


def _body(name: str) -> Callable:
    return lambda m, corners, seats: m[name]


def _worst_text(worst, seats) -> str | None:
    if len(seats) > 1 and len(worst) == len(seats):
        return "all alike"  # e.g. a run too short to reach the road's event
    return " = ".join(worst) or None


@dataclass(frozen=True)
class Column:
    title: str
    value: Callable  # (metrics, corners, seats) -> a number, a name or None
    scale: float = 1.0
    form: str = "{:.3f}"
    roll: bool = False  # the full bus only

    def cell(self, metrics: dict, corners, seats) -> str:
        value = self.value(metrics, corners, seats)
        if value is None:
            return "-"
        return value if isinstance(value, str) else self.form.format(value * self.scale)


def main_table(rows, cols) -> list[str]:
    """``rows``: (scenario label, controller, metrics or None for a failed run, corners, seats)."""
    cells = []
    for label, name, metrics, corners, seats in rows:
        cells.append([label, name, *((c.cell(metrics, corners, seats) for c in cols) if metrics is not None
                                     else ["failed", *[""] * (len(cols) - 1)])])
    return pipe_table(["scenario", "controller", *(c.title for c in cols)], cells, 2)


# The quarter bus's main table: (metric, column title, scale, format).
QUARTER_BUS_COLUMNS = tuple(Column(title, _body(name), scale, form) for name, title, scale, form in (
    ("wk_rms_body_acc_m_s2", "Wk RMS acc m/s2", 1.0, "{:.3f}"),
    ("vdv_m_s1_75", "VDV m/s1.75", 1.0, "{:.3f}"),
    ("rms_suspension_travel_m", "RMS travel mm", 1000.0, "{:.1f}"),
    ("peak_deflection_m", "peak travel mm", 1000.0, "{:.1f}"),
    ("rms_tyre_load_ratio", "RMS Ft/static", 1.0, "{:.3f}"),
    ("tyre_lift_off_fraction", "lift-off %", 100.0, "{:.1f}"),
    ("rms_force_n", "RMS F N", 1.0, "{:,.0f}"),
    ("peak_force_n", "peak F N", 1.0, "{:,.0f}"),
    ("mean_actuator_power_w", "power W", 1.0, "{:,.0f}"),
))
# ISO rows: the exact stationary value (sim.analysis.stationary) beside the seeds' mean and 95 % interval.
STATIONARY_COLUMNS = (
    ("wk_rms_body_acc_m_s2", "Wk RMS acc m/s2", 1.0, "{:.3f}"),
    ("rms_suspension_travel_m", "RMS travel mm", 1000.0, "{:.2f}"),
    ("rms_tyre_load_ratio", "RMS Ft/static", 1.0, "{:.4f}"),
    ("rms_force_n", "RMS F N", 1.0, "{:,.0f}"),
)


def mean_metrics(results) -> dict:
    """The seeds' mean of each metric (None where any is None)."""
    import numpy as np

    return {name: (None if any(r.metrics[name] is None for r in results)
                   else float(np.mean([r.metrics[name] for r in results]))) for name in results[0].metrics}


def interval(values) -> float | None:
    """Half-width of the 95 % confidence interval of the mean (Student's t), or None for one value."""
    import numpy as np
    from scipy import stats

    if len(values) < 2:
        return None
    return float(stats.t.ppf(0.975, len(values) - 1) * np.std(values, ddof=1) / np.sqrt(len(values)))


def stationary_cells(config, name: str, results) -> list[str]:
    """Exact | mean +/- 95 % of each ``STATIONARY_COLUMNS`` metric, for an ISO row."""
    from controllers.coupled import COUPLED
    from sim.analysis import frequency, stationary
    from sim.config import nonlinear_switches

    if nonlinear_switches(config):  # lift-off, stops, a nonlinear spring or damper: the exact values are the
        # linear plant's, not this one's (the semi-active damper's F = -c s' is no linear loop, whatever the law)
        return [cell for metric, _, scale, form in STATIONARY_COLUMNS
                for cell in ("nonlinear plant", mean_cell([r.metrics[metric] * scale for r in results], form))]
    try:
        if name in COUPLED:  # a whole-vehicle law: sim.analysis.stationary has no form for it (linear or not)
            raise frequency.NotLinearError(name)
        exact, note = stationary.exact_for_config(unlimited(config), name)["generator"], ""
    except frequency.NotLinearError:
        exact, note = None, "no form" if getattr(COUPLED.get(name), "linear_law", False) else "not linear"
    except frequency.UnstableLoopError:
        exact, note = None, UNSTABLE
    left = left_the_linear_law(config, results, [r.metrics["peak_force_n"] for r in results])
    if exact is not None and left:
        exact, note = None, left
    cells = []
    for metric, _, scale, form in STATIONARY_COLUMNS:
        values = [r.metrics[metric] * scale for r in results]
        cells += [note or form.format(exact[metric] * scale), mean_cell(values, form)]
    return cells


def left_the_linear_law(config, results, peak_forces) -> str:
    """'saturates' (a peak force at the limit) or CONSTRAINED (an MPC's bound acted: it is its unconstrained law
    only while none does, controllers.mpc) where the runs were not the linear law the exact values are; else ""."""
    limit = config.actuator.force_limit_n
    if limit is not None and any(peak >= limit * (1 - 1e-9) for peak in peak_forces):
        return "saturates"
    return CONSTRAINED if any(r.metrics.get("mpc_constrained_periods", 0) > 0 for r in results) else ""


def mean_cell(values, form: str) -> str:
    """The mean of ``values`` and its 95 % interval (none for one value)."""
    mean, half = sum(values) / len(values), interval(values)
    return f"{form.format(mean)}" + ("" if half is None else f" ± {form.format(half)}")


def stationary_text(rows, seeds, duration_s: float) -> list[str]:
    """The quarter bus's ISO rows against the exact stationary values (sim.analysis.stationary)."""
    if not rows:
        return []
    header = ["scenario", "controller"]
    for _, title, _, _ in STATIONARY_COLUMNS:
        header += [f"{title}: exact", "mean ± 95 %"]
    lines = [f"ISO roads: the exact stationary value of the linear loop on the road the generator drives "
             f"(sim.analysis.stationary: its lines, the 1 kHz sampled loop, unlimited force) beside the mean of "
             f"{len(seeds)} episodes of {duration_s:g} s (seeds {seeds[0]}-{seeds[-1]}) and "
             "its 95 % confidence interval (Student's t). A run starts at rest, so its mean square falls short by "
             "about the start-up's share: most for passive and groundhook, whose body mode (0.84 Hz, 2 % of "
             "critical) takes ~10 s to fill; 'saturates': the force limit was reached, the linear value does not apply."
             + (" 'no form': a linear whole-vehicle law sim.analysis.stationary has no form for (on one station "
                "modal and roll skyhook are skyhook, full_lqr is lqr's design)." if any(
                 "no form" in cells for _, _, cells in rows) else "")
             + (f" '{CONSTRAINED}': {CONSTRAINED_MEANS}." if any(CONSTRAINED in cells for _, _, cells in rows) else ""),
             "", *pipe_table(header, [[scenario, name, *cells] for scenario, name, cells in rows], 2)]
    return [*lines, ""]


BUS_COLUMNS = (
    Column("worst seat", lambda m, corners, seats: _worst_text(worst_seats(m, seats), seats)),
    Column("worst seat Wk RMS m/s2", _over_seats("wk_rms_m_s2")),
    Column("max VDV m/s1.75", _over_seats("vdv_m_s1_75")),
    Column("max MSDV m/s1.5", _over_seats("msdv_m_s1_5"), 1.0, "{:.4f}"),
    Column("RMS pitch mrad", _body("rms_pitch_rad"), 1000.0, "{:.2f}"),
    Column("peak pitch mrad", _body("peak_pitch_rad"), 1000.0, "{:.2f}"),
    Column("RMS pitch acc rad/s2", _body("rms_pitch_acc_rad_s2")),
    Column("peak pitch acc rad/s2", _body("peak_pitch_acc_rad_s2")),
    Column("RMS roll mrad", _body("rms_roll_rad"), 1000.0, "{:.2f}", roll=True),
    Column("peak roll mrad", _body("peak_roll_rad"), 1000.0, "{:.2f}", roll=True),
    Column("RMS roll acc rad/s2", _body("rms_roll_acc_rad_s2"), roll=True),
    Column("peak roll acc rad/s2", _body("peak_roll_acc_rad_s2"), roll=True),
    Column("max peak travel mm", _over_corners("peak_deflection_m"), 1000.0, "{:.1f}"),
    Column("max RMS Ft/static", _over_corners("rms_tyre_load_ratio")),
    Column("max RMS F N", _over_corners("rms_force_n"), 1.0, "{:,.0f}"),
    Column("max peak F N", _over_corners("peak_force_n"), 1.0, "{:,.0f}"),
)


def bus_columns(corners) -> tuple[Column, ...]:
    """The bus's main table's columns: roll only on the full bus."""
    return tuple(c for c in BUS_COLUMNS if len(corners) == 4 or not c.roll)


def has_exact_values(config, name: str) -> bool:
    """Whether the bus's exact values cover ``name``: it has a 1 kHz sampled form (``sim.analysis.stationary_sampled``:
    the decoupled linear laws, preview_lqr with any preview.rear and a noiseless sensor, full_lqr, full_mpc's unconstrained form,
    modal and roll skyhook) or, decoupled, a continuous one (``sim.analysis.stationary``)."""
    from controllers.coupled import is_coupled
    from sim.analysis.frequency import NotLinearError
    from sim.analysis.stationary import linear_controller
    from sim.analysis.stationary_sampled import bus_plant, sampled_law

    try:
        sampled_law(config, name, bus_plant(config)[0].vehicle)
        return True
    except NotLinearError:
        pass
    if is_coupled(name):
        return False
    try:
        linear_controller(config, name)
    except NotLinearError:
        return False
    return True


# -- the bus's ISO roads: the seats against the quarter bus, and the exact values ------------
def percent_change(quarter_value: float, bus_value: float) -> str:
    """quarter / bus - 1, in whole per cent with its sign."""
    return f"{100.0 * (quarter_value / bus_value - 1.0):+.0f} %"


def seat_table(rows, seats) -> list[str]:
    """``rows``: (label, controller, bus metrics, quarter bus's Wk RMS or None); one column a seat."""
    header = ["scenario", "controller", *seats, "quarter bus", "vs worst", "vs best", "vs all seats"]
    cells = []
    for label, name, metrics, quarter_wk in rows:
        wk = [metrics[f"seat_{s}_wk_rms_m_s2"] for s in seats]
        row = [label, name, *(f"{v:.3f}" for v in wk)]
        if quarter_wk is None or not wk:
            row += ["-", "", "", ""]
        else:
            everyone = math.sqrt(sum(v * v for v in wk) / len(wk))
            row += [f"{quarter_wk:.3f}", percent_change(quarter_wk, max(wk)), percent_change(quarter_wk, min(wk)),
                    percent_change(quarter_wk, everyone)]
        cells.append(row)
    return pipe_table(header, cells, 2)


EXACT_COLUMNS = (  # (title, the figure of a run's or the exact metrics at the worst seat s, scale, format)
    ("worst seat Wk RMS m/s2", lambda m, corners, s: m[f"seat_{s}_wk_rms_m_s2"], 1.0, "{:.3f}"),
    ("max RMS travel mm", _over_corners("rms_suspension_travel_m"), 1000.0, "{:.2f}"),
    ("max RMS Ft/static", _over_corners("rms_tyre_load_ratio"), 1.0, "{:.4f}"),
    ("max RMS F N", _over_corners("rms_force_n"), 1.0, "{:,.0f}"),
)
CONTINUOUS = " (continuous)"  # marks the continuous loop's value: the controller has no 1 kHz sampled form
UNSTABLE = "1 kHz unstable"  # the sampled loop the runs are has no stationary state
CONSTRAINED, CONSTRAINED_MEANS = "constraints acted", ("an MPC's force, rate or travel bound acted in some period "
                                                       "(mpc_constrained_periods): its unconstrained law's value does not apply")


def exact_metrics(config, seed, name: str, kind: str = "generator") -> tuple[dict, str]:
    """(the exact stationary ``kind`` values ("generator": the road of ``seed``; "expected": over the right track's
    phases) of ``name`` on the bus of ``config``, keyed as a run's metrics; "" or why they are not the 1 kHz loop's):
    the 1 kHz sampled loop the simulator runs (``exact_bus_sampled``); where ``name`` has no sampled form, the
    continuous loop's (``sim.analysis.stationary``), marked ``CONTINUOUS``; None and ``UNSTABLE`` where the
    sampled loop is unstable."""
    from sim.analysis.frequency import NotLinearError, UnstableLoopError
    from sim.analysis.stationary import exact_corner_rms, exact_seat_rms
    from sim.analysis.stationary_sampled import exact_bus_sampled

    try:
        return exact_bus_sampled(config, seed, name)[kind], ""
    except NotLinearError:
        pass
    except UnstableLoopError:  # no stationary value, whatever the continuous one says
        return None, UNSTABLE
    prefix = "" if kind == "generator" else "expected_"
    metrics = {f"seat_{s}_wk_rms_m_s2": v[f"{prefix}wk_rms_m_s2"] for s, v in exact_seat_rms(config, seed, name).items()}
    metrics.update({f"{c}_{k[len(prefix):]}": v for c, values in exact_corner_rms(config, seed, name).items()
                    for k, v in values.items() if k.startswith(prefix) and (prefix or not k.startswith("expected_"))})
    return metrics, CONTINUOUS


def exact_figures(config, name: str, seeds, seat, corners) -> tuple[list[float] | None, str]:
    """(each ``EXACT_COLUMNS`` figure's exact value (``exact_metrics``, unlimited force) at ``seat`` and over
    ``corners``, averaged over the roads of ``seeds`` as the runs are, unscaled; ``exact_metrics``' mark), or
    (None, why) where the sampled loop is unstable."""
    exact, mark = [], ""
    for metrics, mark in (exact_metrics(unlimited(config), seed, name) for seed in seeds):
        if metrics is None:
            return None, mark
        exact.append(metrics)
    return [sum(metric(m, corners, seat) for m in exact) / len(exact) if seat is not None or index else None
            for index, (_, metric, _, _) in enumerate(EXACT_COLUMNS)], mark


def exact_cells(config, name: str, results, seeds) -> list[str]:
    """Exact | mean +/- 95 % of each ``EXACT_COLUMNS`` figure, for an ISO row of a controller ``has_exact_values``:
    ``exact_figures``; the worst seat is the one the runs' mean names."""
    note = not_linear(config, name) or left_the_linear_law(
        config, results, [r.metrics[f"{c}_peak_force_n"] for r in results for c in r.corners])
    seat = worst_seat(mean_metrics(results), [s.name for s in config.bus.seats])
    exact, mark = (None, "") if note else exact_figures(config, name, seeds, seat, results[0].corners)
    note = note or ("" if exact is not None else mark)
    cells = []
    for index, (_, metric, scale, form) in enumerate(EXACT_COLUMNS):
        if seat is None and index == 0:  # no seats
            cells += ["-", "-"]
            continue
        runs = [metric(r.metrics, r.corners, seat) * scale for r in results]
        half = interval(runs)
        spread = "" if half is None else f" ± {form.format(half)}"
        cells += [note or form.format(exact[index] * scale) + mark, f"{form.format(sum(runs) / len(runs))}{spread}"]
    return cells


def _episodes(seeds, duration_s: float) -> str:
    which = f"seed {seeds[0]}" if len(seeds) == 1 else f"seeds {seeds[0]}-{seeds[-1]}"
    return f"{len(seeds)} episode{'s' * (len(seeds) != 1)} of {duration_s:g} s ({which})"


def exact_table(rows, seeds, duration_s: float) -> list[str]:
    header = ["scenario", "controller"]
    for title, *_ in EXACT_COLUMNS:
        header += [f"{title}: exact", "mean ± 95 %"]
    return ["ISO roads, the controllers with a linear form: the exact stationary value of the "
            "linear bus on each seed's two-track road (sim.analysis.stationary_sampled: its lines, the rear wheels' "
            "delay, the right track's phases, the 1 kHz sampled loop, unlimited force; a value marked '(continuous)': "
            "the controller has no sampled form, the continuous loop's, sim.analysis.stationary), averaged over the "
            f"seeds as the runs are, beside the mean of {_episodes(seeds, duration_s)} and its 95 % confidence interval (Student's t). A run starts at rest: passive "
            "falls short by the start-up's share (body modes damped 2 %, ~10 s to fill); 'saturates': the force "
            "limit was reached; '1 kHz unstable': the sampled loop has no stationary state; 'nonlinear plant', "
            "'not linear' (actuator dynamics or sensor noise): the config leaves the linear model."
            + (f" '{CONSTRAINED}': {CONSTRAINED_MEANS}." if any(CONSTRAINED in row for row in rows) else ""), "",
            *pipe_table(header, rows, 2)]


def not_linear(config, name: str) -> str:
    """Why the linear exact values do not apply to ``name`` under ``config`` ("" where they do)."""
    from sim.config import nonlinear_switches
    from sim.suite.realism import Realism

    if nonlinear_switches(config):  # every nonlinear.* switch, the semi-active and quadratic dampers too
        return "nonlinear plant"
    if name != "passive" and Realism.from_config(config) is not None:
        return "not linear"  # actuator lag, rate limit or sensor noise
    return ""


def unlimited(config):
    """``config`` with no force limit (the exact values' loop)."""
    return config.replace(actuator=type(config.actuator)(**{**config.actuator.__dict__, "force_limit_n": None}))
