"""The study's summary (summary.md): the constraints and their sources, each family's search, its best
values, and the equal-budget verdicts: the best Wk RMS body acceleration of each family among its
feasible designs at no more than the passive bus's RMS travel, and at no more than a fixed RMS force."""

from __future__ import annotations

import math

FORCE_BUDGETS_N = (1000.0, 2000.0, 5000.0)
WK = "wk_rms_body_acc_m_s2"
TRAVEL = "rms_suspension_travel_m"
FORCE = "rms_force_n"


def best_under(rows: list[dict], budget: dict[str, float], target: str = WK) -> float:
    """min of ``target`` over ``rows`` (dicts of objectives) with every budget key at most its value; nan if none."""
    values = [r[target] for r in rows if all(r[k] <= v * (1 + 1e-12) for k, v in budget.items())]
    return min(values) if values else math.nan


def verdicts(feasible: dict[str, list[dict]], passive: dict) -> list[dict]:
    """[{family, at_passive_travel, at_force_<N>}]: the best Wk at each budget (rows: objectives of feasible designs)."""
    out = []
    for family, rows in feasible.items():
        row = {"family": family, "at_passive_travel": best_under(rows, {TRAVEL: passive[TRAVEL]})}
        for budget in FORCE_BUDGETS_N:
            row[f"at_force_{budget:g}_n"] = best_under(rows, {FORCE: budget})
        out.append(row)
    return out


def _dominates(a: list[float], b: list[float]) -> bool:
    return all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b))


def bus_lq_line(study, lq_rows: list[dict], fronts: dict, passive: dict) -> str:
    """What docs/design.md quotes of the bus's LQ line (``lq_rows``: ``sim.design.lq.lq_front``'s): its points and
    feasible ones, per family how many front points lie below it (dominate a point of it in the study's
    objectives), and its best feasible Wk at the passive bus's travel and at each force budget."""
    feasible = [r["objectives"] for r in lq_rows if all(m <= 0.0 for m in r["constraints"].values())]
    line = [[r["objectives"][o] for o in study.objectives] for r in lq_rows]
    below = []
    for family, rows in fronts.items():
        points = [[r["objectives"][o] for o in study.objectives] for r in rows]
        count = sum(any(_dominates(p, q) for q in line) for p in points)
        below.append(f"{family} {count} of {len(points)}")
    budgets = [f"at passive travel {_cell(best_under(feasible, {TRAVEL: passive[TRAVEL]}))}"]
    budgets += [f"at RMS force <= {b / 1000:g} kN {_cell(best_under(feasible, {FORCE: b}))}" for b in FORCE_BUDGETS_N]
    return (f"The line: {len(lq_rows)} points, {len(feasible)} feasible; front points below it (no worse in every "
            f"objective than one of its points, better in one): {', '.join(below)}; its best feasible Wk: "
            f"{', '.join(budgets)}.")


def _cell(value: float, digits: int = 4) -> str:
    return "-" if not math.isfinite(value) else f"{value:.{digits}g}"


def _percent(value: float) -> str:
    return "-" if not math.isfinite(value) else f"{value * 100:+.2f} %"


def nonlinear_line(study) -> str:
    """What a study on a nonlinear plant does instead of the exact statistics (``sim.design.simulated``)."""
    switches = ", ".join(f"nonlinear.{s}" for s in study.nonlinear)
    return (f"Nonlinear plant ({switches}): every family is searched on simulation alone (the verification's "
            f"{study.verify['seeds']} seed(s) of {study.verify['duration_s']:g} s per design and road), not by the "
            "linear exact statistics; no LQ front, nothing to verify.")


def markdown(study, counts: dict, fronts: dict, references: list[dict], verdict_rows: list[dict],
             verification: list[dict], lq_count: int, lq_rows: list[dict] | None = None) -> str:
    """The summary's text; ``lq_rows`` (the bus's LQ front, with ``references[0]`` the passive bus) adds
    ``bus_lq_line`` (the quarter bus's text is unchanged)."""
    roads = [r.label + f" (waviness {r.waviness:g})" for r in study.roads]
    roads += [f"{r.label}, simulated" for r in study.transient_roads]
    lines = [f"# Design study {study.name}", "", f"Study file: `{study.source}`; vehicle {study.vehicle}; roads: "
             + "; ".join(roads) + ".", "",
             "Objectives (each the worst over the roads): " + ", ".join(f"`{o}`" for o in study.objectives) + ".", ""]
    lines += ["| constraint | sigmas x RMS <= limit | source |", "|---|---|---|"]
    lines += [f"| {c.name} | {c.sigmas:g} x `{c.objective}` <= {c.limit:g} | {c.source} |" for c in study.constraints]
    if not study.constraints:
        lines.append("| (none) | | |")
    lines += ["", "| family | trials | stable | feasible | front points |", "|---|---|---|---|---|"]
    lines += [f"| {f} | {c['trials']} | {c['stable']} | {c['feasible']} | {len(fronts.get(f, []))} |"
              for f, c in counts.items()]
    bus = study.vehicle != "quarter_bus"
    if study.nonlinear:
        lines += ["", nonlinear_line(study)]
    if study.nonlinear:
        lq_line = "LQ front: none (the plant is nonlinear: the LQ limit is the linear plant's)."
    elif study.transient_roads:
        lq_line = "LQ front: none (transient objectives are simulated: the LQ limit is the stationary objectives')."
    elif bus:
        lq_line = (f"LQ front: {lq_count} non-dominated of the swept whole-vehicle LQR (full_lqr) designs "
                   "(sim.design.lq): a reference curve, not a bound (the rear wheels meet the front wheels' road "
                   "later; the bus's LQ limit is sim.design.bus_lq's); objectives: the worst seat's, the worst "
                   "corner's.")
        if lq_rows and WK in study.objectives and TRAVEL in study.objectives and references:
            lq_line += "\n\n" + bus_lq_line(study, lq_rows, fronts, references[0]["objectives"])
    else:
        lq_line = f"LQ front: {lq_count} non-dominated of the swept full-state LQR designs (sim.design.lq)."
    lines += ["", lq_line, ""]
    columns = study.objectives if study.transient_roads else (WK, TRAVEL, "rms_tyre_load_ratio", FORCE)
    how = "the stationary objectives exact, the transient ones simulated" if study.transient_roads else \
        "exact; the NN as shipped simulated in MuJoCo"
    if study.nonlinear:
        how = "all simulated in MuJoCo on the nonlinear plant"
    lines += ["Reference points (the config's own gains: the paper's PID family of Section 4, the shipped "
              f"skyhook, LQR; {how}):", "", "| point | " + " | ".join(f"`{o}`" for o in columns)
              + " |", "|---" * (len(columns) + 1) + "|"]
    for ref in references:
        o = ref["objectives"]
        lines.append(f"| {ref['label']} | " + " | ".join("not settled" if o.get(k, 0.0) >= 1e9 else
                                                         _cell(o.get(k, math.nan)) for k in columns) + " |")
    if verdict_rows:
        lines += ["", "Equal budgets: the best Wk RMS body acceleration (m/s^2) of each family's feasible designs "
                  "at no more than the passive bus's RMS travel, and at no more than an RMS force:", "",
                  "| family | at passive travel | " + " | ".join(f"RMS force <= {b / 1000:g} kN" for b in FORCE_BUDGETS_N)
                  + " |", "|---|---|" + "---|" * len(FORCE_BUDGETS_N)]
        for row in verdict_rows:
            lines.append(f"| {row['family']} | {_cell(row['at_passive_travel'])} | "
                         + " | ".join(_cell(row[f"at_force_{b:g}_n"]) for b in FORCE_BUDGETS_N) + " |")
    if verification:
        inside = sum(r["inside"] for r in verification)
        held = "the exact value of the sampled loop on their seeds' own two-track road lines" if bus \
            else "the exact value of the sampled loop"
        second = "sampled exact"
        from sim.design.families import FAMILIES

        sampled = sorted({r["family"] for r in verification if FAMILIES[r["family"]].sampled_only})
        search = "the search's continuous value" + (f"; {', '.join(sampled)}'s the 1 kHz loop's" if sampled else "")
        lines += ["", f"MuJoCo verification: {inside} of {len(verification)} simulated values hold {held} in their "
                  f"95 % interval (verification.csv; exact: {search}):", ""] + verification_table(verification, second)
    return "\n".join(lines) + "\n"


def verification_table(verification: list[dict], second: str) -> list[str]:
    """The lines of the verification's table (``verify.verify_point``'s rows; ``second``: the name of the
    reference the interval is checked against, "sampled exact")."""
    lines = [f"| family | objective | exact | {second} | simulated | 95 % CI +- | sim / exact - 1 "
             f"| sim / {second.split()[0]} - 1 | inside |", "|---|---|---|---|---|---|---|---|---|"]
    for r in verification:
        lines.append(f"| {r['family']} | `{r['objective']}` | {_cell(r['exact'], 5)} | {_cell(r['sampled_exact'], 5)} "
                     f"| {_cell(r['simulated_mean'], 5)} | {_cell(r['ci95_half'], 3)} | "
                     f"{_percent(r['sim_over_exact'])} | {_percent(r['sim_over_sampled'])} | "
                     f"{'yes' if r['inside'] else 'no'} |")
    return lines
