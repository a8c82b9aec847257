"""The NN as shipped on the nine roads of the equal-budget tables (``python -m sim.design.budgets --simulate --nine-roads``).

On each of ISO B, C and D at 10, 20 and 30 m/s (``budgets.ROADS``), for the quarter bus or the half or full bus
(the shipped ISO C study's config, ``budget_verify.study_of``: its seeds and duration, the vehicle's own shipped
weights, learning on line as it runs):

- the NN simulated, the mean over the study's seeds and its 95 % Student-t interval of each of ``OBJECTIVES``
  (the bus: the worst seat and corner, ``verify.bus_worst``), beside the paper's PID's exact value (it is linear);
- each family's best Wk of its grid (the quarter bus's ``budgets.GRIDS``, the bus's ``bus_budgets.BUS_GRIDS``),
  feasible under the nine-road tables' 3-sigma limits, at no more than the NN's mean RMS travel on that road; and
  the lowest of all at no more than the NN's travel and tyre load with the 3-sigma tyre-load limit waived (on D
  at 20 and 30 m/s no design meets it, the NN neither: the wheel would lift on the nonlinear plant);
- that lowest design of each road simulated on that road as ``sim.design`` verifies a front point
  (``verify.verify_point``: its Wk and travel, exact, the 1 kHz sampled loop's exact value, the runs' mean and
  interval), and whether the runs keep the verdict (their Wk interval below the NN's, their mean travel within
  the NN's mean).

The runs take the compiled batched loop (``sim.batch.nn_law``): the bus's 27 copies (9 roads x 3 seeds) in one
call, which gives the lean loop's results bit for bit (``sim.suite.seeded_runs``); the quarter bus's runs one
compiled heave copy each (its copies share one road and seed; their trace is the lean loop's to 1e-9). The grids
are evaluated on class A at each speed and scaled by 2, 4 and 8 to B, C and D (``bus_budgets.CLASS_SCALE``: the
classes of one speed differ by the spectrum's level only).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import stats

from sim.design.budgets import GRIDS, OBJECTIVES, ROADS, best_within, feasible_mask
from sim.errors import RunsFailedError

SPEEDS = tuple(dict.fromkeys(speed for _, speed in ROADS))


def road_configs(study, controller: str, roads=ROADS, duration_s: float | None = None) -> tuple[list, list, list]:
    """(configs, seeds, road indices): one run per (road, seed) of the study's verification seeds."""
    from sim.design.exact import Road
    from sim.design.files import road_config

    configs, seeds, which = [], [], []
    for k, (road_class, speed) in enumerate(roads):
        for seed in range(int(study.verify["seeds"])):
            config = road_config(study, controller, seed=seed, road=Road(road_class, speed))
            if duration_s is not None:
                config = config.replace(simulation=dataclasses.replace(config.simulation, duration_s=duration_s))
            configs.append(config), seeds.append(seed), which.append(k)
    return configs, seeds, which


def _runs(configs, seeds, controller: str) -> list:
    """Each (config, seed)'s result: the compiled batched loop where it runs the law (module text), else the lean loop."""
    from sim.batch.batched import BatchedEpisodes
    from sim.batch.eligibility import can_batch
    from sim.suite.fast_episode import run_fast_episode
    from sim.suite.seeded_runs import run_bus_seeds

    if configs[0].run.vehicle != "quarter_bus":
        return run_bus_seeds(configs, controller, "iso", seeds)
    if not can_batch(configs[0], controller):
        return [run_fast_episode(config, controller, "iso", seed) for config, seed in zip(configs, seeds)]
    return [BatchedEpisodes([config], config, controller, ["iso"], [seed], "quarter_bus").run()[0]
            for config, seed in zip(configs, seeds)]


def simulated_on_roads(study, controller: str, roads=ROADS, duration_s: float | None = None):
    """(mean, 95 % half-width), each (roads, ``OBJECTIVES``), of ``controller`` as the config ships it over the
    study's seeds on each road (``duration_s``: instead of the study's)."""
    from sim.design.verify import bus_worst

    configs, seeds, which = road_configs(study, controller, roads, duration_s)
    results = _runs(configs, seeds, controller)
    failed = [f"{roads[k][0]} {roads[k][1]:g} m/s seed {s}" for r, s, k in zip(results, seeds, which) if not r.ok]
    if failed:
        raise RunsFailedError(f"{controller}: episodes failed on {', '.join(failed)}")
    rows = [r.metrics if study.vehicle == "quarter_bus" else bus_worst(r.metrics, c) for r, c in zip(results, configs)]
    values = np.array([[m[o] for o in OBJECTIVES] for m in rows], dtype=float)
    which, n = np.array(which), int(study.verify["seeds"])
    if n < 2:
        raise ValueError(f"{study.name}: verify.seeds {n}: an interval needs at least 2")
    mean = np.array([values[which == k].mean(axis=0) for k in range(len(roads))])
    spread = np.array([values[which == k].std(axis=0, ddof=1) for k in range(len(roads))])
    return mean, stats.t.ppf(0.975, n - 1) * spread / math.sqrt(n)


def exact_on_roads(context, vehicle: str, family: str, values: dict) -> np.ndarray | None:
    """(nine roads, ``OBJECTIVES``) exact RMS of one design, or None when a loop is unstable: each speed on class A,
    scaled (module text; the bus: ``bus_budgets.evaluate``, which does the same)."""
    from sim.design import budgets, bus_budgets
    from sim.design.exact import Road

    if vehicle != "quarter_bus":
        return bus_budgets.evaluate(context, family, values)
    rms = budgets.evaluate(context, family, values, [Road("A", speed) for speed in SPEEDS])
    if rms is None:
        return None
    return np.array([bus_budgets.CLASS_SCALE[c] * rms[SPEEDS.index(speed)] for c, speed in ROADS])


def grids_of(vehicle: str, families=None) -> dict:
    from sim.design import bus_budgets

    grids = GRIDS if vehicle == "quarter_bus" else bus_budgets.bus_grids(vehicle)
    return {name: grids[name] for name in (families or grids)}


def grid_on_roads(context, vehicle: str, family: str, grid: dict) -> tuple[list[dict], np.ndarray]:
    """(values, rms (designs, nine roads, objectives)) of ``family``'s stable grid designs, exact."""
    import itertools

    from sim.design.families import FAMILIES

    base = FAMILIES[family].defaults(context.config)
    designs = [{**base, **dict(zip(grid, point))} for point in itertools.product(*grid.values())]
    out = [(values, exact_on_roads(context, vehicle, family, values)) for values in designs]
    kept = [(values, rms) for values, rms in out if rms is not None]
    return [v for v, _ in kept], np.array([r for _, r in kept]).reshape(-1, len(ROADS), len(OBJECTIVES))


def verify_lowest(study, lowest: dict[int, tuple[str, dict]]) -> list[dict]:
    """``verify.verify_point``'s Wk and travel rows of each road's lowest design at the NN's travel ({road index:
    (family, values)}), simulated on that road with the study's seeds, each row with its ``road`` index."""
    from sim.design.verify import verify_point

    rows = []
    for k, (family, values) in sorted(lowest.items()):
        road = dataclasses.replace(study.roads[0], road_class=ROADS[k][0], speed_m_s=ROADS[k][1])
        on_road = dataclasses.replace(study, roads=(road, *study.roads[1:]))
        rows += [{**r, "road": k} for r in verify_point(on_road, family, values, OBJECTIVES[:2])]
    return rows


def _number(value: float, digits: str = ".4g") -> str:
    """A figure as the tables print it (``digits`` significant): forces of kN in whole newtons, not in exponent form."""
    whole = abs(value) >= (100.0 if digits == ".2g" else 1000.0)
    return f"{value:.0f}" if whole else f"{value:{digits}}"


def _label(k: int) -> str:
    return f"{ROADS[k][0]} {ROADS[k][1]:g} m/s"


def report(vehicle: str, families=None) -> str:
    """The two tables and the verdict line (module text)."""
    from sim.design.budget_verify import study_of
    from sim.design.families import FAMILIES, context_for

    study = study_of(vehicle)
    context = context_for(study)
    pid = exact_on_roads(context, vehicle, "pid", FAMILIES["pid"].defaults(study.config))
    nn_mean, nn_half = simulated_on_roads(study, "nn")
    seeds, duration = int(study.verify["seeds"]), float(study.verify["duration_s"])
    lines = [f"The NN as shipped (simulated, {seeds} x {duration:g} s a road, mean +- 95 % CI) and the paper's PID "
             f"(exact) on the {vehicle}'s nine roads (the bus: worst seat, worst corner)", "",
             "| road | " + " | ".join(f"nn `{o}`" for o in OBJECTIVES) + " | " + " | ".join(f"pid `{o}`" for o in OBJECTIVES)
             + " |", "|---|" + "---|" * 2 * len(OBJECTIVES)]
    for k in range(len(ROADS)):
        lines.append(f"| {_label(k)} | " + " | ".join(f"{_number(m)} +- {_number(h, '.2g')}" for m, h in zip(nn_mean[k], nn_half[k]))
                     + " | " + " | ".join(_number(v) for v in pid[k]) + " |")
    grids = grids_of(vehicle, families)
    best, waived, chosen = {}, [[] for _ in ROADS], {}
    for name, grid in grids.items():
        values, rms = grid_on_roads(context, vehicle, name, grid)
        ok = feasible_mask(rms, study.config)
        no_tyre = feasible_mask(np.where(np.arange(len(OBJECTIVES)) == 2, 0.0, rms), study.config)
        best[name] = []
        for k in range(len(ROADS)):
            b = best_within(rms[:, k], ok[:, k], ((1, nn_mean[k, 1]),))
            best[name].append(None if b is None else float(rms[b, k, 0]))
            if b is not None and (k not in chosen or rms[b, k, 0] < chosen[k][2]):
                chosen[k] = (name, values[b], float(rms[b, k, 0]))  # the lowest of all families so far
            b = best_within(rms[:, k], no_tyre[:, k], ((1, nn_mean[k, 1]), (2, nn_mean[k, 2])))
            if b is not None:
                waived[k].append((float(rms[b, k, 0]), name))
    lines += ["", f"Best Wk RMS (m/s^2) of each family's feasible grid designs at no more than the NN's mean RMS "
                  f"travel on each road ('-': none); the last column: the lowest of all at no more than the NN's "
                  f"travel and tyre load, the 3-sigma tyre-load limit waived (the NN's own is broken on D at 20 "
                  f"and 30 m/s)", "",
              "| road | nn Wk | nn travel m | " + " | ".join(grids) + " | lowest / nn | tyre limit waived |",
              "|---|---|---|" + "---|" * (len(grids) + 2)]
    below, empty = [], []
    for k in range(len(ROADS)):
        found = [v[k] for v in best.values() if v[k] is not None]
        lowest = min(found) if found else None
        if lowest is None:
            empty.append(_label(k))
        elif lowest < nn_mean[k, 0] - nn_half[k, 0]:
            below.append(_label(k))
        free = "-" if not waived[k] else "{:.4g} ({})".format(*min(waived[k]))
        lines.append(f"| {_label(k)} | {nn_mean[k, 0]:.4g} | {nn_mean[k, 1]:.4g} | "
                     + " | ".join("-" if v[k] is None else f"{v[k]:.4g}" for v in best.values())
                     + " | " + ("-" if lowest is None else f"{lowest / nn_mean[k, 0]:.3f}") + f" | {free} |")
    lines += ["", f"A grid design below the NN's interval at its travel on {len(below)} of "
                  f"{len(ROADS) - len(empty)} roads with a feasible design; none feasible on "
                  f"{', '.join(empty) or 'none'}"]
    return "\n".join(lines + _verified_lines(study, {k: v[:2] for k, v in chosen.items()}, nn_mean, nn_half))


def _verified_lines(study, lowest: dict, nn_mean: np.ndarray, nn_half: np.ndarray) -> list[str]:
    """The lowest design of each road simulated (``verify_lowest``), and whether the runs keep the verdict: their Wk
    interval below the NN's, their mean travel within the NN's mean."""
    rows = verify_lowest(study, lowest)
    seeds, duration = int(study.verify["seeds"]), float(study.verify["duration_s"])
    lines = ["", f"Each road's lowest design at the NN's travel simulated ({seeds} x {duration:g} s on that road; the "
                 f"verdict: its simulated Wk interval below the NN's, its simulated mean travel within the NN's mean)",
             "", "| road | family | objective | exact | sampled exact | simulated | 95 % CI +- | sim / sampled - 1 | "
                 "inside | against the nn |", "|---|---|---|---|---|---|---|---|---|---|"]
    held = {k: [] for k in lowest}  # each road's two verdicts (Wk, travel); a road keeps it when both hold
    for r in rows:
        k, wk = r["road"], r["objective"] == OBJECTIVES[0]
        if wk:
            holds = r["simulated_mean"] + r["ci95_half"] < nn_mean[k, 0] - nn_half[k, 0]
            verdict = f"Wk below its interval: {'yes' if holds else 'no'}"
        else:
            holds = r["simulated_mean"] <= nn_mean[k, 1]
            verdict = f"travel within its mean: {'yes' if holds else 'no'} ({r['simulated_mean'] / nn_mean[k, 1] - 1:+.2%})"
        held[k].append(holds)
        lines.append(f"| {_label(k)} | {r['family']} | `{r['objective']}` | {_number(r['exact'])} | "
                     f"{_number(r['sampled_exact'])} | {_number(r['simulated_mean'])} | {_number(r['ci95_half'], '.2g')} | "
                     f"{r['sim_over_sampled']:+.2%} | {'yes' if r['inside'] else 'no'} | {verdict} |")
    inside = sum(r["inside"] for r in rows)
    kept = sum(len(h) == 2 and all(h) for h in held.values())
    return lines + ["", f"Simulated, the lowest design keeps the verdict on {kept} of {len(held)} roads; "
                        f"{inside} of {len(rows)} simulated values hold the sampled exact value in their 95 % interval"]
