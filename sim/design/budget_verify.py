"""The nine-road grids' designs and the NN in MuJoCo on ISO C at 20 m/s (``python -m sim.design.budgets --simulate``).

Two tables, on the road of the shipped ISO C studies (``configs/design/quarter_iso_c.yaml``, and
``full_iso_c.yaml`` for the half and full bus: ISO C at 20 m/s, 3 seeds of 60 s):

- The paper's PID (exact: it is linear) and the NN as shipped (nonlinear and learning on line: simulated,
  the mean over the seeds and its 95 % Student-t interval), with each family's best Wk of the grid
  (``sim.design.bus_budgets.BUS_GRIDS``, the quarter bus's ``budgets.GRIDS``) at no more than the NN's
  mean RMS travel, and at no more than its travel and its RMS force.
- Each family's grid best at the passive bus's travel simulated as ``sim.design``'s verification
  simulates a front point (``sim.design.verify.verify_point``: the exact continuous value, the 1 kHz sampled
  loop's exact value (the bus: on each seed's own two-track road lines, averaged), the simulated mean and its
  interval).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from sim.design.budgets import GRIDS, OBJECTIVES, best_within, feasible_mask
from sim.design.summary import verification_table

ROAD = ("C", 20.0)
STUDIES = {"quarter_bus": "configs/design/quarter_iso_c.yaml", "half_bus": "configs/design/full_iso_c.yaml",
           "full_bus": "configs/design/full_iso_c.yaml"}


def study_of(vehicle: str):
    """The shipped ISO C 20 m/s study of ``vehicle`` (its road, seeds and duration)."""
    from sim.design.study import load_study

    study = load_study(STUDIES[vehicle], vehicle=vehicle)
    road = study.roads[0]
    if (road.road_class, road.speed_m_s) != ROAD:
        raise AssertionError(f"{STUDIES[vehicle]}'s first road is not ISO {ROAD[0]} at {ROAD[1]:g} m/s")
    return study


def grid_on_road(context, vehicle: str, family: str) -> tuple[list[dict], np.ndarray]:
    """(values, rms (designs, objectives)) of ``family``'s stable grid designs on ISO C at 20 m/s: the bus's
    nine-road grid (``bus_budgets``), or the quarter bus's (``budgets.grid_rms``)."""
    from sim.design import bus_budgets
    from sim.design.budgets import grid_rms
    from sim.design.exact import Road

    if vehicle == "quarter_bus":
        return grid_rms(context, family, GRIDS[family], context.config, Road(*ROAD))
    values, rms = bus_budgets.grid_rms(context, family, bus_budgets.bus_grids(vehicle)[family], (ROAD,))
    return values, rms[:, 0]


def simulated(study, controller: str) -> tuple[np.ndarray, np.ndarray]:
    """(mean, 95 % half-width) of ``OBJECTIVES`` over the study's verification seeds of ``controller`` as the
    config ships it (the bus: the worst seat and corner, ``verify.bus_worst``)."""
    from sim.design.files import road_config
    from sim.design.verify import bus_worst
    from sim.suite.fast_episode import run_fast_episode
    from sim.suite.seeded_runs import run_bus_seeds

    seeds = range(int(study.verify["seeds"]))
    configs = [road_config(study, controller, seed=seed) for seed in seeds]
    if study.vehicle == "quarter_bus":
        runs = [run_fast_episode(config, controller, "iso", seed).metrics for config, seed in zip(configs, seeds)]
    else:  # the seeds batched where that is bit for bit the lean loop
        runs = [bus_worst(result.metrics, config)
                for result, config in zip(run_bus_seeds(configs, controller, "iso", seeds), configs)]
    values = np.array([[m[o] for o in OBJECTIVES] for m in runs], dtype=float)
    half = stats.t.ppf(0.975, len(values) - 1) * values.std(axis=0, ddof=1) / math.sqrt(len(values))
    return values.mean(axis=0), half


def _wk(rms: np.ndarray, index: int | None) -> str:
    return "-" if index is None else f"{rms[index, 0]:.4g}"


def report(vehicle: str, families=None) -> str:
    """Both tables (module text), on the shipped study's config (``study_of``)."""
    from sim.design import bus_budgets
    from sim.design.families import FAMILIES, context_for
    from sim.design.verify import verify_point

    study = study_of(vehicle)
    context = context_for(study)
    families = families or tuple(GRIDS if vehicle == "quarter_bus" else bus_budgets.bus_grids(vehicle))
    own = {}
    for name in ("passive", "pid"):
        values = FAMILIES[name].defaults(study.config)
        row = context.evaluate(FAMILIES[name], values, [study.roads[0]], OBJECTIVES)[0]
        own[name] = np.array([row[o] for o in OBJECTIVES])
    nn_mean, nn_half = simulated(study, "nn")
    seeds, duration = int(study.verify["seeds"]), float(study.verify["duration_s"])
    lines = [f"The paper's PID (exact) and the NN as shipped (simulated, {seeds} x {duration:g} s, mean +- 95 % CI) "
             f"on the {vehicle}, ISO C at 20 m/s (the bus: worst seat, worst corner)", "",
             "| point | " + " | ".join(f"`{o}`" for o in OBJECTIVES) + " |", "|---|" + "---|" * len(OBJECTIVES),
             "| passive bus (Table 1, exact) | " + " | ".join(f"{v:.4g}" for v in own["passive"]) + " |",
             "| paper's pid (exact) | " + " | ".join(f"{v:.4g}" for v in own["pid"]) + " |",
             "| nn as shipped (simulated) | "
             + " | ".join(f"{m:.4g} +- {h:.2g}" for m, h in zip(nn_mean, nn_half)) + " |",
             "", f"Best Wk RMS (m/s^2) of each family's feasible grid designs at the NN's mean budget (travel "
                 f"{nn_mean[1]:.4g} m, force {nn_mean[3]:.4g} N) and at the passive bus's travel "
                 f"({own['passive'][1]:.4g} m)",
             "", "| family | at NN travel | at NN travel and force | at passive travel | its parameters there |",
             "|---|---|---|---|---|"]
    verified = []
    for name in families:
        values, rms = grid_on_road(context, vehicle, name)
        ok = feasible_mask(rms[:, None, :], study.config)[:, 0]
        at_nn = best_within(rms, ok, ((1, nn_mean[1]),))
        at_nn_force = best_within(rms, ok, ((1, nn_mean[1]), (3, nn_mean[3])))
        at_passive = best_within(rms, ok, ((1, own["passive"][1]),))
        grid = (bus_budgets.bus_grids(vehicle) if vehicle != "quarter_bus" else GRIDS)[name]
        shown = "-" if at_passive is None else ", ".join(f"{k} {values[at_passive][k]:.4g}" for k in grid)
        lines.append(f"| {name} | {_wk(rms, at_nn)} | {_wk(rms, at_nn_force)} | {_wk(rms, at_passive)} | {shown} |")
        if at_passive is not None:
            verified += verify_point(study, name, values[at_passive], OBJECTIVES)
    inside = sum(r["inside"] for r in verified)
    lines += ["", f"MuJoCo verification of each family's grid best at passive travel ({seeds} x {duration:g} s): "
                  f"{inside} of {len(verified)} simulated values hold the sampled exact value in their 95 % interval", ""]
    return "\n".join(lines + verification_table(verified, "sampled exact"))
