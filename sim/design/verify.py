"""Every final front point simulated in MuJoCo (``sim.suite.fast_episode``, the lean loop ``sim.run``
runs; a bus's seeds in one compiled batch where that gives the lean loop's results bit for bit,
``sim.suite.seeded_runs``), a few seeds of ``verify.duration_s`` on the study's first road, against the exact values.

Three numbers per objective: the exact stationary RMS the search used (continuous loop, the ideal
ISO spectrum over the band: ``sim.design.exact``); the exact RMS of the loop the simulator runs
(the 1 kHz sampled loop on the lines the road generator sums, digital Wk:
``sim.analysis.stationary.exact_rms``'s "generator"; the bus: ``sim.analysis.stationary_sampled`` on each
seed's own two-track road lines, averaged over the seeds as the runs are); and the simulated mean over the seeds with its
95 % confidence interval (Student t over the seeds). ``inside`` says whether the exact value of the
loop the simulator runs (the sampled one) lies in the interval; ``sim_over_exact`` is the simulated
mean against the search's continuous value (the 1 kHz sampling moves stiff designs by a few per cent).
The simulation starts at rest and fades the road in: its RMS falls short of the
stationary one by about the start-up transient's share, and the actuator limit saturates the
force in the rare peaks the 3-sigma force constraint allows.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from sim.analysis import frequency as fr
from sim.design import exact as ex
from sim.design.families import FAMILIES, context_for
from sim.design.files import design_config
from sim.errors import RunsFailedError


def sampled_exact(config, controller: str) -> dict[str, float]:
    """The sampled loop on the generator's lines (``sim.analysis.stationary``) of ``config``'s ISO road, the
    mean actuator power included (``sampled_power``)."""
    from sim.analysis.stationary import exact_for_config

    return {**exact_for_config(config, controller)["generator"], ex.POWER: sampled_power(config, controller)}


def sampled_power(config, controller: str) -> float:
    """mean(|F (Y1' - Y2')|) of the 1 kHz sampled loop on the generator's lines of ``config``'s ISO road:
    the force's and the travel rate's (jw x the travel's response) variances and covariance, line by line
    as ``sim.analysis.stationary.exact_rms`` sums the mean squares, then ``ex.gaussian_mean_abs_product``."""
    from sim.analysis.preview import sampled_loop
    from sim.analysis.stationary import IsoRoad
    from sim.suite.episode import build_controller

    simulation = config.simulation
    plant = fr.linearise(config.plant, simulation.control_period_s, simulation.timestep_s, simulation.integrator)
    form, ahead = sampled_loop(config, build_controller(config, controller))  # (a preview LQR's feed-forward too)
    road = IsoRoad.from_config(config)
    n, gd = road.lines()
    h = fr.response(plant, form, n * road.speed_m_s, force_ahead=None if ahead is None else ahead(n * road.speed_m_s))
    force, rate = h["force"], 2j * math.pi * n * road.speed_m_s * h["suspension_travel"]
    mean = lambda values: float(np.sum(values * gd) / road.length_m)  # noqa: E731 - as exact_rms's lines
    return ex.gaussian_mean_abs_product(math.sqrt(mean(np.abs(force) ** 2)), math.sqrt(mean(np.abs(rate) ** 2)),
                                        mean(np.real(force * np.conj(rate))))


def verify_point(study, family: str, parameters: dict, objectives) -> list[dict]:
    """One row per objective of a front point: exact, sampled exact, simulated mean and CI, inside."""
    from sim.suite.fast_episode import run_fast_episode
    from sim.suite.seeded_runs import run_bus_seeds

    spec = FAMILIES[family]
    context = context_for(study)
    exact = context.evaluate(spec, parameters, [study.roads[0]], tuple(objectives))[0]
    seeds = range(int(study.verify["seeds"]))
    configs = [design_config(study, family, parameters, seed) for seed in seeds]
    if study.vehicle == "quarter_bus":
        results = [run_fast_episode(config, spec.controller, "iso", seed) for config, seed in zip(configs, seeds)]
    else:  # the seeds batched where that is bit for bit the lean loop
        results = run_bus_seeds(configs, spec.controller, "iso", seeds)
    failed = [f"seed {seed} ({' '.join(str(r.message).split())})" for seed, r in zip(seeds, results) if not r.ok]
    if failed:  # no row from a run that failed: the command stops with one line (sim.cli), exit 1
        road = study.roads[0]
        raise RunsFailedError(f"{family} {parameters} on ISO {road.road_class} at {road.speed_m_s:g} m/s: the "
                              f"verification's runs failed: {', '.join(failed)}")
    runs = [r.metrics if study.vehicle == "quarter_bus" else bus_worst(r.metrics, config)
            for r, config in zip(results, configs)]
    try:
        if study.vehicle == "quarter_bus":
            sampled = sampled_exact(design_config(study, family, parameters, 0), spec.controller)
        else:  # the bus: its sampled loop on each seed's own two-track road lines, averaged as the runs are
            power = ex.POWER in objectives
            seeds = [seed_exact(design_config(study, family, parameters, seed), spec.controller, seed, power)
                     for seed in range(int(study.verify["seeds"]))]
            sampled = {name: float(np.mean([e[name] for e in seeds])) if name in seeds[0] else math.nan
                       for name in objectives}
    except fr.UnstableLoopError:  # stable as searched (the continuous loop), not at 1 kHz: no sampled value,
        sampled, unstable = dict.fromkeys(objectives, math.nan), True  # and no value the runs can sit inside
    else:
        unstable = False
    rows = []
    for name in [n for n in objectives if n in runs[0]]:  # the bus's metrics have no unweighted seat RMS
        values = np.array([m[name] for m in runs], dtype=float)
        mean = float(values.mean())
        reference = math.nan if unstable else sampled[name] if math.isfinite(sampled[name]) else exact[name]
        half = float(stats.t.ppf(0.975, len(values) - 1) * values.std(ddof=1) / math.sqrt(len(values))) \
            if len(values) > 1 else math.nan
        rows.append({"family": family, "objective": name, "exact": exact[name], "sampled_exact": sampled[name],
                     "simulated_mean": mean, "ci95_half": half, "seeds": len(values),
                     "inside": bool(abs(mean - reference) <= half) if math.isfinite(half) else False,
                     "sim_over_exact": mean / exact[name] - 1.0 if exact[name] else math.nan,
                     "sim_over_sampled": mean / sampled[name] - 1.0 if sampled[name] else math.nan,
                     **{f"param_{k}": v for k, v in parameters.items()}})
    return rows


def verify_point_kept(study, family: str, parameters: dict, objectives) -> list[dict]:
    """``verify_point``, or, where the design's runs failed, one row per objective with no value (NaN, ``seeds``
    0, not inside): a study keeps its fronts and says which point failed (``sim.design``'s verification; the
    nine-road tables, whose verdicts rest on the runs, stop instead)."""
    try:
        return verify_point(study, family, parameters, objectives)
    except RunsFailedError:
        return [{"family": family, "objective": name, "exact": math.nan, "sampled_exact": math.nan,
                 "simulated_mean": math.nan, "ci95_half": math.nan, "seeds": 0, "inside": False,
                 "sim_over_exact": math.nan, "sim_over_sampled": math.nan,
                 **{f"param_{k}": v for k, v in parameters.items()}} for name in objectives]


def seed_exact(config, controller: str, seed: int, power: bool = False) -> dict[str, float]:
    """The bus's 1 kHz sampled loop on the lines of seed ``seed``'s two-track road (``sim.analysis.stationary_sampled``'s
    "generator" values: exact over the run's road, whatever its phases), as ``bus_worst`` takes the worst; the
    corners' summed mean actuator power only when ``power`` (as the study checks it)."""
    from sim.analysis.stationary_sampled import POWER, exact_bus_sampled

    metrics = exact_bus_sampled(config, seed, controller)["generator"]
    if not power:
        metrics = {k: v for k, v in metrics.items() if not k.endswith(POWER)}
    return bus_worst(metrics, config)


def bus_worst(metrics: dict, config) -> dict:
    """The bus's metrics as the design's objectives: the worst seat's (Wk) RMS acceleration, the worst corner's
    RMS travel, tyre deflection, tyre load ratio and force, and the corners' summed mean actuator power
    (``sim.design.bus``)."""
    from models.bus import CORNERS
    from sim.analysis.seats import seat_positions_m

    seats = list(seat_positions_m(config))
    out = {"wk_rms_body_acc_m_s2": max(metrics[f"seat_{s}_wk_rms_m_s2"] for s in seats)}  # (no unweighted seat RMS)
    for name in ("rms_suspension_travel_m", "rms_tyre_deflection_m", "rms_tyre_load_ratio", "rms_force_n"):
        keys = [f"{c}_{name}" for c in CORNERS[config.run.vehicle]]
        if all(k in metrics for k in keys):
            out[name] = max(metrics[k] for k in keys)
    keys = [f"{c}_{ex.POWER}" for c in CORNERS[config.run.vehicle]]
    if all(k in metrics for k in keys):
        out[ex.POWER] = float(sum(metrics[k] for k in keys))  # summed, as sim.batch's total_mean_actuator_power_w
    return out


def simulated_reference(study, controller: str, objectives) -> dict:
    """{objective: mean over the verification seeds} of ``controller`` as the config ships it (the NN:
    nonlinear and learning on line, so it has no exact value), simulated on the study's first road."""
    from sim.design.files import road_config
    from sim.suite.fast_episode import run_fast_episode

    runs = [run_fast_episode(road_config(study, controller, seed=seed), controller, "iso", seed).metrics
            for seed in range(int(study.verify["seeds"]))]
    return {name: float(np.mean([m[name] for m in runs])) for name in objectives}


def objectives_checked(study) -> tuple[str, ...]:
    """The study's objectives and its constraints' (each once), all with a metrics.json name."""
    names = list(study.objectives) + [c.objective for c in study.constraints]
    return tuple(dict.fromkeys(n for n in names if n in ex.DESIGN_OBJECTIVES))
