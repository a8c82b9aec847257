"""``sim.analysis.metrics.compute`` for every copy of a batched episode at once.

Computing the metrics copy by copy costs about forty small numpy calls per
copy, a fifth of the batched episode's ``mj_step`` time. Here each numpy call
runs over all copies (rows of (copies, steps) arrays, each row contiguous), so
that every row goes through the same arithmetic in the same order as the
one-copy function: element-wise operations and sosfilt's recursion are the
same per element, and a reduction along a contiguous row sums it as numpy sums
a 1-D array. The results equal ``compute``'s bit for bit (a test checks every
metric), which is what keeps batched and single results the same.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import signal

from sim.analysis.comfort import fourth_powers, weighting_filter
from sim.analysis.metrics import METRICS, SETTLING_BAND


def compute_rows(t: np.ndarray, W: np.ndarray, W_dot: np.ndarray, Y1: np.ndarray, Y1_dot: np.ndarray,
                 Y2: np.ndarray, Y2_dot: np.ndarray, F: np.ndarray, body_acc: np.ndarray, road_height_m: float,
                 k2: np.ndarray, c2: np.ndarray, static_tyre_load_n: np.ndarray) -> list[dict[str, float | None]]:
    """The metrics of ``METRICS`` for each copy, as ``sim.analysis.metrics.compute`` gives them.

    Args:
        t, W, W_dot: the rows' times and road, shared by every copy, shape (steps,).
        Y1, Y1_dot, Y2, Y2_dot, F, body_acc: one row per copy, shape (copies, steps), C order.
        road_height_m: the road's reference height, m (> 0).
        k2, c2, static_tyre_load_n: each copy's tyre stiffness (N/m), damping (N s/m) and
            (m1 + m2) g (N), shape (copies,).
    """
    steps = len(t)
    if steps == 0:
        raise ValueError("trace has no rows")
    if not road_height_m > 0:
        raise ValueError(f"road_height_m must be > 0, got {road_height_m!r}")
    k2, c2 = np.asarray(k2, dtype=float)[:, None], np.asarray(c2, dtype=float)[:, None]
    deflection = Y1 - Y2
    abs_deflection = np.abs(deflection)
    peak = np.max(abs_deflection, axis=1)
    tyre_force = k2 * (W - Y2) + c2 * (W_dot - Y2_dot)
    work = np.abs(F[:, :-1] * np.diff(deflection, axis=1))
    columns = {
        "peak_deflection_m": peak,
        "overshoot_pct": 100.0 * peak / road_height_m,
        "rms_body_acc_m_s2": np.sqrt(np.mean(body_acc**2, axis=1)),
        "peak_body_acc_m_s2": np.max(np.abs(body_acc), axis=1),
        "rms_suspension_travel_m": np.sqrt(np.mean(deflection**2, axis=1)),
        "peak_dynamic_tyre_force_n": np.max(np.abs(tyre_force), axis=1),
        "peak_force_n": np.max(np.abs(F), axis=1),
        "actuator_energy_j": np.sum(work, axis=1),
        "rms_tyre_deflection_m": np.sqrt(np.mean((Y2 - W) ** 2, axis=1)),
        "rms_force_n": np.sqrt(np.mean(F**2, axis=1)),
        "mean_actuator_power_w": np.mean(np.abs(F * (Y1_dot - Y2_dot)), axis=1),
    }
    static = np.asarray(static_tyre_load_n, dtype=float)
    columns["rms_tyre_load_ratio"] = np.sqrt(np.mean(tyre_force**2, axis=1))
    columns["tyre_lift_off_fraction"] = np.mean(tyre_force < -static[:, None], axis=1)
    flying = ~(static[:, None] + tyre_force > 0.0)  # sim.analysis.nonlinear.airborne_metrics
    spacing = float(t[1] - t[0]) if steps > 1 else 0.0
    flights = np.count_nonzero(flying[:, 1:] & ~flying[:, :-1], axis=1) + flying[:, 0]
    airborne_rows = np.count_nonzero(flying, axis=1)
    weighted_rms = vdv_sums = None
    if steps >= 2:
        dt = float(t[1] - t[0])
        a_w = signal.sosfilt(weighting_filter("Wk", 1.0 / dt), body_acc, axis=1)
        weighted_rms = np.sqrt(np.mean(a_w**2, axis=1))
        vdv_sums = np.sum(fourth_powers(a_w), axis=1)
    # The last row outside the settling band, per copy (-1: none).
    outside = abs_deflection > SETTLING_BAND * road_height_m
    last_outside = np.where(outside.any(axis=1), steps - 1 - np.argmax(outside[:, ::-1], axis=1), -1)
    results = []
    for i in range(len(peak)):
        values = {name: float(column[i]) for name, column in columns.items()}
        values["rms_tyre_load_ratio"] = values["rms_tyre_load_ratio"] / float(static[i])
        last = int(last_outside[i])
        values["settling_time_s"] = 0.0 if last < 0 else None if last == steps - 1 else float(t[last])
        values["wk_rms_body_acc_m_s2"] = None if weighted_rms is None else float(weighted_rms[i])
        values["vdv_m_s1_75"] = None if vdv_sums is None else float(vdv_sums[i] * dt) ** 0.25
        values["airborne_time_s"] = float(airborne_rows[i]) * spacing
        values["airborne_count"] = float(int(flights[i]))
        results.append({name: values[name] for name in METRICS})
    return results


def bus_rows(traces: Sequence, configs: Sequence, vehicle: str, road_height_m: float,
             column_rows=None) -> list[dict[str, float | None]]:
    """``attach_bus_metrics``' figures (``sim.analysis.metrics.vehicle_metrics`` then ``sim.analysis.seats.compute``)
    for every copy of a batched bus chunk at once, in their order, the same numbers to the last bit.

    Each corner's quarter-bus metrics are ``compute_rows`` over the copies' rows of that corner; the
    body's and the seats' figures are the same expressions over (copies, steps) arrays, each row
    contiguous, so that every reduction sums a row as numpy sums the one-copy column, and sosfilt
    runs its recursion along each row. A test compares every figure with the per-copy functions.

    Args:
        traces: each copy's ``BusTrace`` (equal times and columns: one vehicle).
        configs: each copy's config (its bus: the corners' k2 and c2, the static loads, the seats).
        vehicle: half_bus or full_bus.
        road_height_m: the metrics' reference height, m (the copies' road).
        column_rows: column name -> that column of every copy, (copies, steps) with contiguous rows;
            by default stacked from ``traces``.
    """
    from models import bus as mb
    from models.vehicle import from_bus
    from sim.analysis import metrics, seats
    from sim.suite.vehicles import bus_parameters

    first = traces[0]
    corners, t = tuple(first.corners), np.asarray(first.t, dtype=float)
    if len({tuple(seat.name for seat in config.bus.seats) for config in configs}) != 1:
        raise ValueError("the copies' seats differ: their metrics are computed one copy at a time")
    params = [bus_parameters(config, vehicle) for config in configs]
    statics = [mb.static_spring_forces_n(p) for p in params]
    values: list[dict] = [{} for _ in traces]

    def rows(column: str) -> np.ndarray:
        if column_rows is not None:
            return column_rows(column)
        return np.stack([trace[column] for trace in traces])

    for corner in corners:
        corner_rows = compute_rows(
            t, *(rows(f"{name}_{corner}") for name in ("W", "W_dot", "Y1", "Y1_dot", "Y2", "Y2_dot", "F", "body_acc")),
            road_height_m, [p.corners[corner].k2 for p in params], [p.corners[corner].c2 for p in params],
            [static[corner][1] for static in statics])
        for copy, row in zip(values, corner_rows):
            copy.update({f"{corner}_{name}": value for name, value in row.items()})
    for name in metrics.body_metric_names(from_bus(params[0])):
        column = rows(metrics.BODY_METRICS[name][0])
        figures = np.sqrt(np.mean(column**2, axis=1)) if name.startswith("rms") else np.max(np.abs(column), axis=1)
        for copy, figure in zip(values, figures):
            copy[name] = float(figure)
    if len(t) < 2:
        for copy, config in zip(values, configs):
            copy.update({name: None for name in seats.metric_names(config, "roll_acc" in first.columns)})
        return values
    _seat_rows(values, traces, configs, t, rows)
    return values


def _seat_rows(values, traces, configs, t, rows) -> None:
    """``sim.analysis.seats.compute`` of every copy into ``values`` (see ``bus_rows``)."""
    from sim.analysis import comfort, seats

    dt = float(t[1] - t[0])
    fs = 1.0 / dt
    roll = "roll_acc" in traces[0].columns

    def rms(x):
        return np.sqrt(np.mean(x**2, axis=1))

    pitch_we = rms(comfort.weighted_acceleration(rows("pitch_acc"), fs, "We"))
    roll_we = rms(comfort.weighted_acceleration(rows("roll_acc"), fs, "We")) if roll else None
    rotation_sq = []
    for i, copy in enumerate(values):
        copy["we_rms_pitch_acc_rad_s2"] = float(pitch_we[i])
        if roll:
            copy["we_rms_roll_acc_rad_s2"] = float(roll_we[i])
        rotation_sq.append((seats.K_PITCH_M_RAD * copy["we_rms_pitch_acc_rad_s2"]) ** 2 + (
            (seats.K_ROLL_M_RAD * copy["we_rms_roll_acc_rad_s2"]) ** 2 if roll else 0.0))
    positions = [seats.seat_positions_m(config) for config in configs]
    heave, pitch = rows("Z_acc"), rows("pitch_acc")
    roll_acc = rows("roll_acc") if roll else None
    for seat in positions[0]:
        x = np.array([[p[seat][0]] for p in positions])
        acc = heave - x * pitch  # seats.seat_acceleration, each row with its copy's lever arms
        if roll:
            acc = acc + np.array([[p[seat][1]] for p in positions]) * roll_acc
        a_wk = comfort.weighted_acceleration(acc, fs, "Wk")
        a_wf = comfort.weighted_acceleration(acc, fs, "Wf")
        wk, vdv, msdv = rms(a_wk), np.sum(comfort.fourth_powers(a_wk), axis=1), np.sum(a_wf**2, axis=1)
        for i, copy in enumerate(values):
            copy[f"seat_{seat}_wk_rms_m_s2"] = float(wk[i])
            copy[f"seat_{seat}_vdv_m_s1_75"] = float(vdv[i] * dt) ** 0.25
            copy[f"seat_{seat}_vibration_total_m_s2"] = float(np.sqrt((seats.K_Z * float(wk[i])) ** 2 + rotation_sq[i]))
            copy[f"seat_{seat}_msdv_m_s1_5"] = float(np.sqrt(msdv[i] * dt))
