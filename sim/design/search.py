"""The search of one family: Optuna's NSGA-II sampler over the family's ranges, every trial scored by
the exact stationary statistics (``sim.design.families.Context.evaluate``), in Optuna's journal file, so
that a killed study resumes: the same command runs only the trials still missing (the sampler's
generations are rebuilt from the storage; a resumed study is a valid NSGA-II run, not the same
trials as an uninterrupted one).

A trial's values are the study's objectives (each the worst over the roads); its constraints, for
NSGA-II's constrained domination, sigmas x RMS / limit - 1 (<= 0 feasible), the worst over the roads.
An unstable closed loop, or one with an infinite objective on the white-velocity road, is infeasible
(every constraint 1e9, every objective 1e9).
"""

from __future__ import annotations

import math

import numpy as np

from controllers.robust_design import SynthesisError
from sim.design import exact as ex
from sim.design import simulated as sm
from sim.design import transient as tr
from sim.design.families import FAMILIES, Context, context_for

UNSTABLE = 1e9


def score(context: Context, study, family: str, values: dict[str, float]) -> dict:
    """{"stable", "objectives" (every objective of ``ex.OBJECTIVES``, worst over the roads; a simulated family's
    from its runs, ``sim.design.simulated``; with deterministic roads the transient ones, ``sim.design.transient``),
    "constraints"}."""
    roads = list(study.roads)
    # The quarter bus's trials all compute the power; the bus's only when the study names it (its trial stays at
    # the bench's cost, and a bus study without it writes what it wrote before the bus had a power).
    bus_power = (ex.POWER,) if ex.POWER in study.objectives else ()
    everything = ex.DESIGN_OBJECTIVES if study.vehicle == "quarter_bus" else tuple(ex.OBJECTIVES) + bus_power
    names = tuple(o for o in everything if not (o == "rms_tyre_load_ratio" and any(r.band_cycles_m is None
                                                                                   for r in roads))) if roads else ()
    simulated = tr.OBJECTIVES if study.transient_roads else {}
    settling = tr.SETTLED if "settling_time_s" in study.objectives else None
    failed = {"stable": False, "objectives": {n: UNSTABLE for n in (*names, *simulated)},
              "constraints": {c.name: UNSTABLE for c in study.constraints} | ({settling: UNSTABLE} if settling else {})}
    if sm.is_simulated(study, family):  # a nonlinear law or plant: the ISO roads simulated too (sim.design.simulated)
        worst = sm.evaluate(study, family, values, names)
        if worst is None:  # an episode failed
            return failed
    else:
        try:  # no ISO road: the loop's stability checks alone (an objective to build it with, no road)
            per_road = context.evaluate(FAMILIES[family], values, roads, names or ("rms_force_n",))
        except ex.UnboundedError:  # an objective infinite on the white-velocity road (a W' feedthrough)
            per_road = None
        except SynthesisError:  # hinf or h2 weights that admit no controller: no design, as an unstable one
            per_road = None
        if per_road is None:
            return failed
        worst = {n: max(r[n] for r in per_road) for n in names}
    margins = {c.name: c.sigmas * worst[c.objective] / c.limit - 1.0 for c in study.constraints}
    if simulated:  # the deterministic roads, simulated (sim.design.transient)
        transient = tr.evaluate(study, family, values)
        if transient is None:  # the episode failed
            return failed
        if settling:  # not settled in the run (the metric's null): infeasible, the objective UNSTABLE
            margins[settling] = 1.0 if math.isinf(transient["settling_time_s"]) else -1.0
        worst.update({n: UNSTABLE if math.isinf(v) else v for n, v in transient.items()})
    return {"stable": True, "objectives": worst, "constraints": margins}


def _suggest(trial, ranges, integers=()) -> dict[str, float]:
    return {p: trial.suggest_int(p, math.ceil(r.low), math.floor(r.high), log=r.log) if p in integers
            else trial.suggest_float(p, r.low, r.high, log=r.log) for p, r in ranges.items()}


def run_family(study, family: str, storage, progress=None) -> list:
    """Runs the trials of ``family`` still missing from ``storage``; returns every complete trial."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    context = context_for(study)
    ranges = study.families[family]
    fixed = {p: v for p, v in FAMILIES[family].defaults(study.config).items() if p not in ranges}
    sampler = optuna.samplers.NSGAIISampler(population_size=int(study.search["population"]),
                                            seed=int(study.search["seed"]))  # constraints: Trial.set_constraint
    handle = optuna.create_study(study_name=f"{study.name}/{family}", storage=storage, sampler=sampler,
                                 directions=["minimize"] * len(study.objectives), load_if_exists=True)

    def objective(trial):
        values = {**fixed, **_suggest(trial, ranges, FAMILIES[family].integers)}
        result = score(context, study, family, values)
        trial.set_user_attr("stable", result["stable"])
        trial.set_user_attr("objectives", result["objectives"])
        trial.set_user_attr("constraints", result["constraints"])
        trial.set_user_attr("parameters", values)
        for name, margin in result["constraints"].items():
            trial.set_constraint(name, margin)
        return [result["objectives"][o] for o in study.objectives]

    done = len(complete_trials(handle))
    missing = int(study.search["trials"]) - done
    if missing > 0:
        handle.optimize(objective, n_trials=missing, callbacks=[progress] if progress else None)
    return complete_trials(handle)


def search_family(study, family: str, journal, progress=None) -> dict:
    """Runs the trials of ``family`` still missing from its own journal file ``journal``; its result as
    plain data (``family_result``), which a worker process hands back. The file is this family's alone:
    one process appends to it (``sim.design.journal``)."""
    from sim.design.journal import open_journal

    storage = open_journal(journal)
    before = len(complete_trials_in(storage, study, family))
    trials = run_family(study, family, storage, progress)
    return {**family_result(study, trials), "ran": len(trials) - before}


def complete_trials_in(storage, study, family: str) -> list:
    """The complete trials of ``family`` already in ``storage`` (none when its study is not there yet)."""
    import optuna

    try:
        handle = optuna.load_study(study_name=f"{study.name}/{family}", storage=storage)
    except KeyError:
        return []
    return complete_trials(handle)


def family_result(study, trials) -> dict:
    """{"front": its front's points, "feasible": every feasible design's objectives, "counts"}."""
    chosen = front(trials, study.objectives)
    good = [t for t in trials if feasible(t)]
    return {"front": [{"parameters": t.user_attrs["parameters"], "objectives": t.user_attrs["objectives"],
                       "constraints": t.user_attrs["constraints"]} for t in chosen],
            "feasible": [t.user_attrs["objectives"] for t in good],
            "counts": {"trials": len(trials), "stable": sum(bool(t.user_attrs["stable"]) for t in trials),
                       "feasible": len(good)}}


def complete_trials(handle) -> list:
    import optuna

    return [t for t in handle.get_trials(deepcopy=False) if t.state == optuna.trial.TrialState.COMPLETE]


def feasible(trial) -> bool:
    return bool(trial.user_attrs["stable"]) and all(m <= 0.0 for m in trial.user_attrs["constraints"].values())


def pareto_mask(points: np.ndarray) -> np.ndarray:
    """Non-dominated rows of ``points`` (minimise every column; duplicates kept once)."""
    points = np.asarray(points, dtype=float)
    keep = np.ones(len(points), dtype=bool)
    for i in range(len(points)):
        if not keep[i]:
            continue
        dominated = np.all(points <= points[i], axis=1) & np.any(points < points[i], axis=1)
        if dominated.any():
            keep[i] = False
            continue
        same = np.all(points == points[i], axis=1)
        same[: i + 1] = False
        keep[same] = False
    return keep


def front(trials, objectives) -> list:
    """The feasible non-dominated trials, sorted by the first objective."""
    good = [t for t in trials if feasible(t)]
    if not good:
        return []
    values = np.array([[t.user_attrs["objectives"][o] for o in objectives] for t in good])
    chosen = [t for t, k in zip(good, pareto_mask(values)) if k]
    return sorted(chosen, key=lambda t: t.user_attrs["objectives"][objectives[0]])


def spread(points: list, count: int) -> list:
    """``count`` of ``points`` (sorted) evenly along the list, ends included."""
    if count <= 0 or not points:
        return []
    if len(points) <= count:
        return list(points)
    picks = np.unique(np.round(np.linspace(0, len(points) - 1, count)).astype(int))
    return [points[i] for i in picks]
