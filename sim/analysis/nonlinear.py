"""The nonlinear quarter bus solved without MuJoCo: the independent reference of tyre lift-off.

The tyre pushes but cannot pull. With d = d0 - (Y2 - W) its compression (d0 the
static one, (m1 + m2) g / k2), the total tyre force is

    Ft = max(0, k2 d + c2 d')

so the wheel leaves the road when k2 d + c2 d' would fall below zero, flies
with no tyre force, and lands when it would push again. The motion, in
deviations from the rest state (gravity and the static loads cancel):

    m1 Y1'' = -c1 (Y1' - Y2') - k1 (Y1 - Y2) + F
    m2 Y2'' =  c1 (Y1' - Y2') + k1 (Y1 - Y2) - F + Ft - (m1 + m2) g

Each control period (F held) is integrated by scipy's DOP853 at rtol 1e-12 in
smooth pieces: an event on k2 d + c2 d' = 0 (solve_ivp's root finder) locates
every lift-off and landing to round-off, and integration restarts there on the
other branch. Nothing here imports MuJoCo.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from models.quarter_bus import (STANDARD_GRAVITY_M_S2, BumpStops, PlantParameters, SemiActiveDamper,
                                SuspensionNonlinearity)
from sim.analysis.reference import station_observation
from sim.roads.base import Road

RTOL, ATOL = 1e-12, 1e-14  # each smooth piece's tolerances (m, m/s)
_MAX_SWITCHES_PER_PERIOD = 50  # a chattering contact would be a bug here, not physics


def bump_stops(nonlinear_config) -> BumpStops | None:
    """The config's ``nonlinear`` section as the model's stops; None when ``bump_stops`` is off."""
    if not nonlinear_config.bump_stops:
        return None
    return BumpStops(nonlinear_config.compression_travel_m, nonlinear_config.rebound_travel_m,
                     tuple(nonlinear_config.stop_stiffness_n_m), nonlinear_config.stop_stage_spacing_m)


def stop_metrics(t, deflection: np.ndarray, stops: BumpStops) -> dict[str, float]:
    """``stop_hits`` (separate runs of rows beyond either stop) and ``peak_stop_force_n``
    (max |stop force| over the rows, from the stops' law on the recorded Y1 - Y2)."""
    s = np.asarray(deflection, dtype=float)
    beyond = (s < -stops.compression_m) | (s > stops.rebound_m)
    hits = int(np.count_nonzero(beyond[1:] & ~beyond[:-1])) + int(bool(beyond[:1].any()))
    force = np.abs(stops.force_n(s))
    return {"stop_hits": float(hits), "peak_stop_force_n": float(np.max(force)) if force.size else 0.0}


def suspension_nonlinearity(nonlinear_config) -> SuspensionNonlinearity | None:
    """The config's hardening spring and asymmetric damper; None when both are off."""
    n = nonlinear_config
    if not (n.spring_hardening or n.damper_asymmetric or n.damper_quadratic):
        return None
    return SuspensionNonlinearity(n.spring_epsilon_1_m2 if n.spring_hardening else None, n.spring_table_start_m,
                                  n.spring_table_step_m, n.spring_table_stages,
                                  n.damper_rebound_ratio if n.damper_asymmetric else None,
                                  n.damper_quadratic_n_s2_m2 if n.damper_quadratic else None,
                                  n.damper_quadratic_table_step_m_s, n.damper_quadratic_table_stages)


def semi_active_damper(nonlinear_config) -> SemiActiveDamper | None:
    """The config's semi-active damper (``nonlinear.semi_active``); None when it is off."""
    n = nonlinear_config
    if not n.semi_active:
        return None
    return SemiActiveDamper(n.semi_active_c_min_n_s_m, n.semi_active_c_max_n_s_m, n.semi_active_response_time_s)


def _scalar_law(law: BumpStops) -> Callable[[float], float]:
    """``law.force_n`` for one float, from the law's stages: stage i pushes back by k (bound - s)
    outside its band [low, high]. Where the bands widen stage by stage (each engages farther out),
    the first band that holds s holds it for every later stage too, and the sum stops there."""
    stages = law.stages()
    nested = all(b[0] <= a[0] and b[1] >= a[1] for a, b in zip(stages, stages[1:]))

    def force(s: float) -> float:
        total = 0.0
        for low, high, k in stages:
            if s < low:
                total = total - k * (s - low)
            elif s > high:
                total = total - k * (s - high)
            elif nested:
                break
        return total
    return force


def total_tyre_force_n(k2: float, c2: float, static_load_n: float, W, W_dot, Y2, Y2_dot):
    """The linear tyre's total force k2 d + c2 d', N (negative: it would pull), for arrays or floats.

    ``static_load_n`` is (m1 + m2) g = k2 d0; displacements are deviations from rest.
    """
    return static_load_n + k2 * (np.asarray(W) - Y2) + c2 * (np.asarray(W_dot) - Y2_dot)


def airborne_metrics(t, would_push: np.ndarray) -> dict[str, float]:
    """``airborne_time_s`` (rows where the tyre would not push, times the row spacing) and
    ``airborne_count`` (how many separate runs of such rows): the wheel's flights."""
    flying = ~np.asarray(would_push, dtype=bool)
    spacing = float(t[1] - t[0]) if len(t) > 1 else 0.0
    starts = int(np.count_nonzero(flying[1:] & ~flying[:-1])) + int(bool(flying[:1].any()))
    return {"airborne_time_s": float(np.count_nonzero(flying)) * spacing, "airborne_count": float(starts)}


def simulate_liftoff(plant: PlantParameters, road: Road, control_period_s: float, steps: int,
                     controller: Callable | None = None, force_limit_n: float | None = None,
                     gravity_m_s2: float = STANDARD_GRAVITY_M_S2) -> dict[str, np.ndarray]:
    """``simulate_nonlinear`` with the one-sided tyre alone."""
    return simulate_nonlinear(plant, road, control_period_s, steps, controller, force_limit_n, gravity_m_s2,
                              tyre_liftoff=True)


def simulate_nonlinear(
    plant: PlantParameters,
    road: Road,
    control_period_s: float,
    steps: int,
    controller: Callable | None = None,
    force_limit_n: float | None = None,
    gravity_m_s2: float = STANDARD_GRAVITY_M_S2,
    tyre_liftoff: bool = False,
    stops: BumpStops | None = None,
    suspension: SuspensionNonlinearity | None = None,
    semi_active: SemiActiveDamper | None = None,
) -> dict[str, np.ndarray]:
    """Integrates the nonlinear quarter bus over ``steps`` control periods from rest.

    ``tyre_liftoff``: the one-sided tyre (else the linear one); ``stops``: the bump stops'
    piecewise linear force on s = Y1 - Y2 (+ on the body, - on the wheel), each stage's
    bound a located event, so every piece is smooth. ``semi_active``: the force is the damper's
    -c (Y1' - Y2'), its coefficient c a fifth state, c' = (c_cmd - c) / response time, c_cmd the
    request mapped at the period's start (``SemiActiveDamper.coefficient``), c = c_min at rest. Arguments otherwise as
    ``sim.analysis.reference.simulate`` on the quarter bus. Returns the same arrays at the period starts
    (t, Y1, Y1_dot, Y2, Y2_dot, F, body_acc) and ``events``: (time s, 1.0 at a landing /
    0.0 at a lift-off), located by the root finder.
    """
    m1, m2, k1, k2, c1, c2 = plant.m1, plant.m2, plant.k1, plant.k2, plant.c1, plant.c2
    static = (m1 + m2) * gravity_m_s2
    table = suspension.spring_table(k1) if suspension is not None else None
    extra_damping = suspension.extra_rebound_damping(c1) if suspension is not None else 0.0
    damper = suspension.damper_table() if suspension is not None else None  # the quadratic damper, in s'
    laws = [law for law in (stops, table) if law is not None]
    bounds = [b for law in laws for low, high, _ in law.stages() for b in (low, high)]
    # Bounds in s' (the rates change there): the two-rate damper's 0 and the quadratic table's knots.
    rate_bounds = sorted({0.0} if extra_damping > 0 else set()) if damper is None else sorted(
        {b for low, high, _ in damper.stages() for b in (low, high)})

    # The right-hand side runs some 10^5 times a run: plain floats, and each piecewise linear law a
    # scalar function of its own stages (``_scalar_law``), not numpy on one number.
    stage_laws = [_scalar_law(law) for law in laws]
    rate_law = _scalar_law(damper) if damper is not None else None
    response_time_s = semi_active.response_time_s if semi_active is not None else None

    def tyre(t, x):
        return total_tyre_force_n(k2, c2, static, road.height(t), road.rate(t), x[2], x[3])

    def derivative(t, x, force, contact, skip):
        y1, v1, y2, v2 = x[:4].tolist()
        s, rate = y1 - y2, v1 - v2
        suspension = k1 * s + c1 * rate
        for law in stage_laws:
            suspension = suspension - law(s)
        if rate > 0.0:
            suspension = suspension + extra_damping * rate
        if rate_law is not None:
            suspension = suspension - rate_law(rate)
        tyre_force = float(tyre(t, x)) if contact else 0.0
        if response_time_s is None:
            return np.array([v1, (-suspension + force) / m1, v2, (suspension - force + tyre_force - static) / m2])
        variable = -x[4] * rate  # the semi-active damper's force; ``force`` is its commanded c here
        return np.array([v1, (-suspension + variable) / m1, v2, (suspension - variable + tyre_force - static) / m2,
                         (force - x[4]) / response_time_s])

    def tyre_event(t, x, force, contact, skip):
        return tyre(t, x)

    tyre_event.terminal = True

    def bound_event(i):
        def event(t, x, force, contact, skip):
            return 1.0 if i in skip else x[0] - x[2] - bounds[i]  # a bound just crossed is not re-found at once
        event.terminal = True
        return event

    def rate_event(i):
        def event(t, x, force, contact, skip):
            return 1.0 if len(bounds) + i in skip else x[1] - x[3] - rate_bounds[i]  # a damper rate changes
        event.terminal = True
        return event

    stop_events = [bound_event(i) for i in range(len(bounds))] + [rate_event(i) for i in range(len(rate_bounds))]
    x = np.zeros(4) if semi_active is None else np.array([0.0, 0.0, 0.0, 0.0, semi_active.c_min_n_s_m])
    contact = True
    previous_acc = np.zeros(2)
    rows = np.zeros((steps, 7))
    events = []
    for k in range(steps):
        t = k * control_period_s
        force = 0.0
        if controller is not None:
            force = float(controller(station_observation(x[0], x[1], previous_acc[0], x[2], x[3], previous_acc[1])))
        if force_limit_n is not None:
            force = min(max(force, -force_limit_n), force_limit_n)
        applied = force
        if semi_active is not None:  # the command is a coefficient; the row holds the damper's force now
            force = semi_active.coefficient(force, x[1] - x[3])
            applied = -x[4] * (x[1] - x[3])
        rows[k] = (t, *x[:4], applied, derivative(t, x, force, contact, ())[1])
        end = (k + 1) * control_period_s
        start, skip = t, frozenset()
        for _ in range(_MAX_SWITCHES_PER_PERIOD):
            tyre_event.direction = -1.0 if contact else 1.0
            active = ([tyre_event] if tyre_liftoff else []) + stop_events
            solution = solve_ivp(derivative, (start, end), x, method="DOP853", rtol=RTOL, atol=ATOL,
                                 args=(force, contact, skip), events=active or None)
            if solution.status != 1:
                x = solution.y[:, -1]
                break
            hit = min((float(times[0]), i) for i, times in enumerate(solution.t_events) if len(times))
            same_instant = hit[0] <= start + 1e-14
            start, which = hit
            x = solution.y_events[which][0]
            if tyre_liftoff and which == 0:
                contact = not contact
                events.append((start, 1.0 if contact else 0.0))
                skip = skip if same_instant else frozenset()
            else:
                # Events that fall on one instant are all set aside until time moves on.
                index = which - (1 if tyre_liftoff else 0)
                skip = (skip | {index}) if same_instant else frozenset({index})
            if start >= end:
                break
        else:
            raise RuntimeError(f"the reference switched over {_MAX_SWITCHES_PER_PERIOD} times in one "
                               f"period at t={t:.4f} s")
        previous_acc = derivative(end, x, force, contact, ())[[1, 3]]
    result = dict(zip(("t", "Y1", "Y1_dot", "Y2", "Y2_dot", "F", "body_acc"), rows.T))
    result["events"] = np.array(events).reshape(-1, 2)
    return result
