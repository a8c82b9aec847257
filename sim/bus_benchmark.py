"""``python -m sim.benchmark --vehicle half_bus|full_bus``: the bus's controllers on its scenarios, markdown tables.

Controllers (``CONTROLLERS``, one a line): passive and the decoupled ones (one per wheel
station on its own sensors, ``controllers.decoupled``), then the whole-vehicle ones of
``controllers.coupled`` (docs/coupled.md). Scenarios (``SCENARIOS``): the 0.1 m step, the
0.08 m x 3 m hump at 10 m/s, the 0.05 m x 1 m pothole under the left track at 10 m/s
(5 s each), the two-track ISO 8608 road (isotropic coherence, docs/ride.md) of class C at
20 m/s and D at 10 m/s: 60 s, **three seeds** (``DEFAULT_SEEDS``; the quarter bus's
benchmark runs five: a 60-s full-bus episode costs about 3.6 s of CPU against the quarter
bus's 1.5, the NN's 18 s), each ISO row the seeds' mean. ``DIR/benchmark.md`` holds:

1. a row per scenario and controller: the passengers (the worst seat's ISO 2631-1 Wk RMS and
   its name, the highest VDV and MSDV over the seats), the body (RMS and peak pitch and roll,
   angle and acceleration), the corners (the largest over the corners of the peak travel, the
   RMS dynamic tyre load over the static load, the RMS and peak force);
2. ISO roads: every seat's Wk RMS beside the quarter bus's on the same road (the bus's left
   track is the quarter bus's road seed for seed, ``sim.roads.two_track``): how far the quarter
   bus's figure is from the worst seat, the best and the RMS over all seats;
3. ISO roads: the exact stationary values of ``sim.analysis.bus_stationary`` (the decoupled
   controllers with a linear form: passive, PD, PID, skyhook, LQR) beside the seeds' mean and its
   95 % interval;
4. ISO roads, the same controllers: the quarter, half and full bus on the same road, exact.

Each figure is that of the ``python -m sim.run --vehicle ...`` command printed under the tables
(the same episodes: ``run_fast_bus_episode`` is what ``sim.run`` runs).
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

from sim import benchmark as quarter
from sim import outputs
from sim.benchmark import Scenario

# Adding a controller to the bus benchmark is adding its name here.
CONTROLLERS = (
    "passive",
    "pd",
    "pid",
    "skyhook",
    "lqr",
    "nn",
    "modal_skyhook",   # whole-vehicle: controllers.coupled.COUPLED
    "roll_skyhook",
    "full_lqr",
    "nn_coupled",
)
SCENARIOS = (
    Scenario("step 0.1 m", "step", 5.0),
    Scenario("hump 0.08 m, 10 m/s", "bump", 5.0),
    Scenario("pothole 0.05 m left, 10 m/s", "pothole", 5.0),
    *(s for s in quarter.SCENARIOS if s.road == "iso"),   # ISO C at 20 m/s, D at 10 m/s
)
DEFAULT_SEEDS = 3


def has_exact_values(config, name: str) -> bool:
    """Whether ``sim.analysis.bus_stationary`` computes ``name``: a decoupled controller with a linear form."""
    from controllers.coupled import is_coupled
    from sim.analysis.stationary import linear_controller
    from sim.analysis.frequency import NotLinearError

    if is_coupled(name):
        return False
    try:
        linear_controller(config, name)
    except NotLinearError:
        return False
    return True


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


COLUMNS = (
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


def columns(corners) -> tuple[Column, ...]:
    return tuple(c for c in COLUMNS if len(corners) == 4 or not c.roll)


def _markdown(header, rows) -> list[str]:
    """A markdown table: the first two columns text, the others numbers."""
    return ["| " + " | ".join(header) + " |", "|---|---|" + "---:|" * (len(header) - 2),
            *("| " + " | ".join(row) + " |" for row in rows)]


def main_table(rows, corners) -> list[str]:
    """``rows``: (scenario label, controller, metrics or None for a failed run)."""
    cols = columns(corners)
    cells = []
    for label, name, metrics, seats in rows:
        cells.append([label, name, *((c.cell(metrics, corners, seats) for c in cols) if metrics is not None
                                     else ["failed", *[""] * (len(cols) - 1)])])
    return _markdown(["scenario", "controller", *(c.title for c in cols)], cells)


# -- the ISO roads: the seats against the quarter bus, and the exact values -----------------
def _percent(quarter_value: float, bus_value: float) -> str:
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
            row += [f"{quarter_wk:.3f}", _percent(quarter_wk, max(wk)), _percent(quarter_wk, min(wk)),
                    _percent(quarter_wk, everyone)]
        cells.append(row)
    return _markdown(header, cells)


EXACT_COLUMNS = (  # (title, exact value from the seat and corner dicts, metric of a run, scale, format)
    ("worst seat Wk RMS m/s2", lambda seat, corner, s: seat[s]["wk_rms_m_s2"],
     lambda m, corners, s: m[f"seat_{s}_wk_rms_m_s2"], 1.0, "{:.3f}"),
    ("max RMS travel mm", lambda seat, corner, s: max(v["rms_suspension_travel_m"] for v in corner.values()),
     _over_corners("rms_suspension_travel_m"), 1000.0, "{:.2f}"),
    ("max RMS Ft/static", lambda seat, corner, s: max(v["rms_tyre_load_ratio"] for v in corner.values()),
     _over_corners("rms_tyre_load_ratio"), 1.0, "{:.4f}"),
    ("max RMS F N", lambda seat, corner, s: max(v["rms_force_n"] for v in corner.values()),
     _over_corners("rms_force_n"), 1.0, "{:,.0f}"),
)


def exact_cells(config, name: str, results, seeds) -> list[str]:
    """Exact | mean +/- 95 % of each ``EXACT_COLUMNS`` figure, for an ISO row of a controller ``has_exact_values``.

    The exact value of each seed's road (its right-left phases), averaged over the seeds as the runs are;
    the worst seat is the one the runs' mean names.
    """
    from sim.analysis.stationary import exact_corner_rms, exact_seat_rms

    unlimited = _unlimited(config)
    limit = config.actuator.force_limit_n
    saturates = limit is not None and any(r.metrics[f"{c}_peak_force_n"] >= limit * (1 - 1e-9)
                                          for r in results for c in r.corners)
    note = not_linear(config, name) or ("saturates" if saturates else "")
    seat = worst_seat(quarter._mean_metrics(results), [s.name for s in config.bus.seats])
    exact = [] if note else [(exact_seat_rms(unlimited, seed, name), exact_corner_rms(unlimited, seed, name))
                             for seed in seeds]
    cells = []
    for index, (_, value, metric, scale, form) in enumerate(EXACT_COLUMNS):
        if seat is None and index == 0:  # no seats
            cells += ["-", "-"]
            continue
        runs = [metric(r.metrics, r.corners, seat) * scale for r in results]
        half = quarter._interval(runs)
        spread = "" if half is None else f" ± {form.format(half)}"
        exact_text = note or form.format(sum(value(s, c, seat) for s, c in exact) / len(exact) * scale)
        cells += [exact_text, f"{form.format(sum(runs) / len(runs))}{spread}"]
    return cells


def _episodes(seeds, duration_s: float) -> str:
    which = f"seed {seeds[0]}" if len(seeds) == 1 else f"seeds {seeds[0]}-{seeds[-1]}"
    return f"{len(seeds)} episode{'s' * (len(seeds) != 1)} of {duration_s:g} s ({which})"


def exact_table(rows, seeds, duration_s: float) -> list[str]:
    header = ["scenario", "controller"]
    for title, *_ in EXACT_COLUMNS:
        header += [f"{title}: exact", "mean ± 95 %"]
    return ["ISO roads, the decoupled controllers with a linear form (sim.analysis.bus_stationary): the "
            "exact stationary value of the linear bus on each seed's two-track road (its lines, the rear wheels' "
            "delay, the right track's phases; the controller continuous, the 1 kHz sampling left out; unlimited "
            "force), averaged over the "
            f"seeds as the runs are, beside the mean of {_episodes(seeds, duration_s)} and its 95 % confidence interval (Student's t). A run starts at rest: passive "
            "falls short by the start-up's share (body modes damped 2 %, ~10 s to fill); 'saturates': the force "
            "limit was reached; 'nonlinear plant', 'not linear' (actuator dynamics or sensor noise): the config "
            "leaves the linear model.", "", *_markdown(header, rows)]


def not_linear(config, name: str) -> str:
    """Why the linear exact values do not apply to ``name`` under ``config`` ("" where they do)."""
    from sim.suite.realism import Realism

    from sim.config import nonlinear_switches

    if nonlinear_switches(config):  # every nonlinear.* switch, the semi-active and quadratic dampers too
        return "nonlinear plant"
    if name != "passive" and Realism.from_config(config) is not None:
        return "not linear"  # actuator lag, rate limit or sensor noise
    return ""


def _unlimited(config):
    return config.replace(actuator=type(config.actuator)(**{**config.actuator.__dict__, "force_limit_n": None}))


def models_row(label: str, name: str, quarter_config, half_config, full_config) -> list[str]:
    """One road and controller: the exact Wk RMS of the quarter bus, the half bus's and the full bus's seats.

    Seed-free: the quarter bus's value does not depend on the phases (``sim.analysis.stationary``, its
    1 kHz sampled loop); the buses' are the expected values over the right track's phases
    (``bus_stationary``'s ``expected_wk_rms_m_s2``; the controller continuous). All unlimited force.
    """
    from sim.analysis import stationary
    from sim.analysis.stationary import exact_seat_rms

    note = not_linear(quarter_config, name)
    if note:
        return [label, name, note, *[""] * 8]
    quarter_wk = stationary.exact_for_config(_unlimited(quarter_config), name)["generator"]["wk_rms_body_acc_m_s2"]
    cells, worst = [label, name, f"{quarter_wk:.3f}"], {}
    for vehicle, config in (("half", half_config), ("full", full_config)):
        seats = {} if config is None else {
            s: v["expected_wk_rms_m_s2"] for s, v in exact_seat_rms(_unlimited(config), None, name).items()}
        if not seats:
            cells += ["-", "-", "-"] + (["-", "-"] if vehicle == "full" else [])
            continue
        worst[vehicle] = top = max(seats.values())
        everyone = math.sqrt(sum(v * v for v in seats.values()) / len(seats))
        cells += [f"{' = '.join(worst_seats({f'seat_{k}_wk_rms_m_s2': v for k, v in seats.items()}, list(seats)))} "
                  f"{top:.3f}", f"{everyone:.3f}", _percent(quarter_wk, top)]
        if vehicle == "full":
            cells += [_percent(quarter_wk, everyone), _percent(worst["half"], top) if "half" in worst else "-"]
    return cells


def models_table(rows) -> list[str]:
    header = ["scenario", "controller", "quarter bus", "half bus: worst seat", "all seats", "quarter vs worst",
              "full bus: worst seat", "all seats", "quarter vs worst", "quarter vs all", "half vs full, worst"]
    return ["ISO roads, the three models on the same road, exact (seed-free): the quarter bus's Wk RMS "
            "(sim.analysis.stationary), the half bus's and the full bus's seats (sim.analysis.bus_stationary, "
            "expected over the right track's phases), m/s2; 'all seats': the RMS over the seats; "
            "'vs': one / the other - 1 (negative: the first understates the vibration).", "", *_markdown(header, rows)]


# -- the command -----------------------------------------------------------------------------
def _configs(args, vehicle: str, scenarios=SCENARIOS) -> dict:
    """Each scenario's config for ``vehicle`` (the user's, the scenario's roads, the duration)."""
    from sim.config import load_config

    # The quarter bus's reference runs read the user's bus config too: its bus keys are the bus's.
    return {s: load_config(args.config, [*s.overrides, f"simulation.duration_s={args.duration or s.duration_s!r}",
                                         f"run.vehicle={vehicle}"], vehicle_keys=vehicle != "quarter_bus")
            for s in scenarios}


def _check(args, configs, quarter_configs) -> None:
    """Every controller, road and size, before any work (one line, exit 2)."""
    from sim import limits
    from sim.suite.bus_episode import build_bus_controller
    from sim.suite.bus_tasks import vehicle_road
    from sim.suite.episode import build_controller, check_controller_sections

    for scenario, config in configs.items():  # the roads' own checks first (one seed: they hold for all)
        vehicle_road(config, scenario.road, random=args.seed)
    for config in configs.values():
        check_controller_sections(config)
        for name in args.ctrl:
            build_bus_controller(config, name)
    for config in quarter_configs.values():
        for name in _quarter_names(args.ctrl):
            build_controller(config, name)
    corners = len(build_bus_controller(configs[SCENARIOS[0]], args.ctrl[0]).corners)
    estimates = {s: limits.episode_estimate(c.simulation.duration_s, c.simulation.timestep_s,
                                            c.simulation.control_period_s) for s, c in configs.items()}
    # A bus episode is taken as a corner's quarter-bus episode per corner (its trace, its steps).
    limits.check(f"{len(args.ctrl)} controllers x {len(SCENARIOS)} scenarios on the {args.vehicle}",
                 corners * max(m for m, _ in estimates.values()),
                 len(args.ctrl) * sum((corners + 1) * t * len(quarter._seeds(s, args)) for s, (_, t) in estimates.items()))


def _quarter_names(names) -> list[str]:
    """The controllers that also run on the quarter bus (not the whole-vehicle ones)."""
    from controllers.coupled import is_coupled

    return [n for n in names if not is_coupled(n)]


def _models_configs(args, vehicle: str, scenarios) -> dict:
    """The configs of the three models' table: {scenario: config, or None where the user's config does not
    make that vehicle (e.g. a centre of mass off the centre line, which the half bus cannot have)."""
    from sim.errors import ConfigError

    try:
        return _configs(args, vehicle, scenarios)
    except ConfigError:
        return dict.fromkeys(scenarios)


def run(args) -> int:
    """The bus's benchmark (module text); ``args`` as ``sim.benchmark``'s parser gives them, checked."""
    from sim.suite.bus_episode import run_fast_bus_episode
    from sim.suite.fast_episode import run_fast_episode

    args.ctrl = args.ctrl or list(CONTROLLERS)
    args.seeds = DEFAULT_SEEDS if args.seeds is None else args.seeds
    configs = _configs(args, args.vehicle)
    iso = [s for s in SCENARIOS if s.road == "iso"]
    quarter_configs = _configs(args, "quarter_bus", iso)
    buses = {v: _models_configs(args, v, iso) for v in ("half_bus", "full_bus")}
    _check(args, configs, quarter_configs)
    outputs.check_output_dir(args.out)
    rows, seat_rows, exact_rows, model_rows, failures, started = [], [], [], [], [], time.perf_counter()
    corners = ()
    for scenario in SCENARIOS:
        config = configs[scenario]
        seats = tuple(s.name for s in config.bus.seats)
        seeds = quarter._seeds(scenario, args)
        for name in args.ctrl:
            results = [run_fast_bus_episode(config, name, scenario.road, seed) for seed in seeds]
            corners = results[0].corners
            failed = [r for r in results if not r.ok]
            label = scenario.label if len(seeds) == 1 else f"{scenario.label} (mean of {len(seeds)})"
            if failed:
                rows.append((label, name, None, seats))
                failures += [f"{name} on {scenario.label}: {r.message}" for r in failed]
                continue
            mean = quarter._mean_metrics(results)
            rows.append((label, name, mean, seats))
            if scenario.road != "iso":
                continue
            quarter_wk = None
            if name in _quarter_names([name]):
                runs = [run_fast_episode(quarter_configs[scenario], name, "iso", seed) for seed in seeds]
                quarter_wk = (sum(r.metrics["wk_rms_body_acc_m_s2"] for r in runs) / len(runs)
                              if all(r.ok for r in runs) else None)
                failures += [f"{name} on {scenario.label} (quarter bus): {r.message}" for r in runs if not r.ok]
            seat_rows.append((label, name, mean, quarter_wk))
            if has_exact_values(config, name):
                exact_rows.append([scenario.label, name, *exact_cells(config, name, results, seeds)])
                model_rows.append(models_row(scenario.label, name, quarter_configs[scenario],
                                             *(buses[v][scenario] for v in ("half_bus", "full_bus"))))
    text = "\n".join(_document(args, configs, rows, seat_rows, exact_rows, corners, iso, model_rows))
    return quarter.publish(text, args.out, failures, started)


def _document(args, configs, rows, seat_rows, exact_rows, corners, iso, model_rows) -> list[str]:
    config = configs[SCENARIOS[0]]
    limit = config.actuator.force_limit_n
    seeds = quarter._seeds(iso[0], args)
    seats = tuple(s.name for s in config.bus.seats)
    iso_config = configs[iso[0]]
    quarter_args = copy.copy(args)
    quarter_args.vehicle = None
    lines = [f"Benchmark of the {args.vehicle}: config {config.source}, force limit "
             f"{'none' if limit is None else f'{limit:g} N'} per corner, seed {args.seed}; ISO roads "
             f"({iso_config.roads.iso.coherence_model} coherence): {len(seeds)} seeds of "
             f"{iso_config.simulation.duration_s:g} s each (the quarter bus's benchmark runs 5), the rows their mean. "
             "Seats: ISO 2631-1 Wk RMS of the worst seat (by Wk) and the highest VDV and MSDV over the seats; "
             "corners: the largest over the corners.", "",
             *main_table(rows, corners), ""]
    if seat_rows:
        quarter_seeds = "the same seeds" if len(seeds) > 1 else f"seed {seeds[0]}"
        lines += [f"ISO roads: each seat's Wk RMS, m/s2, and the quarter bus's (one corner of the bus alone: "
                  f"`python -m sim.run --ctrl NAME --road iso`, its road the bus's left track, {quarter_seeds}); "
                  "'vs': quarter bus / seat - 1 (negative: the quarter bus understates what that seat feels) "
                  "against the worst seat, the best and the RMS over all seats. The whole-vehicle controllers "
                  "have no quarter bus.", "", *seat_table(seat_rows, seats), ""]
    if exact_rows:
        lines += [*exact_table(exact_rows, seeds, iso_config.simulation.duration_s), "", *models_table(model_rows), ""]
    lines += ["Each scenario's figures, for every controller:", "",
              *(f"- {s.label}: `{quarter.run_command(s, args)}`" for s in SCENARIOS),
              *(f"- {s.label}, the quarter bus: `{quarter.run_command(s, quarter_args)}`" for s in iso)]
    return lines
