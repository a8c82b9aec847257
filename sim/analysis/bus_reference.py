"""The linear half bus (4-DOF) and full bus (7-DOF), solved without MuJoCo: the bus model's reference.

Coordinates (ISO 8855: x forward, y left, z up), each measured from the static
equilibrium: body heave Z, pitch theta (positive nose down), roll phi (positive
left side up; full bus only) about the centre of mass, and each corner's wheel
Y2_c. Corner c's wheel stands at (x_c, y_c) from the centre of mass; the body
point above it is Y1_c = Z - x_c theta + y_c phi. With the suspension force

    f_c = -k1_c (Y1_c - Y2_c) - c1_c (Y1_c' - Y2_c') + F_c

(on the body up, on the wheel down), the equations of motion are

    M       Z''     =  sum_c f_c
    I_yy    theta'' = -sum_c x_c f_c
    I_xx    phi''   =  sum_c y_c f_c
    m2_c    Y2_c''  = -f_c + k2_c (W_c - Y2_c) + c2_c (W_c' - Y2_c')

that is M q'' + C q' + K q = K_W W + C_W W' + B_F F, with the matrices below
written entry by entry from these equations. State x = (q, q'); x' = A x +
B_W W + B_Wd W' + B_F F. F is held over each control period (zero-order hold),
as the simulator applies it; the equations being linear, the motion is the
road's response from rest, integrated once over the run by scipy's DOP853, plus
the held forces' response, exact per period from the matrix exponential
(``sim.analysis.appendix_a.road_response`` and ``held_input_matrices``). Corner positions are computed
here from the wheelbase, track and centre of mass, not taken from the model.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from models.bus import CORNERS, BusParameters
from sim.analysis.appendix_a import held_input_matrices, road_response

# Road of every corner at t: (W_c(t), W_c'(t)), arrays in corner order, m and m/s.
CornerRoad = Callable[[float], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class Equations:
    """M q'' + C q' + K q = K_W W + C_W W' + B_F F, SI units; q named by ``coordinates``."""

    vehicle: str
    corners: tuple[str, ...]
    coordinates: tuple[str, ...]
    positions_m: dict
    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    road_stiffness: np.ndarray
    road_damping: np.ndarray
    force_input: np.ndarray

    @property
    def body_coordinates(self) -> int:
        return 3 if self.vehicle == "full_bus" else 2


def positions_m(params: BusParameters) -> dict[str, tuple[float, float]]:
    """(x_c, y_c) of each wheel from the centre of mass, m (front +x, left +y; half bus y = 0)."""
    a = params.wheelbase_m / 2 - params.cg_x_m   # centre of mass to the front axle
    b = params.wheelbase_m / 2 + params.cg_x_m   # centre of mass to the rear axle
    if params.vehicle == "half_bus":
        return {"fl": (a, 0.0), "rl": (-b, 0.0)}
    left = params.track_m / 2 - params.cg_y_m
    right = params.track_m / 2 + params.cg_y_m
    return {"fl": (a, left), "fr": (a, -right), "rl": (-b, left), "rr": (-b, -right)}


def equations(params: BusParameters) -> Equations:
    """The mass, damping, stiffness and input matrices, written from the equations of motion."""
    corners = CORNERS[params.vehicle]
    full = params.vehicle == "full_bus"
    body = ("Z", "pitch", "roll") if full else ("Z", "pitch")
    nb, nc = len(body), len(corners)
    n = nb + nc
    where = positions_m(params)
    mass = np.zeros((n, n))
    mass[0, 0] = params.mass_kg
    mass[1, 1] = params.pitch_inertia_kg_m2
    if full:
        mass[2, 2] = params.roll_inertia_kg_m2
    k, c = np.zeros((n, n)), np.zeros((n, n))
    k_w, c_w, b_f = np.zeros((n, nc)), np.zeros((n, nc)), np.zeros((n, nc))
    for i, corner in enumerate(corners):
        s = params.corners[corner]
        x, y = where[corner]
        w = nb + i  # this corner's wheel
        mass[w, w] = s.m2
        # Y1_c - Y2_c = Z - x theta + y phi - Y2_c, and the force f_c on each coordinate:
        # +f_c on Z, -x f_c on theta, +y f_c on phi, -f_c on Y2_c.
        lever = {0: 1.0, 1: -x, w: -1.0}
        if full:
            lever[2] = y
        for row, r in lever.items():
            for col, q in lever.items():
                k[row, col] += s.k1 * r * q
                c[row, col] += s.c1 * r * q
            b_f[row, i] = r
        # The tyre: k2 (W_c - Y2_c) + c2 (W_c' - Y2_c') on the wheel.
        k[w, w] += s.k2
        c[w, w] += s.c2
        k_w[w, i] = s.k2
        c_w[w, i] = s.c2
    names = body + tuple(f"Y2_{corner}" for corner in corners)
    return Equations(params.vehicle, corners, names, where, mass, c, k, k_w, c_w, b_f)


def state_matrices(params: BusParameters) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B_W, B_Wd, B_F) of x' = A x + B_W W + B_Wd W' + B_F F, x = (q, q')."""
    eq = equations(params)
    n = len(eq.coordinates)
    inverse = np.diag(1.0 / np.diag(eq.mass))  # the mass matrix is diagonal
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -inverse @ eq.stiffness
    a[n:, n:] = -inverse @ eq.damping
    zeros = np.zeros((n, len(eq.corners)))
    return (a, np.vstack([zeros, inverse @ eq.road_stiffness]), np.vstack([zeros, inverse @ eq.road_damping]),
            np.vstack([zeros, inverse @ eq.force_input]))


@dataclass(frozen=True)
class Mode:
    """One mode of the open-loop bus: its pole (upper half plane), natural frequency and damping ratio."""

    name: str
    pole: complex
    frequency_hz: float
    damping_ratio: float


_PATTERNS = {  # relative signs of the wheels' motion, in corner order -> the wheel-hop mode's name
    ("+", "+"): "in phase", ("+", "-"): "front against rear",
    ("+", "+", "+", "+"): "in phase", ("+", "+", "-", "-"): "front against rear",
    ("+", "-", "+", "-"): "left against right", ("+", "-", "-", "+"): "diagonal (warp)",
}


def _mode_name(eq: Equations, vector: np.ndarray) -> str:
    """Names a mode by where its kinetic energy is: the body's heave, pitch or roll, or the wheels."""
    n = len(eq.coordinates)
    shape = vector[:n]
    energy = np.diag(eq.mass) * np.abs(shape) ** 2
    nb = eq.body_coordinates
    if energy[:nb].sum() >= energy[nb:].sum():
        return {"Z": "heave", "pitch": "pitch", "roll": "roll"}[eq.coordinates[int(np.argmax(energy[:nb]))]]
    wheels = shape[nb:]
    share = energy[nb:] / energy[nb:].sum()
    if share.max() > 0.9:
        return f"wheel hop {eq.corners[int(np.argmax(share))]}"
    reference = wheels[int(np.argmax(np.abs(wheels)))]
    signs = tuple("+" if (w / reference).real >= 0 else "-" for w in wheels)
    first = signs[0]
    signs = tuple(s if first == "+" else {"+": "-", "-": "+"}[s] for s in signs)
    return f"wheel hop, {_PATTERNS.get(signs, ''.join(signs))}"


def modes(params: BusParameters) -> list[Mode]:
    """Every mode of A: heave, pitch, (roll) and one wheel hop per corner, slowest first.

    A complex pair is one mode (its pole with positive imaginary part is kept); an
    overdamped mode's two real poles are two entries with the same name.
    """
    eq = equations(params)
    values, vectors = np.linalg.eig(state_matrices(params)[0])
    found = []
    for value, vector in zip(values, vectors.T):
        if value.imag < 0:
            continue
        w = abs(value)
        found.append(Mode(_mode_name(eq, vector), complex(value), w / (2 * math.pi), -value.real / w))
    return sorted(found, key=lambda m: (m.frequency_hz, m.name))


def poles(params: BusParameters) -> np.ndarray:
    """Eigenvalues of A, sorted by real part then imaginary part, rad/s."""
    values = np.linalg.eigvals(state_matrices(params)[0])
    return values[np.lexsort((values.imag, values.real))]


# -- roads in the reference's own terms ------------------------------------------------------
def cosine_step(height_m: float, rise_time_s: float, start_s: float = 0.0) -> Callable:
    """W(t) = h (1 - cos(pi s)) / 2 for s = (t - start) / rise in [0, 1], h after: (W, W')."""
    def road(t: float) -> tuple[float, float]:
        s = (t - start_s) / rise_time_s
        if s <= 0.0:
            return 0.0, 0.0
        if s >= 1.0:
            return height_m, 0.0
        return 0.5 * height_m * (1 - math.cos(math.pi * s)), 0.5 * math.pi * height_m * math.sin(math.pi * s) / rise_time_s
    return road


def cosine_bump(height_m: float, length_m: float, speed_m_s: float, start_m: float = 0.0) -> Callable:
    """A (1 - cos) bump (height < 0: a dip) of ``length_m`` met ``start_m`` ahead at ``speed_m_s``: (W, W')."""
    duration = length_m / speed_m_s
    def road(t: float) -> tuple[float, float]:
        s = (t * speed_m_s - start_m) / length_m
        if not 0.0 < s < 1.0:
            return 0.0, 0.0
        return (0.5 * height_m * (1 - math.cos(2 * math.pi * s)),
                math.pi * height_m * math.sin(2 * math.pi * s) / duration)
    return road


def level(t: float) -> tuple[float, float]:
    return 0.0, 0.0


def corner_roads(corners: Sequence[str], left: Callable, right: Callable | None = None,
                 rear_delay_s: float | None = None) -> CornerRoad:
    """Every corner's road: its track's profile, the rear ones ``rear_delay_s`` later (None: none)."""
    right = left if right is None else right
    def road(t: float) -> tuple[np.ndarray, np.ndarray]:
        values = []
        for corner in corners:
            profile = left if corner.endswith("l") else right
            late = t - rear_delay_s if (corner.startswith("r") and rear_delay_s) else t
            values.append(profile(late) if late > 0.0 else (0.0, 0.0))
        return np.array([v[0] for v in values]), np.array([v[1] for v in values])
    return road


def recorded_road(t: np.ndarray, heights: np.ndarray, rates: np.ndarray) -> CornerRoad:
    """A trace's own W_c and W_c' at its sample times, joined by cubic Hermite splines (exact for cubics)."""
    spline = CubicHermiteSpline(np.asarray(t), np.asarray(heights), np.asarray(rates), axis=0)
    derivative = spline.derivative()
    return lambda time: (spline(time), derivative(time))


# -- integration ---------------------------------------------------------------------------
def simulate(params: BusParameters, road: CornerRoad, forces_n: np.ndarray, control_period_s: float
             ) -> dict[str, np.ndarray]:
    """Integrates the linear bus from rest over ``len(forces_n)`` control periods.

    Args:
        params: the bus.
        road: (W_c(t), W_c'(t)) in corner order.
        forces_n: (steps, corners) active forces F_c, each held over [t_k, t_k+1), N.
        control_period_s: the hold period, s.

    Returns:
        Arrays at the period starts t_k named as trace.csv's columns: t; per corner
        W_c, W_dot_c, Y1_c, Y1_dot_c, Y2_c, Y2_dot_c, F_c, body_acc_c (Y1_c'' at t_k
        with F_k); Z, Z_dot, Z_acc, pitch, pitch_dot, pitch_acc (and roll ...), rad.
    """
    eq = equations(params)
    a, b_w, b_wd, b_f = state_matrices(params)
    forces_n = np.asarray(forces_n, dtype=float).reshape(len(forces_n), len(eq.corners))
    n, nb, steps = len(eq.coordinates), eq.body_coordinates, len(forces_n)

    def derivative(t, x, force):
        heights, rates = road(t)
        return a @ x + b_w @ heights + b_wd @ rates + b_f @ force

    times = np.arange(steps + 1) * control_period_s
    free = road_response(lambda t, x: derivative(t, x, np.zeros(len(eq.corners))), 2 * n, times)
    phi, gamma = held_input_matrices(a, b_f, control_period_s)
    states = np.zeros((steps, 2 * n))
    rates_out = np.zeros((steps, 2 * n))
    roads = np.zeros((steps, 2, len(eq.corners)))
    held = np.zeros(2 * n)  # the part the forces held so far add
    for k in range(steps):
        t = times[k]
        states[k] = x = free[k] + held
        rates_out[k] = derivative(t, x, forces_n[k])
        roads[k] = road(t)
        held = phi @ held + gamma @ forces_n[k]
    return _columns(eq, np.arange(steps) * control_period_s, states, rates_out, roads, forces_n)


def _columns(eq: Equations, t, states, rates, roads, forces) -> dict[str, np.ndarray]:
    n, nb = len(eq.coordinates), eq.body_coordinates
    out = {"t": t}
    for i, corner in enumerate(eq.corners):
        x, y = eq.positions_m[corner]
        lever = np.zeros(n)
        lever[:nb] = (1.0, -x, y)[:nb]
        out[f"W_{corner}"] = roads[:, 0, i]
        out[f"W_dot_{corner}"] = roads[:, 1, i]
        out[f"Y1_{corner}"] = states[:, :n] @ lever
        out[f"Y1_dot_{corner}"] = states[:, n:] @ lever
        out[f"Y2_{corner}"] = states[:, nb + i]
        out[f"Y2_dot_{corner}"] = states[:, n + nb + i]
        out[f"F_{corner}"] = forces[:, i]
        out[f"body_acc_{corner}"] = rates[:, n:] @ lever
    for j, name in enumerate(("Z", "pitch", "roll")[:nb]):
        out[name] = states[:, j]
        out[f"{name}_dot"] = states[:, n + j]
        out[f"{name}_acc"] = rates[:, n + j]
    return out
