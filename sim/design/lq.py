"""The LQ trade-off limit (Hrovat 1997): full-state LQR swept over its weights.

On a road whose velocity is white (ISO 8608 waviness 2 without band limits), the stationary
quadratic cost q_a E[Y1''^2] + q_s E[travel^2] + q_t E[tyre deflection^2] + q_f E[F^2] of any causal
controller is at least that of the LQR with these weights (the road velocity is the unpredictable
disturbance, the state is measured: the full-information H2 problem). The project's ``lqr``
(controllers/lqr.py) is that LQR: its tyre-deflection estimator's error is a mode the road does not
excite, so its stationary response is the full-state one. ``lq_optimum`` gives J*(q); ``lq_front``
sweeps the references (acc_ref fixed at 1 m/s^2, the rest on log grids) and evaluates every design
on a study's roads and objectives, the front drawn in every figure. On a band-limited ISO road or
for Wk-weighted acceleration and the tyre load ratio the swept LQR is a reference curve, not a
proven bound (the bound would need the Wk and road-shaping filters' states in the design model).

On the half and full bus the swept law is the whole-vehicle ``full_lqr`` (``front_family``) over the same
references, each design scored by the bus's exact evaluation (``sim.design.bus``) on the study's road: a
reference curve, never a bound, even on the white-velocity road, since the rear wheels meet the front wheels'
road wheelbase / v later and a causal law can use that (the bus's LQ limit with the front wheels' road in a
delay line is ``sim.design.bus_lq``, on the held white road and in the quadratic cost only).
"""

from __future__ import annotations

import itertools

import numpy as np

from sim.design import exact as ex
from sim.design.families import FAMILIES, Context

QUADRATIC = ("rms_body_acc_m_s2", "rms_suspension_travel_m", "rms_tyre_deflection_m", "rms_force_n")
TRAVEL_REFS_M = np.geomspace(1e-3, 1.0, 10)
TYRE_REFS_M = np.geomspace(1e-4, 1e-1, 6)
FORCE_REFS_N = np.geomspace(1e2, 1e5, 8)


def references(weights) -> dict[str, float]:
    """LQR references (Bryson: ref = 1 / sqrt(weight)) of (q_a, q_s, q_t, q_f)."""
    q_a, q_s, q_t, q_f = (float(w) for w in weights)
    return {"acc_ref_m_s2": q_a**-0.5, "travel_ref_m": q_s**-0.5, "tyre_ref_m": q_t**-0.5, "force_ref_n": q_f**-0.5}


def quadratic_cost(mean_squares: np.ndarray, weights) -> float:
    return float(np.dot(np.asarray(weights, dtype=float), mean_squares))


def mean_squares(context: Context, family: str, values: dict[str, float], road: ex.Road) -> np.ndarray:
    """(E[Y1''^2], E[travel^2], E[tyre^2], E[F^2]) of a design on ``road`` (the quadratic objectives)."""
    plant, form = context.design(FAMILIES[family], values)
    loop = ex.closed_loop(plant, form, context.static_load_n, QUADRATIC)
    if np.max(np.linalg.eigvals(loop.a).real) >= 0.0:
        raise ValueError(f"{family} {values}: the closed loop is unstable (no stationary statistics)")
    return ex.road_mean_squares(loop, road)


def lq_optimum(context: Context, weights, road: ex.Road) -> float:
    """J*(q): the cost of the LQR designed for ``weights`` on ``road`` (the bound on the white-velocity road)."""
    values = {**FAMILIES["lqr"].defaults(context.config), **references(weights)}
    return quadratic_cost(mean_squares(context, "lqr", values, road), weights)


def front_family(vehicle: str) -> str:
    """The family the LQ front sweeps: the quarter bus's ``lqr``, the half and full bus's ``full_lqr``."""
    return "lqr" if vehicle == "quarter_bus" else "full_lqr"


def lq_designs(context: Context, family: str = "lqr"):
    """The swept LQR references (acc_ref 1 m/s^2), every one a design of ``family`` (``lqr`` or ``full_lqr``:
    the same four references)."""
    base = FAMILIES[family].defaults(context.config)
    for travel, tyre, force in itertools.product(TRAVEL_REFS_M, TYRE_REFS_M, FORCE_REFS_N):
        yield {**base, "acc_ref_m_s2": 1.0, "travel_ref_m": float(travel), "tyre_ref_m": float(tyre),
               "force_ref_n": float(force)}


def lq_front(context: Context, study) -> list[dict]:
    """[{"parameters", "objectives"}] of the swept LQR (``front_family``) on ``study``'s roads, its non-dominated
    stable designs in the study's objectives (constraints not applied: the limit is drawn whole)."""
    from sim.design.search import pareto_mask, score

    family = front_family(study.vehicle)
    rows = []
    for values in lq_designs(context, family):
        result = score(context, study, family, values)
        if result["stable"]:
            rows.append({"parameters": values, "objectives": result["objectives"],
                         "constraints": result["constraints"]})
    if not rows:
        return []
    mask = pareto_mask(np.array([[r["objectives"][o] for o in study.objectives] for r in rows]))
    chosen = [r for r, k in zip(rows, mask) if k]
    return sorted(chosen, key=lambda r: r["objectives"][study.objectives[0]])
