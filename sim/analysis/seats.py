"""What the passengers feel: ISO 2631-1 comfort and motion sickness at each seat of the bus.

The seats are ``bus.seats`` (name, x_m, y_m from the wheelbase and track midpoint;
x forward, y left). The body is rigid, so a seat at (x_s, y_s) from the centre of
mass (seat place minus ``bus.cg_x_m``, ``bus.cg_y_m``) moves vertically by

    z_s'' = Z'' - x_s theta'' + y_s phi''

(ISO 8855: theta positive nose down, phi positive left side up; the body point
of docs/bus.md), and rolls and pitches with the body (phi'', theta'').

Per seat, ISO 2631-1:1997 (the weightings of ``sim.analysis.comfort``):

- ``wk_rms_m_s2``: a_wz, the RMS of z_s'' through Wk (clause 6, the seat surface's vertical axis);
- ``vdv_m_s1_75``: the fourth-power vibration dose value of the same signal (clause 6.3.2);
- ``vibration_total_m_s2``: the point vibration total value of the axes the model has,
  a_v = sqrt((k_z a_wz)^2 + (k_rx a_wrx)^2 + (k_ry a_wry)^2) (clause 8.2), with the
  multiplying factors of clause 8.2 for the seat surface of a seated person (comfort):
  k_z = 1, k_rx = 0.63 m/rad, k_ry = 0.40 m/rad, a_wrx and a_wry the roll and pitch
  accelerations through We (rad/s^2). The bus model has no fore-aft or lateral
  translation of the seat (the seat's height above the centre of mass would add
  h theta'' and -h phi''; the issue asks the vertical and the rotational axes), so those
  two terms are not in the sum;
- ``msdv_m_s1_5``: the motion sickness dose value of the vertical axis (Annex D),
  MSDV_z = sqrt(integral of a_wf^2 dt), a_wf = z_s'' through Wf; for the episode's length.

The rotational values a_wrx and a_wry are the body's (the same at every seat):
``we_rms_roll_acc_rad_s2`` and ``we_rms_pitch_acc_rad_s2``. The half bus has no roll.
Every weighted signal starts from rest with the trace (the bus starts at rest).
"""

from __future__ import annotations

import numpy as np

from sim.analysis import comfort

# ISO 2631-1:1997 clause 8.2: the multiplying factors of the seat surface, seated, for comfort.
K_Z, K_ROLL_M_RAD, K_PITCH_M_RAD = 1.0, 0.63, 0.40

SEAT_METRICS = {  # name -> (unit, title)
    "wk_rms_m_s2": ("m/s^2", "Wk RMS m/s2"),
    "vdv_m_s1_75": ("m/s^1.75", "VDV m/s1.75"),
    "vibration_total_m_s2": ("m/s^2", "total value m/s2"),
    "msdv_m_s1_5": ("m/s^1.5", "MSDV m/s1.5"),
}
BODY_ROTATION_METRICS = {
    "we_rms_pitch_acc_rad_s2": ("rad/s^2", "pitch_acc"),
    "we_rms_roll_acc_rad_s2": ("rad/s^2", "roll_acc"),
}


def seat_positions_m(config) -> dict[str, tuple[float, float]]:
    """{seat: (x_s, y_s)}, m, from the centre of mass (the seat's place minus the centre of mass's)."""
    bus = config.bus
    return {seat.name: (seat.x_m - bus.cg_x_m, seat.y_m - bus.cg_y_m) for seat in bus.seats}


def seat_acceleration(trace, x_m: float, y_m: float) -> np.ndarray:
    """z_s''(t) = Z'' - x theta'' + y phi'' at (x, y) from the centre of mass, m/s^2 (no roll: half bus)."""
    acc = trace["Z_acc"] - x_m * trace["pitch_acc"]
    if "roll_acc" in trace.columns:
        acc = acc + y_m * trace["roll_acc"]
    return acc


def metric_names(config, roll: bool = True) -> list[str]:
    names = [f"seat_{seat}_{name}" for seat in seat_positions_m(config) for name in SEAT_METRICS]
    return [n for n in BODY_ROTATION_METRICS if roll or "roll" not in n] + names


def metric_units(config, roll: bool = True) -> dict[str, str]:
    """Every seat metric's name with its unit (for ``metrics.json``)."""
    units = {name: unit for name, (unit, _) in BODY_ROTATION_METRICS.items() if roll or "roll" not in name}
    units.update({f"seat_{seat}_{name}": unit for seat in seat_positions_m(config)
                  for name, (unit, _) in SEAT_METRICS.items()})
    return units


def compute(trace, config) -> dict[str, float]:
    """Every figure of the module text: the body's We-weighted rotations, then per seat ``seat_<name>_<metric>``."""
    t = np.asarray(trace.t, dtype=float)
    if len(t) < 2:
        return {name: None for name in metric_names(config, "roll_acc" in trace.columns)}
    dt = float(t[1] - t[0])
    fs = 1.0 / dt
    roll = "roll_acc" in trace.columns

    def rms(x):
        return float(np.sqrt(np.mean(x**2)))

    values = {"we_rms_pitch_acc_rad_s2": rms(comfort.weighted_acceleration(trace["pitch_acc"], fs, "We"))}
    if roll:
        values["we_rms_roll_acc_rad_s2"] = rms(comfort.weighted_acceleration(trace["roll_acc"], fs, "We"))
    rotation_sq = (K_PITCH_M_RAD * values["we_rms_pitch_acc_rad_s2"]) ** 2 + (
        (K_ROLL_M_RAD * values["we_rms_roll_acc_rad_s2"]) ** 2 if roll else 0.0)
    for seat, (x, y) in seat_positions_m(config).items():
        acc = seat_acceleration(trace, x, y)
        a_wk = comfort.weighted_acceleration(acc, fs, "Wk")
        a_wf = comfort.weighted_acceleration(acc, fs, "Wf")
        wk = rms(a_wk)
        values[f"seat_{seat}_wk_rms_m_s2"] = wk
        values[f"seat_{seat}_vdv_m_s1_75"] = float(np.sum(comfort.fourth_powers(a_wk)) * dt) ** 0.25
        values[f"seat_{seat}_vibration_total_m_s2"] = float(np.sqrt((K_Z * wk) ** 2 + rotation_sq))
        values[f"seat_{seat}_msdv_m_s1_5"] = float(np.sqrt(np.sum(a_wf**2) * dt))
    return values


def seat_table(metrics: dict, config) -> str:
    """A markdown table: a row per seat (its place, Wk RMS, VDV, total value, MSDV), then the We rotations."""
    from sim.analysis.report import markdown

    def cell(value, digits=4):
        return "-" if value is None else f"{value:.{digits}g}"

    rows = []
    for seat in config.bus.seats:
        rows.append([seat.name, f"{seat.x_m:g}", f"{seat.y_m:g}",
                     *(cell(metrics.get(f"seat_{seat.name}_{name}")) for name in SEAT_METRICS)])
    table = markdown(["seat", "x m", "y m", *(title for _, title in SEAT_METRICS.values())], rows, {0})
    rotations = [f"We RMS {axis.split('_')[0]} acc {cell(metrics[name])} rad/s2"
                 for name, (_, axis) in BODY_ROTATION_METRICS.items() if name in metrics]
    return (f"{table}\n\nISO 2631-1 at each seat: Wk vertical z_s'' = Z'' - x theta'' + y phi'' (x, y from the "
            f"centre of mass); total value sqrt(a_wz^2 + (0.63 a_wrx)^2 + (0.4 a_wry)^2); MSDV of Wf (Annex D); "
            f"{', '.join(rotations)}")


def seat_comparison_table(results, config) -> str:
    """Several episodes (``--ctrl all``): a row per controller, each seat's Wk RMS, then the worst seat's
    figures (the largest Wk RMS, and the largest VDV, total value and MSDV over the seats)."""
    from sim.analysis.report import markdown

    names = [seat.name for seat in config.bus.seats]
    rows = []
    for result in results:
        m = result.metrics if result.ok else {}
        worst = [max((m[f"seat_{s}_{metric}"] for s in names), default=None) if m else None for metric in SEAT_METRICS]
        rows.append([result.controller, *(f"{m[f'seat_{s}_wk_rms_m_s2']:.4g}" if m else "-" for s in names),
                     *("-" if v is None else f"{v:.4g}" for v in worst)])
    header = ["controller", *(f"{s} Wk" for s in names), *(f"max {title}" for _, title in SEAT_METRICS.values())]
    return (f"{markdown(header, rows, {0})}\n\nISO 2631-1 at each seat (docs/ride.md); the last columns: "
            "each seat's Wk RMS (m/s2), then the largest over the seats; each controller's metrics.json holds every seat's figures")
