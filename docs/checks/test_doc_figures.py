"""Figures that README.md and docs/*.md give beside the command that prints them (issue 20).

``FIGURES``: a figure in a sentence. A row names the page, words of the page that hold the figure
(compared with the page's whitespace folded, so a reflowed line still matches), the figure as the
page writes it, the command the page names beside it, and where that command's output prints it (a
regex; its group is the value). ``TABLES``: a table of a page against a table the command prints,
cell by cell, through the rows and columns that the row lists (doc label -> printed label).

The test checks that the page still holds the words and still names the command, runs the command
once as the page writes it (in a temporary folder that sees the checkout's ``configs/`` and
``bench/``, so that what it writes lands there), and compares each printed value rounded as the
page rounds it. Only deterministic figures are here (no timings); a command of more than ~10 s is
in the slow tier. docs/checks/test_docs_examples.py's ``FIGURES`` holds the figures of the pages' code
blocks and docs/checks/test_validate_figures.py those of ``python -m sim.validate``.
"""

from __future__ import annotations

import dataclasses
import math
import os
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@dataclasses.dataclass(frozen=True)
class Figure:
    page: str
    words: str  # of the page, holding the figure
    figure: str  # as the page writes it
    command: str  # as the page names it
    printed: str  # regex of what the command prints (stdout, then stderr); group 1 is the value
    scale: float = 1.0  # the page's unit per the printed one (1e-3: N printed, kN written)


@dataclasses.dataclass(frozen=True)
class Table:
    page: str
    doc_after: str  # the page's table is the first one after the first line holding this
    command: str
    printed_after: str  # the printed table is the first one after the first printed line holding this
    rows: dict[str, str]  # the page's row label -> the printed row label
    columns: dict[str, str]  # the page's column -> the printed column
    key_columns: int = 1  # a row's label: its first cells, joined by " / " (a table with a row per pair)


# -- the commands ----------------------------------------------------------------------------------
_PAPER_ALL = "python -m sim.run --ctrl all --config configs/paper.yaml"
_DEFAULT_ALL = "python -m sim.run --ctrl all"
_COMPARE = "python -m sim.compare"
# docs/nn.md: the bus's networks, trained on the bus, against the quarter bus's weights (issue 21)
_BUS_COMPARES = {(vehicle, road): f"python -m sim.compare --vehicle {vehicle} --road {road} --no-robustness"
                 for vehicle in ("half_bus", "full_bus") for road in ("bump", "pothole", "iso")}
_STIFF_PD = ("python -m sim.run --ctrl pd --set controllers.pd.kp=20000000.0 --set controllers.pd.kd=2000000.0 "
             "--set actuator.force_limit_n=null --set simulation.timestep_s=0.0001 --set "
             "simulation.control_period_s=0.0001 --duration 1")
_RISE_10_MS = "python -m sim.run --ctrl passive --set roads.step.rise_time_s=0.01"
_RISE_50_MS = "python -m sim.run --ctrl passive --set roads.step.rise_time_s=0.05"
_BUS_POTHOLE = "python -m sim.run --vehicle full_bus --ctrl pid --road pothole"
_ROLL_PASSIVE = "python -m sim.run --vehicle full_bus --ctrl passive --road pothole --config configs/paper.yaml"
_ROLL_PD = "python -m sim.run --vehicle full_bus --ctrl pd --road pothole --config configs/paper.yaml"
_NN_10_KN = "python -m sim.run --ctrl nn --config configs/paper.yaml --set controllers.nn.force_scale_n=10000.0"
_SEATS_SKYHOOK = "python -m sim.run --vehicle full_bus --ctrl skyhook --road iso --duration 60"
_SEATS_PASSIVE = "python -m sim.run --vehicle full_bus --ctrl passive --road iso --duration 60"
_LYAPUNOV = "python -m sim.lyapunov"
_FREQUENCY = "python -m sim.frequency --ctrl passive,skyhook,lqr,pd"
_BUS_FREQUENCY = "python -m sim.frequency --vehicle full_bus --ctrl passive,skyhook,pid,lqr,full_lqr,modal_skyhook --points 100"
_HOLDING = "python bench/holding_force.py"
_REALISTIC_PASSIVE = "python -m sim.run --ctrl passive --config configs/realistic.yaml"
_REALISTIC_PD = "python -m sim.run --ctrl pd --config configs/realistic.yaml"
_REALISTIC_C1 = "python -m sim.run --ctrl passive --config configs/realistic.yaml --set plant.c1=1350"
_PAPER_PASSIVE = "python -m sim.run --ctrl passive --config configs/paper.yaml"
_LIFTOFF_MECHANISMS = "python -m sim.analysis.liftoff_mechanisms"
_BUS_POTHOLE_PASSIVE = "python -m sim.run --vehicle full_bus --ctrl passive --road pothole"
_MPC_COMPARE = "python -m sim.analysis.mpc_compare"  # docs/robust.md: 36 episodes, ~20 s
_FULL_MPC_COMPARE = "python -m sim.analysis.full_mpc_compare"  # docs/robust.md: 6 half-bus episodes, ~6 s
_EXACT_SEATS_D = ("python -c \"from sim.config import load_config; from sim.analysis.stationary import exact_seat_rms; "
                  "print(exact_seat_rms(load_config(None, ['run.vehicle=full_bus', 'simulation.duration_s=60', "
                  "'roads.iso.road_class=D', 'roads.iso.speed_m_s=10'])))\"")
_EXACT_SEATS_600 = ("python -c \"from sim.config import load_config; from sim.analysis.stationary import exact_seat_rms; "
                    "print(exact_seat_rms(load_config(None, ['run.vehicle=full_bus', 'simulation.duration_s=600'])))\"")
_BUS_MODES = ("python -c \"from sim.config import load_config; from sim.suite.vehicles import bus_parameters; "
              "from models.vehicle import from_bus; from sim.analysis import reference as ref, frequency as fr; "
              "print(fr.modes_of(ref.state_matrices(from_bus(bus_parameters(load_config(None, "
              "['run.vehicle=full_bus']))))[0])[:3])\"")
_EXACT_CORNERS = ("python -c \"from sim.config import load_config; from sim.analysis.stationary import exact_corner_rms; \\\n"
                  "print(exact_corner_rms(load_config(None, ['run.vehicle=full_bus', 'simulation.duration_s=600']), "
                  "controller='passive'))\"")
_EVALUATE = "python -m sim.envs.evaluate"
# docs/rl.md: the bus's whole-vehicle policies (rl_coupled) on the cost they were trained on
_EVALUATE_BUS = {v: f"python -m sim.envs.evaluate --vehicle {v} --ctrl passive skyhook lqr full_lqr rl rl_coupled"
                 for v in ("half_bus", "full_bus")}
_EVALUATE_BUS_ROBUST = {v: f"python -m sim.envs.evaluate --vehicle {v} --ctrl hinf h2 mpc full_mpc"
                        for v in ("half_bus", "full_bus")}  # docs/rl.md: 45 s and 90 s of CPU
_VALIDATE_QUARTER_FULL = "python -m sim.validate --vehicle quarter_bus --full"
_RL_SWEEP = "python -m sim.batch configs/sweeps/rl.yaml"
# issue 24: the spring and damper each controller adds, per vehicle and road (sim.analysis.effective)
_EFFECTIVE = {(v, r): f"python -m sim.analysis.effective --vehicle {v} --road {r}"
              for v in ("quarter_bus", "full_bus") for r in ("step", "bump", "iso")}
_P_HOLD = "python -m sim.run --ctrl passive --road step --set plant.k1=206143.0 --set plant.c1=286.9285"
# issue 24: the nn against its counterparts at an equal budget (sim.analysis.budget), the input set and the teacher
# with seeds (bench/nn_variants.py), the choices table's rows of both (bench/nn_choices.py)
_BUDGET = {("quarter_bus", r): f"python -m sim.analysis.budget --road {r}" for r in ("step", "bump", "iso")}
_BUDGET |= {("full_bus", r): f"python -m sim.analysis.budget --vehicle full_bus --road {r}" for r in ("step", "bump", "iso")}
_VARIANTS = "python bench/nn_variants.py"
_CHOICES = "python bench/nn_choices.py"
_COMFORT_BUMP = "python -m sim.run --ctrl nn --config configs/nn_comfort.yaml --road bump"  # the shipped seed
_COMFORT = "python bench/nn_comfort.py"  # the network trained on the comfort objective directly, 5 seeds x 2
# issue 24: the bus's shipped networks on both objectives (~9 s of CPU a vehicle: 21 bus runs of 5 s)
_BUS_OBJECTIVES = {v: f"python -m sim.analysis.bus_objectives --vehicle {v}" for v in ("half_bus", "full_bus")}
_BUS_OBJECTIVES_ROWS = ("nn (nn_{v}.pt: FEL, P teacher, learning on line)",
                        "comfort-trained nn (nn_comfort_{v}.pt, frozen, P term beside)", "p", "pd", "pid", "passive",
                        "full_lqr")
_COMFORT_ROWS = ("comfort-trained nn, P term beside (Fig. 3), frozen", "comfort-trained nn, no P term, frozen",
                 "comfort-trained nn, no P term, no travel barrier, frozen", "shipped nn (FEL, P teacher, learning on line)", "skyhook", "lqr", "passive")
_PD_TENTH = "python -m sim.run --ctrl pd --road bump --set controllers.pd.kp=12614.3 --set controllers.pd.kd=28345.2"
_SEMI_ACTIVE_PD = ("python -c \"from sim.analysis import nonlinear_validation as v; from sim.config import load_config; "
                   "print(v.case(load_config('configs/paper.yaml'), 'step', 'pd', 'semi-active damper').relative_error)\"")

# docs/design.md (issue 22): the design study of the quarter bus on ISO C (3-4 min: its search and MuJoCo
# verification) and the invariant point (~2 s)
_DESIGN = "python -m sim.design configs/design/quarter_iso_c.yaml"
_INVARIANT = "python -m sim.design.invariant"
_BUS_LQ = "python -m sim.design.bus_lq_table"  # ~20 s of CPU: four DAREs of 308 to 508 states
_BUS_LQ_60 = "python -m sim.design.bus_lq_table --speed 60"  # ~6 s of CPU
_BUS_LQ_FULL = "python -m sim.design.bus_lq_table --vehicle full_bus"  # ~18 s of CPU: a DARE of 614 states
_BUS_LQ_FULL_60 = "python -m sim.design.bus_lq_table --vehicle full_bus --speed 60"  # ~4 s of CPU
_BUDGETS = "python -m sim.design.budgets"  # ~40 s
_BUDGETS_README = "python -m sim.design.budgets --readme"  # ~90 s: the full bus's grids
_STATIONARY_SAMPLED = "python -m sim.analysis.stationary_sampled"  # ~5 s of CPU: 7 controllers, two loops each
_START_TRANSIENT = "python bench/start_transient.py --set controllers.skyhook.c_sky=1000000"  # ~10 s: 3 full-bus runs
_BUDGETS_FULL_SAMPLED_SKYHOOK = "python -m sim.design.budgets --vehicle full_bus --sampled --families skyhook"  # ~10 s
_BUDGETS_FULL = "python -m sim.design.budgets --vehicle full_bus"  # ~30 s of CPU: 4 569 designs x 3 speeds
_BUDGETS_HALF = "python -m sim.design.budgets --vehicle half_bus"  # ~9 s of CPU
_BUDGETS_FULL_SIMULATE = "python -m sim.design.budgets --vehicle full_bus --simulate"  # ~100 s: 27 runs of 60 s
_BUDGETS_SIMULATE = "python -m sim.design.budgets --simulate"  # ~50 s: the quarter bus's 21 runs of 60 s
# the NN on the nine roads (issue 22): ~50 s of CPU (quarter: 27 compiled runs of 60 s, ~15 s, and the grids on
# three speeds), 58-79 s (full bus: 27 copies batched in one compiled call, and its grids), 34 s (half bus, the same);
# each 15-30 s more with the lowest designs simulated (54, 91 and 54 s in all)
_NN_ROADS = {v: f"python -m sim.design.budgets{'' if v == 'quarter_bus' else ' --vehicle ' + v} --simulate --nine-roads"
             for v in ("quarter_bus", "half_bus", "full_bus")}
# the rows of each road's lowest design simulated (road / family / objective): the LQR's but the half bus's D 10 full_lqr
_NN_LOWEST_ROWS = {v: tuple(f"{road} / {'full_lqr' if (v, road) == ('half_bus', 'D 10 m/s') else 'lqr'} / `{o}`"
                            for road in ("B 10 m/s", "B 20 m/s", "B 30 m/s", "C 10 m/s", "C 20 m/s", "C 30 m/s", "D 10 m/s")
                            for o in ("wk_rms_body_acc_m_s2", "rms_suspension_travel_m"))
                   for v in ("quarter_bus", "half_bus", "full_bus")}
_BUS_BUDGET_FAMILIES = ("passive", "skyhook", "hybrid", "pd", "pid", "lqr", "full_lqr", "modal_skyhook")
_BUDGET_ROADS = tuple(f"{c} {v} m/s" for c in "BCD" for v in (10, 20, 30))
_DESIGN_FAMILIES = ("passive", "skyhook", "groundhook", "hybrid", "pd", "pid", "lqr")
_DESIGN_FULL = "python -m sim.design configs/design/full_iso_c.yaml"  # ~4 min
_DESIGN_POWER = "python -m sim.design configs/design/quarter_power.yaml"  # ~1 min: 9 points x 3 x 60 s
_DESIGN_FULL_POWER = "python -m sim.design configs/design/full_power.yaml"  # ~2 min: 12 full-bus points x 3 x 60 s
_DESIGN_ROBUST = "python -m sim.design configs/design/quarter_robust.yaml"  # ~1.5 min: 120 hinf syntheses
_DESIGN_BUMP = "python -m sim.design configs/design/quarter_bump.yaml"  # ~1-2.5 min: 300 designs x 2 simulated roads
_DESIGN_SEMI = "python -m sim.design configs/design/quarter_semi_active.yaml"  # ~2-4 min: 32 designs x 3 x 60 s
_DESIGN_MPC = "python -m sim.design configs/design/quarter_mpc.yaml"  # ~14 s of CPU: 48 designs x 2.5 s of the bump
_DESIGN_FULL_MPC = "python -m sim.design configs/design/half_mpc.yaml"  # ~30 s of CPU: 48 half-bus designs x 2.5 s
_DESIGN_PREVIEW = "python -m sim.design configs/design/quarter_preview.yaml"  # ~25 s of CPU: 400 designs, 3 x 3 x 30 s
_PREVIEW_LIMIT = "python -m sim.design.preview"  # ~4 s: discrete Lyapunov equations of up to 304 states
_PREVIEW_BUS = "python -m sim.analysis.preview_bus"  # ~10 s of CPU: twelve full-bus 60-s roads' line sums
_DESIGN_FULL_PREVIEW = "python -m sim.design configs/design/full_preview.yaml"  # minutes: 600 designs, 9 x 60 s
_DESIGN_ONOFF = "python -m sim.design configs/design/quarter_onoff.yaml"  # ~20 s of CPU: 18 runs of 30 s
_DESIGN_NONLINEAR = "python -m sim.design configs/design/quarter_nonlinear.yaml"  # ~10 s of CPU: 14 runs of 20 s
# ISO D at 20 m/s on the linear plant: the twin of quarter_nonlinear_d.yaml (~74 s of CPU: not checked), ~6 s of CPU
_DESIGN_NONLINEAR_D_LINEAR = "python -m sim.design configs/design/quarter_nonlinear_d_linear.yaml"
_DESIGN_FULL_FAMILIES = ("passive", "skyhook", "pd", "pid", "lqr", "full_lqr")
_DESIGN_OBJECTIVES = ("`wk_rms_body_acc_m_s2`", "`rms_suspension_travel_m`", "`rms_tyre_load_ratio`", "`rms_force_n`")
_DESIGN_ALL_OBJECTIVES = tuple(o.strip("`") for o in _DESIGN_OBJECTIVES)
_NN_ROADS_COLUMNS = tuple(f"{who} `{o}`" for who in ("nn", "pid") for o in _DESIGN_ALL_OBJECTIVES)
_DESIGN_BUDGETS = ("at passive travel", "RMS force <= 1 kN", "RMS force <= 2 kN", "RMS force <= 5 kN")
_FULL_PREVIEW_FAMILIES = ("lqr", "preview_lqr", "preview_lqr_wheelbase")
_INVARIANT_COLUMNS = ("c2 = 0: abs(Y1''/W), s^-2", "c2 = 15020: abs(Y1''/W)", "/ passive's - 1")

# docs/robust.md (issue 23): each designed controller's exact stability on the robustness sweeps' plants
_ROBUST_STABILITY = "python -m sim.analysis.robust_stability"
_ROBUST_STABILITY_BUS = "python -m sim.analysis.robust_stability --sweep configs/sweeps/bus-robustness.yaml"
_ROBUST_ROWS = ("passive", "p", "pi", "pd", "pid", "skyhook", "groundhook", "hybrid", "lqr",
                *(f"{c} {p}" for c in ("hinf", "h2") for p in ("comfort", "balanced", "road_holding")),
                *(f"{c} robust_{p}" for c in ("hinf", "h2") for p in ("comfort", "balanced", "road_holding")))
_ROBUST_ROWS_BUS = (*_ROBUST_ROWS[:9], "modal_skyhook", "roll_skyhook", "full_lqr", *_ROBUST_ROWS[9:])
_ROBUST_PRICE = "python -m sim.analysis.robust_price"  # docs/robust.md: 26 runs, ~15 s
_ROBUST_PRICE_BUS = "python -m sim.analysis.robust_price --vehicle full_bus"  # docs/robust.md: 28 runs, ~15 s CPU
_ROBUST_PRICE_ROWS = ("lqr", *(f"hinf {p}" for p in ("comfort", "balanced", "road_holding", "robust_comfort",
                                                     "robust_balanced", "robust_road_holding")),
                      *(f"h2 {p}" for p in ("comfort", "balanced", "road_holding", "robust_comfort",
                                            "robust_balanced", "robust_road_holding")))
_ROBUST_PRICE_BUS_ROWS = (_ROBUST_PRICE_ROWS[0], "full_lqr", *_ROBUST_PRICE_ROWS[1:])
_ROBUST_COLUMNS = ("stable plants", "largest spectral radius", "on plant", "slowest decay, 1/s", "nominal plant's, 1/s")

# the commands of more than ~10 s here (the others start Python and run one short episode): run first, so that
# pytest-xdist starts them on every core at once
SLOW = {_SEATS_SKYHOOK, _SEATS_PASSIVE, _PAPER_ALL, _DEFAULT_ALL, _COMPARE, _SEMI_ACTIVE_PD, _LYAPUNOV, _FREQUENCY, _BUS_FREQUENCY,
        *_BUS_COMPARES.values(),
        *(c for key, c in _EFFECTIVE.items() if key != ("quarter_bus", "bump"))}  # the quarter bus's bump: ~5 s
# a command that ends with another exit code than 0, by design (its one stderr line says why)
EXIT = {_PAPER_ALL: 1, _NN_10_KN: 1}
SLOW |= {_MPC_COMPARE, _ROBUST_STABILITY, _ROBUST_STABILITY_BUS, _ROBUST_PRICE, _ROBUST_PRICE_BUS}
SLOW |= {*_EVALUATE_BUS.values(), *_EVALUATE_BUS_ROBUST.values()}  # ~1.5 min of CPU each: 60-s ISO episodes of the bus
SLOW |= {_EVALUATE, _VALIDATE_QUARTER_FULL, _RL_SWEEP}  # the figure audit's: 25 s, ~30 s and ~20 s of CPU
SLOW |= {_DESIGN_ROBUST, _DESIGN_MPC, _DESIGN_FULL_MPC, _DESIGN_PREVIEW, _DESIGN_ONOFF, _DESIGN_NONLINEAR}
SLOW |= {_PREVIEW_BUS, _DESIGN_FULL_PREVIEW}  # the preview LQR on the bus: ~10 s, and the full bus's study
SLOW |= {_DESIGN, _DESIGN_FULL, _DESIGN_POWER, _DESIGN_FULL_POWER, _DESIGN_BUMP, _DESIGN_SEMI, _BUDGETS, _BUDGETS_README}  # sim.design's study and its budgets: minutes
SLOW |= {_BUDGETS_FULL, _BUDGETS_HALF, _BUDGETS_FULL_SIMULATE, _BUDGETS_SIMULATE, *_NN_ROADS.values()}  # the full bus's nine-road grids; the NN and the grids' bests simulated
SLOW |= {*_BUDGET.values(), _VARIANTS, _CHOICES}  # 1-2 min each: scans of ~60 runs per row; 17 and 12 trainings
SLOW |= {_BUS_LQ, _BUS_LQ_FULL}  # ~20 s of CPU each
SLOW |= {_START_TRANSIENT}  # ~10 s of CPU: three 60-s full-bus runs beside their synthesised steady states
SLOW |= {_COMFORT}  # ~11 min of CPU on two processes: 14 off-line trainings of ~35 s and 60-s design runs
# pytest-timeout's limit (pyproject: 900 s, a hang guard) for a command that needs more on a shared machine: CI at
# 2b046e1 stopped nn_comfort's bench at 900 s, its last rows unprinted, while another job held one of the two cores
LONG = {_COMFORT: 2400}


def _metric(name: str) -> str:
    """The value of one metric in the table ``sim.run`` prints for one controller."""
    return r"\| " + re.escape(name) + r"\s+\|\s+([\d.,]+) \|"


def _cell(row: str, column: int) -> str:
    """Column ``column`` (0: the first after the label) of row ``row`` of a printed table."""
    return r"\| " + re.escape(row) + r"\s+\|" + r"[^\n]*?\|" * column + r"\s*([^|\n]+?)\s*\|"


_DEGREES_PER_RAD = 180.0 / math.pi
_SWEEP_COLUMNS = {"Wk RMS acc m/s2": 10, "RMS travel m": 11, "RMS Ft/static": 12}  # in sim.batch's printed tables


def _sweep(road: str, controller: str, column: str, part: int = 0) -> str:
    """Part ``part`` (0: the median, 1: the lowest, 2: the highest) of a cell "median [low, high]" of the table
    ``sim.batch`` prints for ``road``."""
    numbers = [r"[\d.,]+"] * 3
    numbers[part] = r"([\d.,]+)"
    return (r"### " + re.escape(road) + r" \([\s\S]*?^\| " + re.escape(controller) + r"\s+\|" +
            r"[^\n]*?\|" * _SWEEP_COLUMNS[column] + r"\s*{} \[{}, {}\]\s*\|".format(*numbers))


def _exact(name: str, key: str) -> str:
    """The value of ``key`` under ``name`` in the dict that ``sim.analysis.stationary`` returns, as printed."""
    return r"'" + re.escape(name) + r"': \{[^}]*?'" + re.escape(key) + r"': (?:np\.float64\()?([\d.e-]+)"


def _peak(controller: str, part: int) -> str:
    """Part ``part`` (0: the peak, 1: its frequency Hz, 2: the value at the passive body mode) of ``controller``'s
    row of the peak table ``sim.frequency`` prints."""
    numbers = [r"[\d.]+"] * 3
    numbers[part] = r"([\d.]+)"
    return r"\| " + re.escape(controller) + r" \| " + r" \| ".join(numbers) + r" \|"


def _mode(index: int, part: int) -> str:
    """Part ``part`` (0: frequency Hz, 1: damping ratio) of mode ``index`` of a printed list of (f, zeta) pairs."""
    number = r"(?:np\.float64\()?{}\)?"
    pair = r"\(" + number.format(r"[\d.e-]+") + ", " + number.format(r"[\d.e-]+") + r"\)"
    wanted = r"\(" + ", ".join(number.format(r"([\d.e-]+)" if i == part else r"[\d.e-]+") for i in range(2)) + r"\)"
    return r"^\[" + (pair + ", ") * index + wanted


FIGURES = (
    Figure("README.md", "3-sigma limits is 0.0304 m/s^2 for LQR", "0.0304", _DESIGN, r"^\| lqr \| (0\.\d+) \| 0\.\d+ \|"),
    Figure("README.md", "and 0.0583 for skyhook (within its range)", "0.0583", _DESIGN, r"^\| skyhook \| (0\.\d+) \| 0\.\d+ \|"),
    Figure("README.md", "against 1.517 for the paper's PID", "1.517", _DESIGN, r"^\| pid, the config's gains \| ([\d.]+) \|"),
    Figure("README.md", "and 0.6582 for the passive bus", "0.6582", _DESIGN, r"^\| passive bus \(Table 1\) \| ([\d.]+) \|"),
    # README.md: the full bus's nine-road table and the NN on its axes (issue 22)
    *(Figure("README.md", words, figure, _BUDGETS_FULL, _cell(f"C 20 m/s | {family}", column)) for words, figure, family, column in (
        ("on C at 20 m/s the per-corner LQR 0.0088", "0.0088", "lqr", 0),
        ("the whole-vehicle LQR 0.0106", "0.0106", "full_lqr", 0), ("modal skyhook 0.0143", "0.0143", "modal_skyhook", 0),
        ("skyhook 0.0151 (the skyhook-type", "0.0151", "skyhook", 0),
        ("modal skyhook leads there (0.115)", "0.115", "modal_skyhook", 3))),
    Figure("README.md", "1.465 +- 0.031 m/s^2 against the PID's exact", "1.465 +- 0.031", _BUDGETS_FULL_SIMULATE,
           r"^\| nn as shipped \(simulated\) \| ([\d.]+ \+- [\d.]+) \|"),
    Figure("README.md", "against the PID's exact 1.505", "1.505", _BUDGETS_FULL_SIMULATE, r"^\| paper's pid \(exact\) \| ([\d.]+) \|"),
    Figure("README.md", "where the LQR reaches 0.777 within the NN's travel", "0.777", _BUDGETS_FULL_SIMULATE,
           r"^\| lqr \| ([\d.]+) \| [\d.]+ \| [\d.]+ \|"),
    Figure("README.md", "within its travel on 7 of 7 roads with a feasible design", "7 of 7", _NN_ROADS["full_bus"],
           r"below the NN's interval at its travel on (\d+ of \d+) roads"),
    # each road's lowest design simulated: the roads that keep the verdict, the values inside their intervals
    *(Figure("docs/design.md", words, figure, _NN_ROADS[vehicle], printed)
      for vehicle, kept, end in (("quarter_bus", "6 of 7", ";"), ("half_bus", "7 of 7", ";"), ("full_bus", "7 of 7", ")"))
      for words, figure, printed in (
          (f"{vehicle.replace('_', ' ')}: {kept}{end}", kept, r"keeps the verdict on (\d+ of \d+) roads"),
          (("(" if vehicle == "quarter_bus" else "") + f"{vehicle.replace('_', ' ')}: 14 of 14{end}", "14 of 14",
           r"(\d+ of \d+) simulated values hold the sampled exact value"))),
    Figure("README.md", "--nine-roads`) the same: 7 of 7", "7 of 7", _NN_ROADS["half_bus"],
           r"below the NN's interval at its travel on (\d+ of \d+) roads"),
    Figure("README.md", "(C 20 m/s: 0.531 of the NN's Wk)", "0.531", _NN_ROADS["full_bus"],
           r"^\| C 20 m/s \| [\d.]+ \| [\d.]+ \|(?: [^|]+ \|){8} ([\d.]+) \|"),
    Figure("README.md", "`--sampled` gives skyhook 0.0128", "0.0128", _BUDGETS_FULL_SAMPLED_SKYHOOK,
           r"^\| C 20 m/s \| skyhook \| ([\d.]+) \|"),
    Figure("docs/design.md", "skyhook 0.01278 against 0.01509", "0.01278", _BUDGETS_FULL_SAMPLED_SKYHOOK,
           r"^\| C 20 m/s \| skyhook \| ([\d.]+) \|"),
    Figure("docs/design.md", "grid best at passive travel (3 x 60 s): 25 of 32", "25", _BUDGETS_FULL_SIMULATE,
           r"grid best at passive travel \(3 x 60 s\): (\d+) of 32 simulated values hold"),
    # docs/design.md: the half bus's LQ limit at 60 m/s (issue 22)
    Figure("docs/design.md", "`python -m sim.design.bus_lq_table --speed 60`, 1.02714", "1.02714", _BUS_LQ_60,
           r"^\| discrete LQR of the bus alone \| [\d.]+ \| ([\d.]+) \|"),
    Figure("docs/design.md", "at 60 m/s, m = 100, `full_lqr` is 1.08861 J*", "1.08861", _BUS_LQ_FULL_60,
           r"^\| full_lqr, independent tracks \| [\d.]+ \| ([\d.]+) \|"),
    # docs/design.md: the verification's start, measured (issue 22)
    Figure("docs/design.md", "(seed 0: -0.172 %, the rest", "-0.172", _START_TRANSIENT, r"^\| from 0 s \| ([+-][\d.]+) /"),
    Figure("docs/design.md", "from 2 s on it is the steady state to 0.001 %", "0.001", _START_TRANSIENT,
           r"^\| from 2 s \| \+?(-?[\d.]+) /"),
    Figure("docs/design.md", "its lines to 3.8e-09 of its RMS", "3.8e-09", _START_TRANSIENT, r"largest gap / RMS ([\d.e+-]+)"),
    Figure("docs/design.md", "holds all 36 simulated values", "36", _DESIGN_ROBUST,
           r"MuJoCo verification: (\d+) of 36 simulated values hold"),
    Figure("docs/design.md", "MuJoCo verification: 66 of 72 simulated values hold the exact value", "66", _DESIGN,
           r"MuJoCo verification: (\d+) of 72 simulated values"),
    Figure("docs/design.md", "MuJoCo verification: 61 of 72 simulated values hold the exact value of the sampled loop on", "61", _DESIGN_FULL,
           r"MuJoCo verification: (\d+) of 72 simulated values"),
    # the bus's LQ line (summary.md's "The line:" line): its points, feasible ones, front points below it, budgets
    Figure("docs/design.md", "`lq_front.csv`, 249 points, 201 of them feasible", "249", _DESIGN_FULL,
           r"^The line: (\d+) points, "),
    Figure("docs/design.md", "`lq_front.csv`, 249 points, 201 of them feasible", "201", _DESIGN_FULL,
           r"^The line: \d+ points, (\d+) feasible"),
    *(Figure("docs/design.md", words, count, _DESIGN_FULL, rf"^The line: .*\b{family} (\d+) of {total}\b")
      for words, count, family, total in (
          ("lies below it for skyhook 37 of 127", "37", "skyhook", 127),
          ("the retuned passive suspension 18 of 31", "18", "passive", 31),
          ("the per-corner `lqr` 23 of 103", "23", "lqr", 103), ("PD 28 of 101", "28", "pd", 101),
          ("PID 21 of 94", "21", "pid", 94), ("`full_lqr`'s own search 5 of 106", "5", "full_lqr", 106))),
    Figure("docs/design.md", "at the passive bus's travel (and at 2 or 5 kN) 0.01064", "0.01064", _DESIGN_FULL,
           r"^The line: .*at passive travel (\d+\.\d+)"),
    Figure("docs/design.md", "at the passive bus's travel (and at 2 or 5 kN) 0.01064", "0.01064", _DESIGN_FULL,
           r"^The line: .*at RMS force <= 2 kN (\d+\.\d+)"),
    Figure("docs/design.md", "at the passive bus's travel (and at 2 or 5 kN) 0.01064", "0.01064", _DESIGN_FULL,
           r"^The line: .*at RMS force <= 5 kN (\d+\.\d+)"),
    Figure("docs/design.md", "at no more than 1 kN RMS force 0.1070", "0.1070", _DESIGN_FULL,
           r"^The line: .*at RMS force <= 1 kN (\d+\.\d+)"),
    Figure("docs/design.md", "24 of 45 of all its simulated values hold", "24", _DESIGN_POWER,
           r"MuJoCo verification: (\d+) of 45 simulated values"),
    Figure("docs/design.md", "(53 of 60 of all its simulated values hold their sampled", "53", _DESIGN_FULL_POWER,
           r"MuJoCo verification: (\d+) of 60 simulated values"),
    # docs/beyond.md: the full bus's body transmissibility peaks per track
    Figure("docs/beyond.md", "left track gives a heave peak |Z/W| 8.591 at 0.8352 Hz", "8.591", _BUS_FREQUENCY,
           r"\| passive \| left \| ([\d.]+) \|"),
    Figure("docs/beyond.md", "a pitch peak 2957 mrad/m at 0.7022 Hz", "2957", _BUS_FREQUENCY,
           r"\| passive \| left \| [\d.]+ \| [\d.]+ \| ([\d.]+) \|"),
    Figure("docs/beyond.md", "and a roll peak 9357 mrad/m at 0.7717 Hz", "9357", _BUS_FREQUENCY,
           r"\| passive \| left \| [\d.]+ \| [\d.]+ \| [\d.]+ \| [\d.]+ \| ([\d.]+) \|"),
    Figure("docs/beyond.md", "full_lqr's are 0.5039, 77.98 and", "77.98", _BUS_FREQUENCY,
           r"\| full_lqr \| left \| [\d.]+ \| [\d.]+ \| ([\d.]+) \|"),
    # README.md and docs/beyond.md: the quarter bus's body transmissibility |Y1/W| at the passive body mode, and
    # each controller's own peak (sim.frequency's peak table: peak, at Hz, at the passive body mode)
    *(Figure(page, words, figure, _FREQUENCY, _peak(controller, part)) for page, words, figure, controller, part in (
        ("README.md", "24.34 at 0.8355 Hz", "24.34", "passive", 0), ("README.md", "24.34 at 0.8355 Hz", "0.8355", "passive", 1),
        ("README.md", "0.81 and 0.65", "0.81", "skyhook", 2), ("README.md", "0.81 and 0.65", "0.65", "lqr", 2),
        ("docs/beyond.md", "peak of 24.34 at 0.8355 Hz", "24.34", "passive", 0),
        ("docs/beyond.md", "0.836 Hz: 0.81 and 0.65", "0.81", "skyhook", 2),
        ("docs/beyond.md", "0.836 Hz: 0.81 and 0.65", "0.65", "lqr", 2),
        ("docs/beyond.md", "1.03 at 0.41 Hz", "1.03", "skyhook", 0), ("docs/beyond.md", "1.03 at 0.41 Hz", "0.41", "skyhook", 1),
        ("docs/beyond.md", "1.06 at 0.37 Hz", "1.06", "lqr", 0), ("docs/beyond.md", "1.06 at 0.37 Hz", "0.37", "lqr", 1))),
    # docs/nn.md: the overshoot that holding Y1 - Y2 costs, through the paper's unlimited actuator
    # docs/nn.md: the force that holds Y1 = Y2 on the step, from the two masses riding the tyre together
    Figure("docs/nn.md", "that peaks at **124 kN**", "124", _HOLDING, r"peak active force ([\d.]+) kN"),
    Figure("README.md", "needs about 124 kN at the step's rise", "124", _HOLDING, r"peak active force ([\d.]+) kN"),
    Figure("docs/nn.md", "(at t = 11 ms;", "11", _HOLDING, r"at t = ([\d.]+) ms"),
    Figure("docs/nn.md", "the tyre force then peaks at 140 kN", "140", _HOLDING, r"peak tyre force ([\d.]+) kN"),
    Figure("docs/nn.md", "on the 0.08 m bump it gives Wk RMS 0.5441 m/s²", "0.5441", _COMFORT_BUMP,
           _metric("Wk RMS acc m/s2")),
    Figure("docs/nn.md", "gives RMS travel 7.82 mm", "7.82", _PD_TENTH, _metric("RMS travel m"), 1e3),
    Figure("docs/nn.md", "and Wk RMS 0.850 m/s²", "0.850", _PD_TENTH, _metric("Wk RMS acc m/s2")),
    Figure("docs/nn.md", "holds the overshoot to **0.88 %**", "0.88", _STIFF_PD, _metric("overshoot %")),
    Figure("docs/nn.md", "a peak force of **123 kN**", "123", _STIFF_PD, _metric("peak |F| N"), 1e-3),
    Figure("docs/nn.md", "(settling 0 s;", "0", _STIFF_PD, _metric("settling s")),
    Figure("docs/nn.md", "peak body acceleration 49 m/s²", "49", _STIFF_PD, _metric("peak acc m/s2")),
    Figure("docs/nn.md", "Wk RMS 4.9 m/s²", "4.9", _STIFF_PD, _metric("Wk RMS acc m/s2")),
    Figure("docs/nn.md", "leave the road 6.6 % of the time", "6.6", _STIFF_PD, _metric("lift-off frac"), 100.0),
    # docs/controllers.md: the passive bus's peak tyre force against the step's rise time
    Figure("docs/controllers.md", "with 10 ms 225 kN", "225", _RISE_10_MS, _metric("peak tyre N"), 1e-3),
    Figure("docs/controllers.md", "with 50 ms 36 kN", "36", _RISE_50_MS, _metric("peak tyre N"), 1e-3),
    # docs/controllers.md: the 20 kN default
    Figure("docs/controllers.md", "saturate: overshoot 69.7 %, PD settles at 4.83 s", "69.7", _DEFAULT_ALL,
           _cell("pd", 3)),
    Figure("docs/controllers.md", "saturate: overshoot 69.7 %, PD settles at 4.83 s", "4.83", _DEFAULT_ALL,
           _cell("pd", 4)),
    # docs/nn.md: Table 2's plain step with the error in units of 10 kN (the run fails: its stderr line)
    Figure("docs/nn.md", "diverges too, later, at t = 0.506 s", "0.506", _NN_10_KN, r"diverged at t=(\S+) s"),
    # docs/bus.md: the largest roll of the validation's pothole, open loop and with decoupled PD
    Figure("docs/bus.md", "pothole (2.8e-3 rad open loop", "2.8e-3", _ROLL_PASSIVE, _metric("peak roll rad")),
    Figure("docs/bus.md", "6.4e-3 rad with decoupled PD", "6.4e-3", _ROLL_PD, _metric("peak roll rad")),
    # docs/bus.md: one decoupled-PID run on the pothole, the body's figures
    Figure("docs/bus.md", "RMS heave acceleration 0.3996 m/s^2", "0.3996", _BUS_POTHOLE, _metric("RMS heave acc m/s2")),
    Figure("docs/bus.md", "peak pitch 0.001341 rad", "0.001341", _BUS_POTHOLE, _metric("peak pitch rad")),
    Figure("docs/bus.md", "peak roll 0.005058 rad", "0.005058", _BUS_POTHOLE, _metric("peak roll rad")),
    Figure("docs/bus.md", "peak roll acceleration 1.854 rad/s^2", "1.854", _BUS_POTHOLE, _metric("peak roll acc rad/s2")),
    # README.md: the seats' Wk RMS on the two-track ISO road, 60 s (the seat table's fourth column)
    *(Figure("README.md", words, figure, _SEATS_SKYHOOK, _cell(seat, 2)) for words, figure, seat in (
        ("gives Wk RMS 0.176 m/s^2 at the driver", "0.176", "driver"), ("0.150 in the front row", "0.150", "front_left"),
        ("0.104 in the middle", "0.104", "middle_left"), ("0.166 at the rear", "0.166", "rear_left"))),
    *(Figure("README.md", "--duration 60`: 0.701, 0.588, 0.352, 0.531, and on the right 0.37 in the middle, 0.56 at",
             figure, _SEATS_PASSIVE, _cell(seat, 2)) for figure, seat in (
        ("0.701", "driver"), ("0.588", "front_left"), ("0.352", "middle_left"), ("0.531", "rear_left"),
        ("0.37", "middle_right"), ("0.56", "rear_right"))),
    # docs/semiactive.md: PD through the semi-active damper against the independent reference, 5 s
    Figure("docs/semiactive.md", "measured 1.2e-5 and 1.7e-5 over 5 s", "1.7e-5", _SEMI_ACTIVE_PD, r"^(\S+)$"),
    # docs/nonlinear.md: the realistic plant on the step, passive and PD; the paper's linear tyre's push and flight
    Figure("docs/nonlinear.md", "peak |Y1-Y2| 0.0995 m, airborne", "0.0995", _REALISTIC_PASSIVE, _metric("peak |Y1-Y2| m")),
    Figure("docs/nonlinear.md", "airborne 0.012 s in 1 flight", "0.012", _REALISTIC_PASSIVE, _metric("airborne s")),
    Figure("docs/nonlinear.md", "airborne 0.012 s in 1 flight", "1", _REALISTIC_PASSIVE, _metric("flights")),
    Figure("docs/nonlinear.md", "in 1 flight, 2 stop hits", "2", _REALISTIC_PASSIVE, _metric("stop hits")),
    Figure("docs/nonlinear.md", "peak stop force 30 810 N", "30 810", _REALISTIC_PASSIVE, _metric("peak stop N")),
    Figure("docs/nonlinear.md", "peak 0.08682 m, no flight", "0.08682", _REALISTIC_PD, _metric("peak |Y1-Y2| m")),
    Figure("docs/nonlinear.md", "no flight, 1 stop hit, 5 460 N", "1", _REALISTIC_PD, _metric("stop hits")),
    Figure("docs/nonlinear.md", "no flight, 1 stop hit, 5 460 N", "5 460", _REALISTIC_PD, _metric("peak stop N")),
    Figure("docs/nonlinear.md", "(no flight, 1 hit at 24 347 N, 96.8 mm;", "1", _REALISTIC_C1, _metric("stop hits")),
    Figure("docs/nonlinear.md", "(no flight, 1 hit at 24 347 N, 96.8 mm;", "24 347", _REALISTIC_C1, _metric("peak stop N")),
    Figure("docs/nonlinear.md", "(no flight, 1 hit at 24 347 N, 96.8 mm;", "96.8", _REALISTIC_C1,
           _metric("peak |Y1-Y2| m"), 1e3),
    Figure("docs/nonlinear.md", "peak tyre 106 432 N, airborne 0.011 s", "106 432", _PAPER_PASSIVE, _metric("peak tyre N")),
    Figure("docs/nonlinear.md", "peak tyre 106 432 N, airborne 0.011 s", "0.011", _PAPER_PASSIVE, _metric("airborne s")),
    # docs/nonlinear.md: MuJoCo's three one-sided tyres against the event-located reference
    *(Figure("docs/nonlinear.md", words, figure, _LIFTOFF_MECHANISMS, rf"^{name}\s+(\S+)$") for words, figure, name in (
        ("still pulls in flight) | 3.20e-03 |", "3.20e-03", "deadband"),
        ("(MuJoCo's smallest) | 4.73e-05 |", "4.73e-05", "contact"),
        ("to its spring-damper T (used) | 1.21e-05 |", "1.21e-05", "actuator"))),
    # docs/render.md: the pothole's peak roll, decoupled PID and passive, in degrees
    Figure("docs/render.md", "at most 0.29 deg with decoupled PID", "0.29", _BUS_POTHOLE, _metric("peak roll rad"),
           _DEGREES_PER_RAD),
    Figure("docs/render.md", "(0.16 deg passive", "0.16", _BUS_POTHOLE_PASSIVE, _metric("peak roll rad"), _DEGREES_PER_RAD),
    # docs/ride.md: the exact (seed-free) passive seats on ISO D at 10 m/s, the bus's body modes, the exact corners
    Figure("docs/ride.md", "on ISO D at 10 m/s 1.150 against 0.187", "1.150", _EXACT_SEATS_D, _exact("driver", "expected_wk_rms_m_s2")),
    Figure("docs/ride.md", "on ISO D at 10 m/s 1.150 against 0.187", "0.187", _EXACT_SEATS_D,
           _exact("middle_left", "expected_wk_rms_m_s2")),
    *(Figure("docs/ride.md", "(0.836 Hz; pitch 0.70 Hz, roll 0.77 Hz, each damped about 2 %", figure, _BUS_MODES,
             _mode(index, 0)) for index, figure in enumerate(("0.70", "0.77", "0.836"))),
    *(Figure("docs/ride.md", "each damped about 2 %", "2", _BUS_MODES, _mode(index, 1), 100.0) for index in range(3)),
    *(Figure("docs/ride.md", "travel fl 46.4, fr 47.0, rl 37.4, rr 36.9 mm; tyre load ratio 0.226, 0.227, 0.211, 0.211",
             figure, _EXACT_CORNERS, _exact(corner, metric), scale)
      for corner, figures in (("fl", ("46.4", "0.226")), ("fr", ("47.0", "0.227")), ("rl", ("37.4", "0.211")),
                              ("rr", ("36.9", "0.211")))
      for figure, metric, scale in zip(figures, ("rms_suspension_travel_m", "rms_tyre_load_ratio"), (1e3, 1.0))),
    # docs/ride.md: the generator's exact passive seat values on the 600-s road of seed 0, unweighted / Wk
    *(Figure("docs/ride.md", "passive 600 s: driver 1.632 / 0.779, front row 1.384 / 0.663 and 1.396 / 0.669, middle "
             "0.916 / 0.444 and 0.920 / 0.446, rear 1.314 / 0.630 and 1.302 / 0.625", figure, _EXACT_SEATS_600,
             _exact(seat, key))
      for seat, figures in (("driver", ("1.632", "0.779")), ("front_left", ("1.384", "0.663")),
                            ("front_right", ("1.396", "0.669")), ("middle_left", ("0.916", "0.444")),
                            ("middle_right", ("0.920", "0.446")), ("rear_left", ("1.314", "0.630")),
                            ("rear_right", ("1.302", "0.625")))
      for figure, key in zip(figures, ("rms_m_s2", "wk_rms_m_s2"))),
    # docs/ride.md: the passive seats' total value against their Wk RMS, and the We-weighted pitch and roll (ISO C, 60 s)
    Figure("docs/ride.md", "(0.387 against 0.352 m/s^2 on the left)", "0.387", _SEATS_PASSIVE, _cell("middle_left", 4)),
    Figure("docs/ride.md", "(0.387 against 0.352 m/s^2 on the left)", "0.352", _SEATS_PASSIVE, _cell("middle_left", 2)),
    Figure("docs/ride.md", "the driver's 2.6 % (0.719 against 0.701)", "0.719", _SEATS_PASSIVE, _cell("driver", 4)),
    Figure("docs/ride.md", "the driver's 2.6 % (0.719 against 0.701)", "0.701", _SEATS_PASSIVE, _cell("driver", 2)),
    Figure("docs/ride.md", "We RMS pitch 0.195 and roll 0.223 rad/s^2", "0.195", _SEATS_PASSIVE,
           r"We RMS pitch acc ([\d.]+) rad/s2"),
    Figure("docs/ride.md", "We RMS pitch 0.195 and roll 0.223 rad/s^2", "0.223", _SEATS_PASSIVE,
           r"We RMS roll acc ([\d.]+) rad/s2"),
    # docs/rl.md: the five controllers on perturbed plants, median [range] over the sweep's 22 plants
    *(Figure("docs/rl.md", words, figure, _RL_SWEEP, _sweep(road, controller, column, part), scale)
      for words, column, scale, cells in (
          ("step: skyhook 0.215 [0.168, 0.287], rl 0.220 [0.166, 0.303], lqr 0.222 [0.176, 0.290]; bump: rl 0.147 "
           "[0.107, 0.212], lqr 0.164 [0.130, 0.218], skyhook 0.180 [0.138, 0.245].", "Wk RMS acc m/s2", 1.0,
           (("step", "skyhook", ("0.215", "0.168", "0.287")), ("step", "rl", ("0.220", "0.166", "0.303")),
            ("step", "lqr", ("0.222", "0.176", "0.290")), ("bump", "rl", ("0.147", "0.107", "0.212")),
            ("bump", "lqr", ("0.164", "0.130", "0.218")), ("bump", "skyhook", ("0.180", "0.138", "0.245")))),
          ("RMS Ft/static: step: lqr 0.165, rl 0.166, skyhook 0.167; bump: skyhook 0.0281, lqr 0.0291, rl 0.0293.",
           "RMS Ft/static", 1.0,
           (("step", "lqr", ("0.165",)), ("step", "rl", ("0.166",)), ("step", "skyhook", ("0.167",)),
            ("bump", "skyhook", ("0.0281",)), ("bump", "lqr", ("0.0291",)), ("bump", "rl", ("0.0293",)))),
          ("RMS travel, mm: step: skyhook 19.5, lqr 20.5, rl 21.3; bump: lqr and skyhook 12.5, rl 13.8.", "RMS travel m",
           1e3,
           (("step", "skyhook", ("19.5",)), ("step", "lqr", ("20.5",)), ("step", "rl", ("21.3",)),
            ("bump", "lqr", ("12.5",)), ("bump", "skyhook", ("12.5",)), ("bump", "rl", ("13.8",)))))
      for road, controller, figures in cells for part, figure in enumerate(figures)),
    # docs/rl.md: the cost the policy was trained on, a row per scenario, a column per controller
    *(Figure("docs/rl.md", f"| {scenario} | " + " | ".join(row) + " |", figure.strip("*"), _EVALUATE,
             r"^\| " + re.escape(printed) + r" \| " + controller + r" \| ([\d.]+) \|")
      for scenario, printed, row in (
          ("step 0.1 m", "step 0.1 m", ("6.225", "0.903", "**0.874**", "1.158", "0.887", "1.031", "8.492", "0.940")),
          ("bump 0.08 m, 10 m/s", "bump 0.08 m, 10 m/s",
           ("2.212", "0.256", "**0.240**", "0.630", "0.268", "**0.240**", "14.435", "0.248")),
          ("ISO C, 20 m/s", "ISO C, 20 m/s (seed 0, 60 s)",
           ("3.422", "0.496", "**0.478**", "0.640", "0.491", "**0.478**", "9.048", "0.515")),
          ("ISO D, 10 m/s", "ISO D, 10 m/s (seed 0, 60 s)",
           ("8.961", "0.930", "**0.898**", "1.188", "0.918", "**0.898**", "18.520", "0.963")))
      for controller, figure in zip(("passive", "skyhook", "lqr", "hinf", "h2", "mpc", "nn", "rl"), row)),
    *(Figure("docs/rl.md", f"| {label} | {scenario} | " + " | ".join(row) + " |", figure.strip("*"),
             _EVALUATE_BUS[vehicle],
             r"^\| " + re.escape(printed) + r" \| " + controller + r" \| ([\d.]+) \|")
      for vehicle, label, rows in (
          ("half_bus", "half bus", (
              ("step 0.1 m", "step 0.1 m", ("5.214", "0.928", "0.880", "**0.869**", "0.964", "1.352")),
              ("hump 0.08 m, 10 m/s", "hump 0.08 m, 10 m/s", ("1.412", "0.244", "**0.226**", "0.234", "0.235", "0.375")),
              ("pothole 0.05 m left, 10 m/s", "pothole 0.05 m left, 10 m/s",
               ("0.301", "0.244", "0.233", "**0.229**", "0.241", "0.448")),
              ("ISO C, 20 m/s", "ISO C, 20 m/s (seed 0, 60 s)", ("3.561", "0.487", "**0.466**", "0.467", "0.502", "0.684")),
              ("ISO D, 10 m/s", "ISO D, 10 m/s (seed 0, 60 s)", ("6.261", "0.950", "0.899", "**0.887**", "0.979", "1.053")))),
          ("full_bus", "full bus", (
              ("step 0.1 m", "step 0.1 m", ("5.214", "0.928", "0.880", "**0.869**", "0.964", "1.994")),
              ("hump 0.08 m, 10 m/s", "hump 0.08 m, 10 m/s", ("1.412", "0.244", "**0.226**", "0.234", "0.235", "0.703")),
              ("pothole 0.05 m left, 10 m/s", "pothole 0.05 m left, 10 m/s",
               ("0.135", "0.120", "0.112", "**0.107**", "0.118", "0.532")),
              ("ISO C, 20 m/s", "ISO C, 20 m/s (seed 0, 60 s)", ("3.187", "0.478", "**0.455**", "0.472", "0.494", "0.910")),
              ("ISO D, 10 m/s", "ISO D, 10 m/s (seed 0, 60 s)", ("6.072", "0.922", "**0.867**", "0.976", "0.938", "1.327")))))
      for scenario, printed, row in rows
      for controller, figure in zip(("passive", "skyhook", "lqr", "full_lqr", "rl", "rl_coupled"), row)),
    # docs/rl.md: the robust and predictive controllers on the bus's environments' cost (issue 23)
    *(Figure("docs/rl.md", f"| {label} | {scenario} | " + " | ".join(row) + " |", figure.strip("*"),
             _EVALUATE_BUS_ROBUST[vehicle],
             r"^\| " + re.escape(printed) + r" \| " + controller + r" \| ([\d.]+) \|")
      for vehicle, label, rows in (
          ("half_bus", "half bus", (
              ("step 0.1 m", "step 0.1 m", ("1.086", "**0.864**", "1.004", "1.040")),
              ("hump 0.08 m, 10 m/s", "hump 0.08 m, 10 m/s", ("0.542", "0.239", "**0.225**", "0.234")),
              ("pothole 0.05 m left, 10 m/s", "pothole 0.05 m left, 10 m/s", ("0.267", "0.232", "0.233", "**0.229**")),
              ("ISO C, 20 m/s", "ISO C, 20 m/s (seed 0, 60 s)", ("0.582", "0.467", "**0.466**", "0.467")),
              ("ISO D, 10 m/s", "ISO D, 10 m/s (seed 0, 60 s)", ("1.108", "0.888", "0.899", "**0.887**")),
          )),
          ("full_bus", "full bus", (
              ("step 0.1 m", "step 0.1 m", ("1.086", "**0.864**", "1.004", "1.040")),
              ("hump 0.08 m, 10 m/s", "hump 0.08 m, 10 m/s", ("0.542", "0.239", "**0.225**", "0.234")),
              ("pothole 0.05 m left, 10 m/s", "pothole 0.05 m left, 10 m/s", ("0.125", "0.113", "0.113", "**0.107**")),
              ("ISO C, 20 m/s", "ISO C, 20 m/s (seed 0, 60 s)", ("0.551", "0.458", "**0.456**", "0.471")),
              ("ISO D, 10 m/s", "ISO D, 10 m/s (seed 0, 60 s)", ("1.044", "**0.861**", "0.867", "0.973")),
          )),
      )
      for scenario, printed, row in rows
      for controller, figure in zip(("hinf", "h2", "mpc", "full_mpc"), row)),
    Figure("docs/rl.md", "(0.318 against 0.111)", "0.318", _EVALUATE, r"^\| step 0\.1 m \| mpc \| [\d.]+ \| ([\d.]+) \|"),
    Figure("docs/rl.md", "(the cost's comfort term: 0.150 against 0.111 on the step)", "0.150", _EVALUATE,
           r"^\| step 0\.1 m \| rl \| [\d.]+ \| ([\d.]+) \|"),
    Figure("docs/rl.md", "(the cost's comfort term: 0.150 against 0.111 on the step)", "0.111", _EVALUATE,
           r"^\| step 0\.1 m \| lqr \| [\d.]+ \| ([\d.]+) \|"),
    # docs/nn.md: P's comfort is the spring's with the hold's half-period lag as a damper (issue 24)
    Figure("docs/nn.md", "gives Wk RMS 1.270 m/s², P's own figure", "1.270", _P_HOLD, _metric("Wk RMS acc m/s2")),
)

_PAPER_COLUMNS = {"overshoot %": "overshoot %", "settling s": "settling s", "RMS acc m/s2": "RMS acc m/s2",
                  "peak acc m/s2": "peak acc m/s2", "peak tyre N": "peak tyre N", "peak abs(F) N": "peak |F| N",
                  "energy J": "energy J"}
_COMPARE_COLUMNS = {"overshoot %": "overshoot %", "settling s": "settling s",
                    "peak body acc m/s²": "peak body acc m/s2", "peak \\|F\\| N": "peak |F| N"}
_COMPARE_ROWS = {"nn (stabilised, shipped weights)": "nn", "nn, frozen (the same weights, not learning)": "nn-frozen",
                 "pi": "pi", "pd": "pd", "pid": "pid", "passive": "passive"}
_BUS_NN_ROWS = {"nn (this bus's weights)": "nn", "nn-quarter (the quarter bus's weights)": "nn-quarter",
                "nn_coupled (this bus's weights)": "nn_coupled",
                "nn_coupled-quarter (the quarter bus's weights at every station)": "nn_coupled-quarter",
                "passive": "passive"}
_BUS_NN_COLUMNS = {name: name for name in ("overshoot % (worst corner)", "settling s (worst corner)", "RMS heave acc m/s2",
                                           "RMS pitch acc rad/s2", "worst seat Wk RMS m/s2")}
_BUS_NN_COLUMNS["peak \\|F\\| N"] = "peak |F| N"
_ROBUSTNESS_ROWS = {"nominal": "nominal", "m1 +20 %": "m1 +20 %", "m1 −20 %": "m1 -20 %", "k1 +20 %": "k1 +20 %",
                    "k1 −20 %": "k1 -20 %", "c1 +20 %": "c1 +20 %", "c1 −20 %": "c1 -20 %",
                    "m1 +40 % (loaded)": "m1 +40 % (loaded)"}
_LYAPUNOV_ROWS = {f"{c} / {o}": f"{c} / {o}" for c in ("passive", "skyhook", "lqr")
                  for o in ("body_acc_m_s2", "suspension_travel_m", "tyre_deflection_m")}
_WK_ROWS = {f"{c} / wk_rms_body_acc_m_s2": f"{c} / wk_rms_body_acc_m_s2" for c in ("passive", "skyhook", "lqr")}
_EFFECTIVE_COLUMNS = ("k_eff kN/m", "c_eff kN s/m", "R^2", "rel. RMS resid.", "Wk m/s2", "Wk equiv.", "Wk spring only",
                      "Wk passive", "explained", "spring explains", "VDV m/s1.75 / equiv.", "peak travel mm / equiv.",
                      "RMS travel mm / equiv.", "RMS tyre load / equiv.")
TABLES = (
    Table("docs/controllers.md", "# Results: the PID family on the paper's step", _PAPER_ALL, "step road, 5 s",
          {"passive": "passive", "P": "p", "PI": "pi", "PD": "pd", "PID": "pid"}, _PAPER_COLUMNS),
    Table("docs/nn.md", "Paper's plant, unlimited force", _COMPARE, "## step road, paper config", _COMPARE_ROWS,
          _COMPARE_COLUMNS),
    Table("docs/nn.md", "Default, 20 kN actuator", _COMPARE, "## step road, default config", _COMPARE_ROWS,
          _COMPARE_COLUMNS),
    Table("docs/nn.md", "Robustness (overshoot % / settling s", _COMPARE, "### Robustness, paper config",
          _ROBUSTNESS_ROWS, {"nn, unlimited": "nn overshoot % / settling s",
                             "pid, unlimited": "pid overshoot % / settling s"}),
    Table("docs/nn.md", "Robustness (overshoot % / settling s", _COMPARE, "### Robustness, default config",
          _ROBUSTNESS_ROWS, {"nn, 20 kN": "nn overshoot % / settling s", "pid, 20 kN": "pid overshoot % / settling s"}),
    *(Table("docs/nn.md", f"`{command}`, default config (20 kN)", command, f"## {road} road, default config",
            _BUS_NN_ROWS, {**_BUS_NN_COLUMNS, **({"RMS roll rad": "RMS roll rad"} if vehicle == "full_bus" else {})})
      for (vehicle, road), command in _BUS_COMPARES.items()),
    Table("docs/bus.md", "One run, `python -m sim.run --vehicle full_bus --ctrl pid --road pothole`", _BUS_POTHOLE,
          "full_bus, pothole road", {"peak abs(Y1-Y2) m": "peak |Y1-Y2| m", "peak abs(F) N": "peak |F| N"},
          {corner: corner for corner in ("fl", "fr", "rl", "rr")}),
    Table("docs/beyond.md", "(column \"sum of sinusoids\"). `python -m sim.lyapunov`", _LYAPUNOV,
          "as filtered white noise", _LYAPUNOV_ROWS, {c: c for c in ("Lyapunov", "sum of sinusoids", "MuJoCo",
                                                                     "MuJoCo / Lyapunov - 1")}, key_columns=2),
    Table("docs/beyond.md", "sim.lyapunov` prints both after the table above", _LYAPUNOV,
          "The road --road iso generates", {**_LYAPUNOV_ROWS, **_WK_ROWS},
          {"generator's lines": "generator's lines", "ideal band integral": "ideal band integral",
           "filtered noise (Lyapunov)": "filtered noise above", "filtered / generator - 1": "filtered / generator - 1"},
          key_columns=2),
    # docs/nonlinear.md: the nonlinear plant against the event-located reference, every row of --full
    Table("docs/nonlinear.md", "python -m sim.validate --vehicle quarter_bus --full` prints", _VALIDATE_QUARTER_FULL,
          "Quarter bus, nonlinear plant", {f"{plant} / {ctrl} / {dt}": f"{plant} / {ctrl} / {dt}" for plant, ctrl, dt in (
              ("tyre lift-off", "passive", "0.001"), ("tyre lift-off", "passive", "0.0001"), ("tyre lift-off", "pd", "0.001"),
              ("bump stops", "passive", "0.001"), ("bump stops", "passive", "0.0001"),
              ("lift-off + stops", "passive", "0.001"), ("spring + damper", "passive", "0.001"),
              ("spring + damper", "passive", "0.0001"), ("all four", "passive", "0.001"), ("all four", "pd", "0.001"),
              ("quadratic damper", "passive", "0.001"), ("quadratic damper", "passive", "0.0001"),
              ("all five", "passive", "0.001"), ("semi-active damper", "sa_skyhook", "0.001"),
              ("semi-active damper", "sa_skyhook", "0.0001"), ("all five + semi-active", "pd", "0.001"))},
          {c: c for c in ("peak abs(Y1-Y2) m",
              "max error / peak", "flights: reference (s)", "flights: model metric (s)", "stop hits", "peak stop force N")},
          key_columns=3),
    # the "vs Appendix A" column (1e-11) is rounding, whose digits may change with the BLAS library: left out
    Table("docs/beyond.md", "deflection) to 3e-11 for every built-in linear controller", _FREQUENCY,
          "passive modes: body", {c: c for c in ("passive", "skyhook", "lqr", "pd")},
          {c: c for c in ("closed-loop modes Hz (damping)", "sampled vs continuous, max below 20 Hz")}),
    Table("docs/beyond.md", "per track. From `python -m sim.frequency --vehicle full_bus", _BUS_FREQUENCY,
          "passive modes (sim.analysis.reference)", {c: c for c in ("passive", "skyhook", "full_lqr", "modal_skyhook")},
          {"slowest closed-loop modes Hz (damping)": "slowest closed-loop modes Hz (damping)"}),
    # issue 22: the design study's tables and the invariant point (the "minus passive's" column, 1e-13, is
    # rounding: left out)
    Table("docs/design.md", "`python -m sim.design configs/design/quarter_iso_c.yaml` (2,100 designs", _DESIGN,
          "| family | trials", {f: f for f in _DESIGN_FAMILIES}, {c: c for c in ("trials", "stable", "feasible",
                                                                                    "front points")}),
    Table("docs/design.md", "The passive bus and the config's own gains", _DESIGN, "Reference points",
          {c: c for c in ("passive bus (Table 1)", *(f"{f}, the config's gains" for f in _DESIGN_FAMILIES[1:]),
                         "nn as shipped (simulated, 3 seeds)")},
          {c: c for c in _DESIGN_OBJECTIVES}),
    Table("docs/design.md", "**Equal budgets.**", _DESIGN, "Equal budgets", {f: f for f in _DESIGN_FAMILIES},
          {c: c for c in _DESIGN_BUDGETS}),
    # issue 23: hinf and h2 as families (their weights searched), beside lqr
    Table("docs/design.md", "`python -m sim.design configs/design/quarter_robust.yaml` (the quarter bus", _DESIGN_ROBUST,
          "| family | trials", {f: f for f in ("hinf", "h2", "lqr")},
          {c: c for c in ("trials", "stable", "feasible", "front points")}),
    Table("docs/design.md", "**Equal budgets (robust families)**", _DESIGN_ROBUST, "Equal budgets",
          {f: f for f in ("hinf", "h2", "lqr")}, {c: c for c in _DESIGN_BUDGETS}),
    Table("docs/design.md", "RMS travel, the paper's PID's RMS travel, and an RMS force", _BUDGETS, "Best Wk RMS body",
          {f"{r} / {f}": f"{r} / {f}" for r in _BUDGET_ROADS for f in ("passive", "skyhook", "hybrid", "pd", "pid", "lqr")},
          {c: c for c in ("at passive travel", "at PID travel", "RMS force <= 1 kN", "RMS force <= 2 kN",
                          "RMS force <= 5 kN")}, key_columns=2),
    # the quarter bus's grid bests and the NN on ISO C at 20 m/s, simulated
    Table("docs/design.md", "travel as the study's verification does, against the 1 kHz sampled loop's exact value", _BUDGETS_SIMULATE,
          "at the NN's mean budget", {f: f for f in _DESIGN_FAMILIES if f != "groundhook"},
          {c: c for c in ("at NN travel", "at NN travel and force", "at passive travel", "its parameters there")}),
    Table("docs/design.md", "MuJoCo verification of each family's grid best at passive travel (3 x 60 s): 23 of 24",
          _BUDGETS_SIMULATE,
          "MuJoCo verification of each family's grid best", {f"{f} / `{o}`": f"{f} / `{o}`"
                                                              for f in _DESIGN_FAMILIES if f != "groundhook"
                                                              for o in _DESIGN_ALL_OBJECTIVES},
          {c: c for c in ("exact", "sampled exact", "simulated", "95 % CI +-", "inside")}, key_columns=2),
    # the NN on the nine roads, beside the PID's exact values and each family's grid best at its travel (issue 22)
    *(Table("docs/design.md", f"**The NN on the nine roads ({name})**", _NN_ROADS[vehicle], "The NN as shipped (simulated",
            {r: r for r in _BUDGET_ROADS}, {c: c for c in _NN_ROADS_COLUMNS}) for vehicle, name in (
        ("quarter_bus", "quarter bus"), ("half_bus", "half bus"), ("full_bus", "full bus"))),
    *(Table("docs/design.md", f"**At the NN's travel ({name})**", _NN_ROADS[vehicle], "at no more than the NN's mean RMS",
            {r: r for r in _BUDGET_ROADS}, {c: c for c in ("nn Wk", "nn travel m", *families, "lowest / nn",
                                                           "tyre limit waived")})
      for vehicle, name, families in (("quarter_bus", "quarter bus", ("passive", "skyhook", "hybrid", "pd", "pid", "lqr")),
                                      ("half_bus", "half bus", _BUS_BUDGET_FAMILIES),
                                      ("full_bus", "full bus", _BUS_BUDGET_FAMILIES))),
    # each road's lowest design at the NN's travel, simulated on that road (issue 22)
    *(Table("docs/design.md", f"**Simulated on its road ({name})**", _NN_ROADS[vehicle], "Each road's lowest design at",
            {r: r for r in _NN_LOWEST_ROWS[vehicle]},
            {c: c for c in ("exact", "sampled exact", "simulated", "95 % CI +-", "inside", "against the nn")},
            key_columns=3)
      for vehicle, name in (("quarter_bus", "quarter bus"), ("half_bus", "half bus"), ("full_bus", "full bus"))),
    # the linear plant's twin of the ISO D 20 m/s nonlinear study: its references and equal budgets (issue 22)
    Table("docs/design.md", "**ISO D 20 m/s, linear plant: the references**", _DESIGN_NONLINEAR_D_LINEAR,
          "Reference points (the config's own gains", {r: r for r in ("passive bus (Table 1)", "skyhook, the config's gains",
                                                                      "lqr, the config's gains")},
          {c: c for c in _DESIGN_OBJECTIVES}),
    Table("docs/design.md", "**ISO D 20 m/s, linear plant: equal budgets**", _DESIGN_NONLINEAR_D_LINEAR,
          "Equal budgets: the best Wk", {f: f for f in ("passive", "skyhook", "lqr")}, {c: c for c in _DESIGN_BUDGETS}),
    # the bus's continuous and 1 kHz loop's exact values (docs/ride.md)
    Table("docs/ride.md", "At the config's gains the two loops differ little", _STATIONARY_SAMPLED, "The full_bus on ISO C",
          {c: c for c in ("skyhook", "hybrid", "pd", "pid", "lqr", "full_lqr", "modal_skyhook")},
          {f"{k}: {v}": f"{k}: {v}" for k in ("seat Wk m/s^2", "travel m", "tyre load", "force N")
           for v in ("continuous", "1 kHz", "1 kHz / continuous - 1")}),
    # the full bus's nine-road table, and its NN, PID and grid bests on ISO C at 20 m/s (simulated)
    Table("docs/design.md", "`python -m sim.design.budgets --vehicle full_bus` (`sim/design/bus_budgets.py`", _BUDGETS_FULL,
          "Best Wk RMS body", {f"{r} / {f}": f"{r} / {f}" for r in _BUDGET_ROADS for f in _BUS_BUDGET_FAMILIES},
          {c: c for c in ("at passive travel", "at passive travel and tyre load", "at PID travel", "RMS force <= 1 kN",
                          "RMS force <= 2 kN", "RMS force <= 5 kN")}, key_columns=2),
    Table("docs/design.md", "`python -m sim.design.budgets --vehicle half_bus` (the same grids and rules", _BUDGETS_HALF,
          "Best Wk RMS body", {f"{r} / {f}": f"{r} / {f}" for r in _BUDGET_ROADS for f in _BUS_BUDGET_FAMILIES},
          {c: c for c in ("at passive travel", "at passive travel and tyre load", "at PID travel", "RMS force <= 1 kN",
                          "RMS force <= 2 kN", "RMS force <= 5 kN")}, key_columns=2),
    Table("docs/design.md", "on line, one network per corner: simulated, 3 seeds of 60 s", _BUDGETS_FULL_SIMULATE,
          "The paper's PID (exact)", {c: c for c in ("passive bus (Table 1, exact)", "paper's pid (exact)",
                                                     "nn as shipped (simulated)")}, {c: c for c in _DESIGN_OBJECTIVES}),
    Table("docs/design.md", "(**NN's budget (full bus)**", _BUDGETS_FULL_SIMULATE, "at the NN's mean budget",
          {f: f for f in _BUS_BUDGET_FAMILIES}, {c: c for c in ("at NN travel", "at NN travel and force",
                                                              "at passive travel", "its parameters there")}),
    Table("docs/design.md", "3 seeds x 60 s, the 20 kN actuator; \"sampled exact\" the 1 kHz sampled loop's", _BUDGETS_FULL_SIMULATE,
          "MuJoCo verification of each family's grid best", {f"{f} / `{o}`": f"{f} / `{o}`" for f in _BUS_BUDGET_FAMILIES
                                                              for o in _DESIGN_ALL_OBJECTIVES},
          {c: c for c in ("exact", "sampled exact", "simulated", "95 % CI +-", "inside")}, key_columns=2),
    Table("docs/design.md", "`python -m sim.design configs/design/full_iso_c.yaml` (1 200 designs", _DESIGN_FULL,
          "| family | trials", {f: f for f in _DESIGN_FULL_FAMILIES},
          {c: c for c in ("trials", "stable", "feasible", "front points")}),
    Table("docs/design.md", "The passive bus and the config's own gains, exact, on the same road", _DESIGN_FULL,
          "Reference points", {c: c for c in ("passive bus (Table 1)", *(f"{f}, the config's gains"
                                                                        for f in _DESIGN_FULL_FAMILIES[1:]))},
          {c: c for c in _DESIGN_OBJECTIVES}),
    # the power's rows of its verification table (a row: family / objective / exact value)
    Table("docs/design.md", "three points a family simulated for 3 x 60 s) prints", _DESIGN_POWER, "MuJoCo verification:",
          {r: r for r in (f"{f} / `mean_actuator_power_w` / {e}" for f, e in (
              ("skyhook", "148.04"), ("skyhook", "86.631"), ("skyhook", "27.865"), ("pd", "111.66"), ("pd", "81.337"),
              ("pd", "64.82"), ("lqr", "160.6"), ("lqr", "67.19"), ("lqr", "32.922")))},
          {c: c for c in ("sampled exact", "simulated", "95 % CI +-", "inside")}, key_columns=3),
    Table("docs/design.md", "`python -m sim.design configs/design/full_power.yaml` (the worst seat's", _DESIGN_FULL_POWER,
          "| family | trials", {f: f for f in ("skyhook", "pd", "lqr", "full_lqr")},
          {c: c for c in ("trials", "stable", "feasible", "front points")}),
    # the full bus's power rows of its verification table (family / objective / exact value)
    Table("docs/design.md", "and, the power's rows of its verification table (53 of 60", _DESIGN_FULL_POWER,
          "MuJoCo verification:", {r: r for r in (f"{f} / `mean_actuator_power_w` / {e}" for f, e in (
              ("skyhook", "574.53"), ("skyhook", "343.29"), ("skyhook", "137.71"), ("pd", "577.71"), ("pd", "481.19"),
              ("pd", "415.37"), ("lqr", "684"), ("lqr", "305.51"), ("lqr", "143.17"), ("full_lqr", "738.43"),
              ("full_lqr", "275.45"), ("full_lqr", "135.74")))},
          {c: c for c in ("sampled exact", "simulated", "95 % CI +-", "inside")}, key_columns=3),
    # the transient objectives (simulated on the bump and the pothole): the search and the config's own gains
    Table("docs/design.md", "`python -m sim.design configs/design/quarter_bump.yaml` (the quarter bus", _DESIGN_BUMP,
          "| family | trials", {f: f for f in ("skyhook", "pd", "lqr")},
          {c: c for c in ("trials", "stable", "feasible", "front points")}),
    Table("docs/design.md", "with the default 3-sigma constraints on the ISO road, and the config's own gains",
          _DESIGN_BUMP, "Reference points", {c: c for c in ("passive bus (Table 1)", "skyhook, the config's gains",
                                                            "pd, the config's gains", "lqr, the config's gains")},
          {c: c for c in ("`wk_rms_body_acc_m_s2`", "`peak_deflection_m`", "`settling_time_s`")}),
    # the semi-active clipped laws, simulated: the search and the config's own gains
    Table("docs/design.md", "`python -m sim.design configs/design/quarter_semi_active.yaml` (the quarter bus",
          _DESIGN_SEMI, "| family | trials", {f: f for f in ("skyhook", "sa_skyhook", "sa_hybrid")},
          {c: c for c in ("trials", "stable", "feasible", "front points")}),
    Table("docs/design.md", "and the config's own gains (the clipped ones simulated):", _DESIGN_SEMI, "Reference points",
          {c: c for c in ("passive bus (Table 1)", "skyhook, the config's gains",
                          "sa_skyhook, the config's gains (simulated)", "sa_hybrid, the config's gains (simulated)",
                          "nn as shipped (simulated, 3 seeds)")}, {c: c for c in _DESIGN_OBJECTIVES}),
    # mpc, simulated on the bump where its constraints bind, beside lqr (issue 23)
    Table("docs/design.md", "`python -m sim.design configs/design/quarter_mpc.yaml` (the quarter bus", _DESIGN_MPC,
          "| family | trials", {f: f for f in ("mpc", "lqr")}, {c: c for c in ("trials", "stable", "feasible", "front points")}),
    Table("docs/design.md", "and the config's own gains (simulated on that bump at 2 kN):", _DESIGN_MPC, "Reference points",
          {c: c for c in ("passive bus (Table 1)", "mpc, the config's gains (simulated)", "lqr, the config's gains")},
          {c: c for c in ("`vdv_m_s1_75`", "`peak_deflection_m`")}),
    Table("docs/design.md", "`python -m sim.design configs/design/half_mpc.yaml` (quarter_mpc.yaml's study", _DESIGN_FULL_MPC,
          "| family | trials", {f: f for f in ("full_mpc", "full_lqr")},
          {c: c for c in ("trials", "stable", "feasible", "front points")}),
    Table("docs/design.md", "and the config's own gains (simulated on that bump at 2 kN per corner, the half bus):",
          _DESIGN_FULL_MPC, "Reference points",
          {c: c for c in ("passive bus (Table 1)", "full_mpc, the config's gains (simulated)", "full_lqr, the config's gains")},
          {c: c for c in ("`vdv_m_s1_75`", "`peak_deflection_m`")}),
    # the preview LQR as a family: below the LQ limit against the preview range, and its study beside the lqr's
    Table("docs/design.md", "`sim.design.lq.lq_optimum`, the continuous LQR) prints:", _PREVIEW_LIMIT, "| weights",
          {f"{w} / {r:g}": f"{w} / {r:g}" for w in ("the config's lqr (a 1, s 0.05 m, t 0.005 m, F 5 kN)",
                                                   "comfort (a 1, s 0.2 m, t 0.02 m, F 20 kN)")
           for r in (0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.3)},
          {c: c for c in ("samples (1 kHz)", "sampled J / J*", "continuous J / J*")}, key_columns=2),
    Table("docs/design.md", "`python -m sim.design configs/design/quarter_preview.yaml` (the quarter bus",
          _DESIGN_PREVIEW, "| family | trials", {f: f for f in ("lqr", "preview_lqr")},
          {c: c for c in ("trials", "stable", "feasible", "front points")}),
    Table("docs/design.md", "**Equal budgets (preview)**", _DESIGN_PREVIEW, "Equal budgets",
          {f: f for f in ("lqr", "preview_lqr")}, {c: c for c in _DESIGN_BUDGETS}),
    # the preview LQR on the bus: the rear wheels' own scans against the front's record, and the full bus's study
    Table("docs/design.md", "**What the front's record gives the rear seats.**", _PREVIEW_BUS, "| weights",
          {f"{w} / {r} / {rear} / {d}": f"{w} / {r} / {rear} / {d}" for w in ("config", "comfort") for r, rear, d in (
              ("0", "own", "0"), ("2", "own", "0"), ("2", "wheelbase", "0"), ("2", "own", "50"), ("2", "wheelbase", "50"),
              ("2", "both", "50"))},
          {c: c for c in ("previewed front / rear", "front seats Wk", "rear seats Wk", "front travel mm",
                          "rear travel mm", "front force N", "rear force N")}, key_columns=4),
    Table("docs/design.md", "`python -m sim.design configs/design/full_preview.yaml` (the full bus", _DESIGN_FULL_PREVIEW,
          "| family | trials", {f: f for f in _FULL_PREVIEW_FAMILIES}, {c: c for c in ("trials", "stable", "feasible",
                                                                                       "front points")}),
    Table("docs/design.md", "**Equal budgets (preview on the full bus)**", _DESIGN_FULL_PREVIEW, "Equal budgets",
          {f: f for f in _FULL_PREVIEW_FAMILIES}, {c: c for c in _DESIGN_BUDGETS}),
    Table("docs/design.md", "and the config's own gains, exact (the preview families'", _DESIGN_FULL_PREVIEW,
          "Reference points", {c: c for c in ("passive bus (Table 1)", *(f"{f}, the config's gains"
                                                                        for f in _FULL_PREVIEW_FAMILIES))},
          {c: c for c in _DESIGN_OBJECTIVES}),
    Table("docs/design.md", "**The verification (preview on the full bus)**",
          _DESIGN_FULL_PREVIEW, "MuJoCo verification:",
          {f"{f} / `{o}`": f"{f} / `{o}`" for f in _FULL_PREVIEW_FAMILIES for o in _DESIGN_ALL_OBJECTIVES},
          {c: c for c in ("exact", "sampled exact", "simulated", "95 % CI +-", "inside")}, key_columns=2),
    # the on-off laws and the nonlinear plant, simulated
    Table("docs/design.md", "`python -m sim.design configs/design/quarter_onoff.yaml` (the quarter bus", _DESIGN_ONOFF,
          "| family | trials", {f: f for f in ("sa_skyhook", "sa_skyhook_onoff")},
          {c: c for c in ("trials", "stable", "feasible", "front points")}),
    Table("docs/design.md", "and the config's own gains (simulated):", _DESIGN_ONOFF, "Reference points",
          {c: c for c in ("passive bus (Table 1)", "sa_skyhook, the config's gains (simulated)",
                          "sa_skyhook_onoff, the config's gains (simulated)")}, {c: c for c in _DESIGN_OBJECTIVES}),
    Table("docs/design.md", "`python -m sim.design configs/design/quarter_nonlinear.yaml` (bump stops",
          _DESIGN_NONLINEAR, "| family | trials", {f: f for f in ("passive", "skyhook")},
          {c: c for c in ("trials", "stable", "feasible", "front points")}),
    Table("docs/design.md", "and, simulated on that plant:", _DESIGN_NONLINEAR, "Reference points",
          {c: c for c in ("passive bus (Table 1, simulated)", "skyhook, the config's gains (simulated)")},
          {c: c for c in _DESIGN_OBJECTIVES}),
    Table("docs/design.md", "**Equal budgets (full bus).**", _DESIGN_FULL, "Equal budgets",
          {f: f for f in _DESIGN_FULL_FAMILIES}, {c: c for c in _DESIGN_BUDGETS}),
    *(Table(page, after, _BUDGETS_README, "Best Wk RMS body",
            {r: r for r in ("passive bus (Table 1)", "passive", "skyhook", "hybrid", "pd", "pid", "lqr", "full_lqr")},
            {f"{v}: {c}": f"{v}: {c}" for v in ("quarter bus", "full bus")
             for c in ("at passive travel and tyre load", "RMS force <= 1 kN")})
      for page, after in (("README.md", "python -m sim.design.budgets --readme`: the best"),
                          ("docs/design.md", "`python -m sim.design.budgets --readme` (88 s wall)"))),
    Table("docs/design.md", "prints it for every built-in linear controller", _INVARIANT, "f_t = sqrt(k2/m2)",
          {c: c for c in ("passive", "skyhook", "groundhook", "hybrid", "p", "pi", "pd", "pid", "lqr")},
          {c: c for c in _INVARIANT_COLUMNS}),
    # issue 22: the half bus's LQ limit with the wheelbase delay line, every row
    Table("docs/design.md", "`python -m sim.design.bus_lq_table` (ISO C at 20 m/s", _BUS_LQ, "| law |",
          {r: r for r in ("J*: the LQ limit (the front's last m rates in the model)", "discrete LQR of the bus alone",
                          "full_lqr (its continuous gain, held)", "lqr at each corner", "skyhook, c_sky 18400 N s/m",
                          "passive", *(f"optimum with the front's scan, N = {n}" for n in (1, 10, 50, 200)),
                          *(f"preview_lqr, each corner its own scan, N = {n}" for n in (10, 50, 140, 160, 200)))},
          {c: c for c in ("J, 1/s", "J / J*")}),
    Table("docs/design.md", "`python -m sim.design.bus_lq_table --vehicle full_bus` (ISO C at 20 m/s", _BUS_LQ_FULL,
          "| law |", {r: r for r in (*(f"{k}, {t}" for t in ("independent tracks", "coherent tracks")
                                        for k in ("J*", "full_lqr")), "skyhook, c_sky 18400 N s/m, independent tracks",
                                      "passive, independent tracks")},
          {c: c for c in ("J, 1/s", "J / J*")}),
    # issue 24: the spring and damper each controller adds, every cell of every row (sim.analysis.effective)
    *(Table("docs/nn.md" if vehicle == "quarter_bus" else "docs/coupled.md", f"`{command}`", command,
            f"**{vehicle}, {'ISO' if road == 'iso' else road}",
            {c: c for c in ("p", "pd", "pid", "nn (shipped)", "nn (untrained)")}, {c: c for c in _EFFECTIVE_COLUMNS})
      for (vehicle, road), command in _EFFECTIVE.items()),
    # issue 23: robust stability over the robustness sweeps' plants, every row (sim.analysis.robust_stability)
    *(Table("docs/robust.md", f"`{command}`", command, "| controller |",
            {c: c for c in rows}, {c: c for c in _ROBUST_COLUMNS})
      for command, rows in ((_ROBUST_STABILITY, _ROBUST_ROWS), (_ROBUST_STABILITY_BUS, _ROBUST_ROWS_BUS))),
    # issue 23: hinf (nominal and robust presets) and h2 against lqr on the bump and ISO C (sim.analysis.robust_price)
    Table("docs/robust.md", "`python -m sim.analysis.robust_price` (26 runs", _ROBUST_PRICE, "quarter bus, default config",
          {f"{road} / {c}": f"{road} / {c}" for road in ("bump", "iso C") for c in _ROBUST_PRICE_ROWS},
          {c: c for c in ("Wk RMS acc m/s2", "RMS acc m/s2", "peak travel m", "RMS tyre deflection m", "RMS F N",
                          "peak F N")}, key_columns=2),
    # issue 23: the same on the full bus, one controller per corner (sim.analysis.robust_price --vehicle full_bus)
    Table("docs/robust.md", "`python -m sim.analysis.robust_price --vehicle full_bus` (28 runs", _ROBUST_PRICE_BUS,
          "full bus, default config", {f"{road} / {c}": f"{road} / {c}" for road in ("pothole", "iso C")
                                       for c in _ROBUST_PRICE_BUS_ROWS},
          {c: c for c in ("worst seat Wk RMS m/s2", "RMS heave acc m/s2", "RMS pitch acc rad/s2", "RMS roll acc rad/s2",
                          "peak travel m", "RMS tyre deflection m", "RMS F N", "peak F N")}, key_columns=2),
    # issue 23: the mpc against LQR clipped to the same limit, every row (sim.analysis.mpc_compare)
    Table("docs/robust.md", "`python -m sim.analysis.mpc_compare` (quarter bus", _MPC_COMPARE, "mpc horizon 50",
          {f"{road} / {limit} / {preview} / {c}": f"{road} / {limit} / {preview} / {c}"
           for road in ("bump", "dip", "step") for limit in ("1000", "2000") for preview in ("none", "0.5 m")
           for c in ("lqr", "preview_lqr", "mpc")},
          {c: c for c in ("J", "vs lqr %", "peak travel m", "peak F N", "Wk RMS m/s2", "failed solves")}, key_columns=4),
    # issue 23: full_mpc with and without road preview on the half bus (sim.analysis.full_mpc_compare)
    Table("docs/robust.md", "`python -m sim.analysis.full_mpc_compare` (half bus", _FULL_MPC_COMPARE, "half bus, 2 s",
          {f"{road} / {c} / {preview}": f"{road} / {c} / {preview}"
           for road, c, preview in ((r, c, p) for r in ("bump", "pothole")
                                    for c, p in (("full_lqr", "none"), ("full_mpc", "none"), ("full_mpc", "0.5 m")))},
          {c: c for c in ("J", "vs full_lqr %", "peak travel m", "peak F N", "RMS heave m/s2", "failed solves")},
          key_columns=3),
    # issue 24: every cell of every row of the equal-budget tables, the variants' tables and the choices' new rows
    *(Table("docs/nn.md" if vehicle == "quarter_bus" else "docs/coupled.md", f"`{command}`", command,
            f"**{vehicle}, {'ISO' if road == 'iso' else road}",
            {k: k for k in ("nn (shipped) / -", "passive / -", *(f"{c} / {b}" for c in ("pd", "pid", "skyhook", "lqr")
                                                                 for b in ("configured gains", "nn's RMS travel",
                                                                           "nn's RMS force")))},
            {c: c for c in ("matched", "scan", "factor s", "gains", "RMS travel mm", "RMS force kN", "Wk RMS m/s2",
                            "VDV m/s1.75", "peak travel mm", "RMS tyre load", "overshoot %", "settling s")},
            key_columns=2)
      for (vehicle, road), command in _BUDGET.items()),
    *(Table("docs/nn.md", f"{label}, 5 s (`{_VARIANTS}`)", _VARIANTS, f"**nn inputs and teachers, {printed}",
            {k: k for k in ("deflection alone (Fig. 3); FEL, P teacher, 50,000 steps",
                            "deflection and its rate; FEL, P teacher, 50,000 steps",
                            "today's: deflection, rate, body velocity, body acceleration; FEL, P teacher, 50,000 steps",
                            "today's inputs; FEL, skyhook teacher, 50,000 steps",
                            "today's inputs; FEL, lqr teacher, 50,000 steps",
                            "today's inputs, not trained (initial weights, learning on line)", "P alone (no network)",
                            "skyhook (the comfort teacher)", "lqr")},
            {c: c for c in ("seeds", "Wk RMS m/s2", "VDV m/s1.75", "overshoot %", "settling s", "RMS travel mm",
                            "RMS force kN")})
      for label, printed in (("Step 0.1 m", "step"), ("Bump 0.08 m, 10 m/s", "bump"), ("ISO C, 20 m/s", "ISO"))),
    # issue 24: the network trained on the comfort objective directly, every cell of every row (bench/nn_comfort.py)
    *(Table("docs/nn.md", f"{label}, 5 s (`{_COMFORT}`)", _COMFORT, f"**comfort-trained nn, {printed}",
            {k: k for k in _COMFORT_ROWS},
            {c: c for c in ("seeds", "Wk RMS m/s2", "VDV m/s1.75", "overshoot %", "settling s", "RMS travel mm",
                            "peak travel mm", "RMS tyre load %", "RMS force kN")})
      for label, printed in (("Comfort-trained: step 0.1 m", "step"), ("Comfort-trained: bump 0.08 m, 10 m/s", "bump"),
                             ("Comfort-trained: ISO C, 20 m/s", "ISO"))),
    Table("docs/nn.md", f"held-out roads (`{_COMFORT}`)", _COMFORT, "**the training cost on held-out roads",
          {k: k for k in _COMFORT_ROWS}, {c: c for c in ("seeds", "J total", "comfort", "travel", "tyre", "force", "stop")}),
    Table("docs/nn.md", f"on sim.design's axes (`{_COMFORT}`)", _COMFORT, "**on sim.design's axes",
          {k: k for k in _COMFORT_ROWS}, {c: c for c in ("seeds", *_DESIGN_OBJECTIVES)}),
    Table("docs/nn.md", f"before and after the descent (`{_COMFORT}`)", _COMFORT, "**the training cost (16",
          {k: k for k in ("P term beside (Fig. 3)", "no P term", "no P term, no travel barrier")},
          {c: c for c in ("seeds", "cost at the initial weights", "cost after training")}),
    # issue 24: the bus's shipped networks on both objectives, every cell of every row (sim.analysis.bus_objectives)
    *(Table("docs/nn.md", f"{vehicle.replace('_', ' ').capitalize()}, {label}, 5 s (`{command}`)", command,
            f"**{vehicle}, {label}, 5 s**", {r.format(v=vehicle): r.format(v=vehicle) for r in _BUS_OBJECTIVES_ROWS},
            {c: c for c in ("overshoot % (worst corner)", "settling s (worst corner)", "worst seat Wk RMS m/s2",
                            "worst seat VDV m/s1.75", "RMS travel mm", "peak travel mm", "RMS tyre load %",
                            "RMS force kN")})
      for vehicle, command in _BUS_OBJECTIVES.items()
      for label in ("step 0.1 m", "bump 0.08 m, 10 m/s", "ISO C, 20 m/s")),
    Table("docs/nn.md", "overshoot % / settling s (\">5\": not settled; \"div t\": diverged at t s):", _CHOICES,
          "| choice (one changed from the default)",
          {k: k for k in ("project default (shipped weights)", "no leakage",
                          "training signal: skyhook as the teacher (-c_sky Y1', 18 400 N s/m)",
                          "inputs: the deflection alone (Fig. 3)", "inputs: the deflection and its rate")},
          {c: c for c in ("project's choice", "unlimited, learning", "unlimited, frozen", "20 kN, learning",
                          "20 kN, frozen", "NN overshoot < 1 %", "NN settling < 1 s")}),
)


# -- reading tables and comparing figures ----------------------------------------------------------
def _cells(line: str) -> list[str]:
    """A markdown row's cells; a cell may hold a bare ``|`` (``peak |F| N``) where no space is beside it."""
    return [cell.strip() for cell in re.split(r"(?<=\s)\|(?=\s)", " " + line.strip().strip("|") + " ")]


def table_after(text: str, after: str, key_columns: int = 1) -> dict[str, dict[str, str]]:
    """The first markdown table after the first line of ``text`` holding ``after``: row label (its first
    ``key_columns`` cells, joined by " / ") -> column -> cell."""
    lines = text.splitlines()
    start = next((i for i, line in enumerate(lines) if after in line), None)
    assert start is not None, f"no line holds {after!r}"
    first = next(i for i in range(start, len(lines)) if lines[i].lstrip().startswith("|"))
    header, rows = _cells(lines[first]), {}
    for line in lines[first + 2:]:
        if not line.lstrip().startswith("|"):
            break
        cells = _cells(line)
        rows[" / ".join(cells[:key_columns])] = dict(zip(header, cells))
    return rows


def _number(text: str) -> float | None:
    """A figure as a float: its thousands separated by commas (``20,000``) or by spaces (``30 810``)."""
    try:
        return float(re.sub(r"(?<=\d) (?=\d{3}(?!\d))", "", text.replace(",", "")))
    except ValueError:
        return None


def agrees(figure: str, printed: str) -> bool:
    """``printed`` is ``figure`` as the page rounds it: to its decimals (``4.83``), to its significant digits
    in scientific notation (``1.7e-5``), or equal as text (``> 5``; ``67.23 / 0.326`` part by part)."""
    figure, printed = " ".join(figure.split()), " ".join(printed.split())
    if figure == printed:
        return True
    if " / " in figure and " / " in printed:
        return all(agrees(f, p) for f, p in zip(figure.split(" / "), printed.split(" / ")))
    value, quoted = _number(printed), _number(figure)
    if value is None or quoted is None:
        return False
    if "e" in figure.lower():
        mantissa = figure.lower().split("e")[0]
        digits = len(mantissa.replace(".", "").lstrip("0"))
        return float(f"{value:.{digits - 1}e}") == quoted
    decimals = len(figure.replace(",", "").partition(".")[2])
    return f"{value:.{decimals}f}" == f"{quoted:.{decimals}f}"


def _folded(page: str) -> str:
    return " ".join((ROOT / page).read_text().split())


# -- running a command once ------------------------------------------------------------------------
_OUTPUTS: dict[str, str] = {}


def run(command: str, tmp_path_factory) -> str:
    """What ``command`` prints (stdout, then stderr) as the page writes it, run once in a folder beside the
    checkout."""
    if command not in _OUTPUTS:
        folder = tmp_path_factory.mktemp("doc-figures")
        for name in ("configs", "bench"):
            (folder / name).symlink_to(ROOT / name)
        path = os.pathsep.join([str(pathlib.Path(sys.executable).parent), os.environ.get("PATH", "")])
        env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl", "PATH": path}
        done = subprocess.run(["bash", "-c", command], cwd=folder, env=env, capture_output=True, text=True,
                              timeout=1800, check=False)
        assert done.returncode == EXIT.get(command, 0), f"{command!r}: exit {done.returncode}\n{done.stderr[-2000:]}"
        assert "Traceback" not in done.stderr, f"{command!r} printed a traceback\n{done.stderr[-2000:]}"
        _OUTPUTS[command] = done.stdout + "\n" + done.stderr
    return _OUTPUTS[command]


def _value(figure: Figure, out: str) -> str | None:
    found = re.search(figure.printed, out, re.MULTILINE)
    if not found:
        return None
    value = found.group(1).strip()
    return value if figure.scale == 1.0 else repr(figure.scale * float(value.replace(",", "")))


def problems_of(command: str, out: str) -> list[str]:
    problems = []
    for figure in (f for f in FIGURES if f.command == command):
        text = _folded(figure.page)
        if " ".join(figure.words.split()) not in text:
            problems.append(f"{figure.page} no longer says {figure.words!r}")
            continue
        assert figure.figure in figure.words, f"FIGURES: {figure.figure!r} is not in {figure.words!r}"
        value = _value(figure, out)
        if value is None or not agrees(figure.figure, value):
            problems.append(f"{figure.page} gives {figure.figure} ({figure.words!r}); the command prints {value}")
    for table in (t for t in TABLES if t.command == command):
        doc = table_after((ROOT / table.page).read_text(), table.doc_after, table.key_columns)
        printed = table_after(out, table.printed_after, table.key_columns)
        for doc_row, printed_row in table.rows.items():
            assert doc_row in doc, f"{table.page}: the table after {table.doc_after!r} has no row {doc_row!r}"
            if printed_row not in printed:
                problems.append(f"{command!r} prints no row {printed_row!r} after {table.printed_after!r}")
                continue
            for doc_column, printed_column in table.columns.items():
                figure, value = doc[doc_row][doc_column], printed[printed_row][printed_column]
                if not agrees(figure, value):
                    problems.append(f"{table.page}: {doc_row} / {doc_column} is {figure}; the command prints {value}")
    return problems


# -- the tests -------------------------------------------------------------------------------------
COMMANDS = sorted({f.command for f in FIGURES} | {t.command for t in TABLES})


def test_every_command_is_named_by_its_page():
    """A figure's command must stand in its page, so that a reader can run it (a ``python -c`` line
    may be wrapped there: compared with whitespace folded)."""
    for item in (*FIGURES, *TABLES):
        assert " ".join(item.command.split()) in _folded(item.page), f"{item.page} does not name {item.command!r}"


def test_no_two_tables_of_a_page_share_an_anchor():
    """A table is found after the first line holding its anchor: two tables anchored on the same words (two
    studies' "and the config's own gains (simulated):") would both read the first one."""
    rows: dict[tuple[str, str], set] = {}  # two tables reading other columns of one page table share its rows
    for table in TABLES:
        rows.setdefault((table.page, table.doc_after), set()).add(tuple(table.rows))
    assert sorted(anchor for anchor, row_sets in rows.items() if len(row_sets) > 1) == []


def test_the_comparison_catches_a_changed_figure():
    assert agrees("4.83", "4.833") and agrees("123", "123") and agrees("1.7e-5", "1.74e-05")
    assert agrees("67.23 / 0.326", "67.23 / 0.326") and agrees("20,000", "20,000") and agrees("> 5", "> 5")
    assert agrees("30 810", "30,810") and not agrees("30 811", "30,810") and not agrees("3 0810", "30,810")
    assert not agrees("4.84", "4.833") and not agrees("1.8e-5", "1.74e-05") and not agrees("> 5", "4.9")
    assert not agrees("67.23 / 0.327", "67.23 / 0.326")


@pytest.mark.slow  # every command is a process of 1 s to minutes (SLOW: the minute-long ones), the fast tier none
@pytest.mark.parametrize("command", [pytest.param(c, id=c[:70], marks=[pytest.mark.timeout(t) for t in [LONG.get(c)] if t])
                                     for c in sorted(COMMANDS, key=lambda c: c not in SLOW)])
def test_the_pages_figures_are_what_the_command_prints(command, tmp_path_factory):
    problems = problems_of(command, run(command, tmp_path_factory))
    assert not problems, "\n".join(problems)


def test_the_holding_force_script_refuses_a_bad_config_in_one_line(tmp_path):
    result = subprocess.run([sys.executable, str(ROOT / "bench" / "holding_force.py"), "--config",
                             str(tmp_path / "missing.yaml")], capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr.count("\n") == 1 and "missing.yaml" in result.stderr and "Traceback" not in result.stderr


def test_guarantees_limits_and_fuzz_figures_are_the_code_s():
    """docs/guarantees.md's limits are the constants that enforce them, and its fuzz figures the properties'
    ``max_examples`` (what ``--hypothesis-show-statistics`` shows each property stop at): read from the code,
    not run."""
    from sim import cli, inputs, limits, lyapunov

    page = _folded("docs/guarantees.md")
    expected = {
        "600 bytes per trace row": limits.ROW_BYTES == 600, "100 us per physics step": limits.STEP_COST_S == 100e-6,
        "40 kB per sweep run": limits.SWEEP_RUN_BYTES == 40_000, "more than 4 GiB or 6 h":
            limits.MEMORY_LIMIT_BYTES == 4 * 2**30 and limits.TIME_LIMIT_S == 6 * 3600,
        "at most 100,000 runs or 30 days of one core":
            limits.MAX_SWEEP_RUNS == 100_000 and limits.SWEEP_TIME_LIMIT_S == 30 * 86400,
        "at most 10,000 bumps": limits.MAX_BUMPS == 10_000,
        "ISO roads of at most 200 km": limits.MAX_ROAD_POINTS * 0.01 == 200_000,  # sim/config/roads.py's 1 cm grid
        "at most 1,000 nn hidden neurons": limits.MAX_NETWORK_NEURONS == 1_000,
        "`sim.lyapunov --speed` in [0.1, 100] m/s": (lyapunov.MIN_SPEED_M_S, lyapunov.MAX_SPEED_M_S) == (0.1, 100.0),
        "seeds in 0..2^32 - 1": cli.MAX_SEED == 2**32 - 1,
        "nesting is at most 64 levels": inputs.MAX_DEPTH == 64, "within +/-(2^63 - 1)": inputs.MAX_INT == 2**63 - 1,
        "aliases expand to at most 200,000 values": inputs.MAX_NODES == 200_000,
        "of at most 1 MiB": limits.MAX_CONFIG_BYTES == 2**20, "at most 64 MiB": limits.MAX_CSV_BYTES == 64 * 2**20,
    }
    for words, holds in expected.items():
        assert words in page, f"docs/guarantees.md no longer says {words!r}"
        assert holds, f"docs/guarantees.md says {words!r}; the code does not"
    examples = [int(n) for n in re.findall(r"^@bounded\((\d+)\)", (ROOT / "tests/test_fuzz_entry_points.py").read_text(),
                                            re.MULTILINE)]
    found = re.search(r"(\d+) Hypothesis properties, ([\d,]+) generated", page)
    assert found, "docs/guarantees.md no longer says how many properties and cases the fuzz module has"
    assert (int(found.group(1)), int(found.group(2).replace(",", ""))) == (len(examples), sum(examples))
