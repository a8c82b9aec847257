"""The linear vehicle solved without MuJoCo: the independent reference of every model.

A ``models.vehicle.Vehicle``: a body with the degrees of freedom ``body_dofs`` (heave Z,
pitch theta positive nose down, roll phi positive left side up; ISO 8855, about the centre
of mass) on N wheel stations, each the Table 1 mechanism. Station s stands at (x_s, y_s)
from the centre of mass; the body point above it is Y1_s = Z - x_s theta + y_s phi
(``Vehicle.suspension_coefficients``). Coordinates q = (body dofs, then each station's wheel
Y2_s), each measured from the static equilibrium. With the suspension force

    f_s = -k1_s (Y1_s - Y2_s) - c1_s (Y1_s' - Y2_s') + F_s

(on the body up, on the wheel down), the equations of motion are

    M       Z''     =  sum_s f_s
    I_yy    theta'' = -sum_s x_s f_s
    I_xx    phi''   =  sum_s y_s f_s
    m2_s    Y2_s''  = -f_s + k2_s (W_s - Y2_s) + c2_s (W_s' - Y2_s')

that is M q'' + C q' + K q = K_W W + C_W W' + B_F F, the matrices written entry by entry from
these equations (``equations``). One station under a body in heave is the paper's Appendix A:

    m1 Y1'' = -c1 (Y1' - Y2') - k1 (Y1 - Y2) + F
    m2 Y2'' =  c1 (Y1' - Y2') + k1 (Y1 - Y2) + c2 (W' - Y2') + k2 (W - Y2) - F

(``tests/test_reference.py`` holds the two equal, term by term). State x = (q, q'):
x' = A x + B_W W + B_Wd W' + B_F F. F is held over each control period (zero-order hold), as
the simulator applies it; the equations being linear, the motion is the road's response from
rest, integrated once over the run by scipy's DOP853 at tight tolerance (``road_response``),
plus the held forces' response, exact per period from the matrix exponential
(``held_input_matrices``). Units: SI.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline
from scipy.linalg import expm

from models.vehicle import Vehicle

# Tolerances of the road's response, one integration over the whole run (m, m/s; scipy takes no
# rtol under 100 machine epsilons). The half bus's step, PD, 5 s: 3.8e-14 m from the same run
# integrated period by period from rest at rtol 1e-12 or 1e-13 (which agree to 3e-16 m); at
# rtol 1e-13 the single integration was 1.3e-12 m off (the road's kinks).
RTOL = 3e-14
ATOL = 3e-16

# Every station's road at t: (W_s(t), W_s'(t)), arrays in station order, m and m/s.
StationRoad = Callable[[float], tuple[np.ndarray, np.ndarray]]
# The body dofs' names in the reference's columns (trace.csv's names).
BODY_COLUMNS = {"heave": "Z", "pitch": "pitch", "roll": "roll"}


@dataclass(frozen=True)
class Equations:
    """M q'' + C q' + K q = K_W W + C_W W' + B_F F, SI units; q named by ``coordinates``."""

    vehicle: Vehicle
    coordinates: tuple[str, ...]
    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    road_stiffness: np.ndarray
    road_damping: np.ndarray
    force_input: np.ndarray

    @property
    def stations(self) -> tuple[str, ...]:
        return self.vehicle.station_names

    @property
    def body_coordinates(self) -> int:
        return len(self.vehicle.body_dofs)

    def body_point(self, station: int) -> np.ndarray:
        """The row of Y1_s over q: the body point above station ``station`` (its wheel's entry 0)."""
        row = self.force_input[:, station].copy()
        row[self.body_coordinates:] = 0.0
        return row


def equations(vehicle: Vehicle) -> Equations:
    """The mass, damping, stiffness and input matrices, written from the equations of motion."""
    body, stations = vehicle.body_dofs, vehicle.stations
    nb, ns = len(body), len(stations)
    n = nb + ns
    inertia = {"heave": vehicle.mass_kg, "pitch": vehicle.pitch_inertia_kg_m2, "roll": vehicle.roll_inertia_kg_m2}
    mass = np.zeros((n, n))
    for j, dof in enumerate(body):
        mass[j, j] = inertia[dof]
    k, c = np.zeros((n, n)), np.zeros((n, n))
    k_w, c_w, b_f = np.zeros((n, ns)), np.zeros((n, ns)), np.zeros((n, ns))
    coefficients = vehicle.suspension_coefficients()
    for i, s in enumerate(stations):
        w = nb + i  # this station's wheel
        mass[w, w] = s.m2
        # Y1_s - Y2_s = Z - x theta + y phi - Y2_s, and the force f_s on each coordinate:
        # +f_s on Z, -x f_s on theta, +y f_s on phi, -f_s on Y2_s.
        lever = {body.index(dof): value for dof, value in coefficients[s.name].items()}
        lever[w] = -1.0
        for row, r in lever.items():
            for col, q in lever.items():
                k[row, col] += s.k1 * r * q
                c[row, col] += s.c1 * r * q
            b_f[row, i] = r
        # The tyre: k2 (W_s - Y2_s) + c2 (W_s' - Y2_s') on the wheel.
        k[w, w] += s.k2
        c[w, w] += s.c2
        k_w[w, i] = s.k2
        c_w[w, i] = s.c2
    names = body + vehicle.columns("Y2")
    return Equations(vehicle, names, mass, c, k, k_w, c_w, b_f)


def state_matrices(vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B_W, B_Wd, B_F) of x' = A x + B_W W + B_Wd W' + B_F F, x = (q, q')."""
    eq = equations(vehicle)
    n = len(eq.coordinates)
    inverse = np.diag(1.0 / np.diag(eq.mass))  # the mass matrix is diagonal
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -inverse @ eq.stiffness
    a[n:, n:] = -inverse @ eq.damping
    zeros = np.zeros((n, len(eq.stations)))
    return (a, np.vstack([zeros, inverse @ eq.road_stiffness]), np.vstack([zeros, inverse @ eq.road_damping]),
            np.vstack([zeros, inverse @ eq.force_input]))


def coordinate_order(vehicle: Vehicle) -> np.ndarray:
    """The permutation of x = (q, q') to (q_1, q_1', q_2, q_2', ...): Appendix A's (Y1, Y1', Y2, Y2')."""
    n = len(vehicle.body_dofs) + len(vehicle.stations)
    return np.ravel(np.column_stack([np.arange(n), n + np.arange(n)]))


def paired_state_matrices(vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of ``state_matrices`` in ``coordinate_order``, u = (F, W, W') (each a block per station):
    the quarter bus's x = (Y1, Y1', Y2, Y2'), u = (F, W, W') of Appendix A."""
    a, b_w, b_wd, b_f = state_matrices(vehicle)
    order = coordinate_order(vehicle)
    return a[np.ix_(order, order)], np.hstack([b_f, b_w, b_wd])[order]


def held_input_matrices(a: np.ndarray, b: np.ndarray, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, Gamma) with x(t + T) = Phi x(t) + Gamma u for x' = A x + B u, u held over T = ``period_s``.

    Exact (to rounding): both are blocks of expm([[A, B], [0, 0]] T).
    """
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = a, b
    exponential = expm(block * period_s)
    return exponential[:n, :n], exponential[:n, n:]


def road_response(derivative: Callable, size: int, times: np.ndarray) -> np.ndarray:
    """The solution of x' = ``derivative(t, x)`` from x(0) = 0 at ``times`` (from 0, increasing):
    (len(times), size), by one DOP853 integration at ``RTOL``, ``ATOL``."""
    solution = solve_ivp(derivative, (0.0, float(times[-1])), np.zeros(size), method="DOP853", rtol=RTOL,
                         atol=ATOL, t_eval=times)
    if solution.status != 0:
        raise RuntimeError(f"the reference's road response failed: {solution.message}")
    return solution.y.T


@dataclass(frozen=True)
class Mode:
    """One open-loop mode: its pole (upper half plane), natural frequency and damping ratio."""

    name: str
    pole: complex
    frequency_hz: float
    damping_ratio: float


_PATTERNS = {  # relative signs of the wheels' motion, in station order -> the wheel-hop mode's name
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
        return eq.coordinates[int(np.argmax(energy[:nb]))]
    wheels = shape[nb:]
    share = energy[nb:] / energy[nb:].sum()
    if share.max() > 0.9:
        return " ".join(("wheel hop", eq.stations[int(np.argmax(share))])).rstrip()
    reference = wheels[int(np.argmax(np.abs(wheels)))]
    signs = tuple("+" if (w / reference).real >= 0 else "-" for w in wheels)
    first = signs[0]
    signs = tuple(s if first == "+" else {"+": "-", "-": "+"}[s] for s in signs)
    return f"wheel hop, {_PATTERNS.get(signs, ''.join(signs))}"


def modes(vehicle: Vehicle) -> list[Mode]:
    """Every mode of A: one per body dof and one wheel hop per station, slowest first.

    A complex pair is one mode (its pole with positive imaginary part is kept); an
    overdamped mode's two real poles are two entries with the same name.
    """
    eq = equations(vehicle)
    values, vectors = np.linalg.eig(state_matrices(vehicle)[0])
    found = []
    for value, vector in zip(values, vectors.T):
        if value.imag < 0:
            continue
        w = abs(value)
        found.append(Mode(_mode_name(eq, vector), complex(value), w / (2 * math.pi), -value.real / w))
    return sorted(found, key=lambda m: (m.frequency_hz, m.name))


def poles(vehicle: Vehicle) -> np.ndarray:
    """Eigenvalues of A, sorted by real part then imaginary part (most damped first), rad/s."""
    values = np.linalg.eigvals(state_matrices(vehicle)[0])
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


def sine(amplitude_m: float, frequency_hz: float) -> Callable:
    """W = A sin(2 pi f t) and its rate."""
    omega = 2 * math.pi * frequency_hz
    return lambda t: (amplitude_m * math.sin(omega * t), amplitude_m * omega * math.cos(omega * t))


def chirp(amplitude_m: float, start_hz: float, end_hz: float, sweep_s: float) -> Callable:
    """W = A sin(phi): the frequency rises linearly from ``start_hz`` to ``end_hz`` over ``sweep_s``, then stays."""
    def road(t: float) -> tuple[float, float]:
        if t < sweep_s:
            frequency = start_hz + (end_hz - start_hz) * t / sweep_s
            phase = 2 * math.pi * (start_hz * t + 0.5 * (end_hz - start_hz) * t * t / sweep_s)
        else:
            frequency = end_hz
            phase = 2 * math.pi * (0.5 * (start_hz + end_hz) * sweep_s + end_hz * (t - sweep_s))
        return amplitude_m * math.sin(phase), amplitude_m * 2 * math.pi * frequency * math.cos(phase)
    return road


def level(t: float) -> tuple[float, float]:
    return 0.0, 0.0


def station_roads(stations: Sequence[str], left: Callable, right: Callable | None = None,
                  rear_delay_s: float | None = None, arrival_s: float = 1e-9) -> StationRoad:
    """Every station's road: its track's profile (a name ending in l: the left, else the right), the rear
    ones (a name starting with r) ``rear_delay_s`` later (None: none); zero before. A wheel on its profile's
    start takes its right limit (a sine starts there with its slope), and a time within ``arrival_s`` of the
    start counts as the start: the simulator's clock is a sum of steps (``sim.roads.tracks.DelayedRoad``)."""
    right = left if right is None else right
    def road(t: float) -> tuple[np.ndarray, np.ndarray]:
        values = []
        for station in stations:
            profile = left if station.endswith("l") else right
            late = t - rear_delay_s if (station.startswith("r") and rear_delay_s) else t
            values.append(profile(max(late, 0.0)) if late > -arrival_s else (0.0, 0.0))
        return np.array([v[0] for v in values]), np.array([v[1] for v in values])
    return road


def profile_road(profile) -> StationRoad:
    """A one-station road from a ``sim.roads`` profile (its ``height(t)`` and ``rate(t)``, from t = 0)."""
    return lambda t: (np.array([profile.height(t)]), np.array([profile.rate(t)]))


def recorded_road(t: np.ndarray, heights: np.ndarray, rates: np.ndarray) -> StationRoad:
    """A trace's own W_s and W_s' at its sample times, joined by cubic Hermite splines (exact for cubics)."""
    spline = CubicHermiteSpline(np.asarray(t), np.asarray(heights), np.asarray(rates), axis=0)
    derivative = spline.derivative()
    return lambda time: (spline(time), derivative(time))


# -- integration ---------------------------------------------------------------------------
def station_observation(y1, y1_dot, y1_acc, y2, y2_dot, y2_acc) -> collections.OrderedDict:
    """A station's observation (``sim.suite.tasks.OBSERVATIONS``) from its body point and wheel."""
    return collections.OrderedDict(
        suspension_deflection=np.array(y1 - y2),
        suspension_velocity=np.array(y1_dot - y2_dot),
        body_acceleration=np.array(y1_acc),
        body_velocity=np.array(y1_dot),
        wheel_acceleration=np.array(y2_acc),
        wheel_velocity=np.array(y2_dot),
    )


def simulate(vehicle: Vehicle, road: StationRoad, control_period_s: float, steps: int,
             laws: Sequence[Callable] | None = None, forces_n: np.ndarray | None = None,
             force_limit_n: float | None = None) -> dict[str, np.ndarray]:
    """Integrates the linear vehicle from rest over ``steps`` control periods.

    Args:
        vehicle: the vehicle.
        road: (W_s(t), W_s'(t)) in station order.
        control_period_s: the hold period of the forces, s.
        steps: number of periods.
        laws: one controller per station, each mapping its station's observation (``station_observation``,
            the accelerations those at the period's start under the previous period's forces) to F_s;
            None: the forces ``forces_n``.
        forces_n: (steps, stations) active forces F_s, each held over [t_k, t_k+1), N (None: zero).
        force_limit_n: bound on every |F_s| of the laws, N (None: unlimited).

    Returns:
        Arrays at the period starts t_k named as trace.csv's columns (``Vehicle.column``): t; per
        station W, W_dot, Y1, Y1_dot, Y2, Y2_dot, F, body_acc (Y1'' at t_k with F_k); per body dof
        its value, ``_dot`` and ``_acc`` (Z for heave, pitch, roll; rad).
    """
    eq = equations(vehicle)
    # Integrated in Appendix A's order, x = (q_1, q_1', ...) and u = (F, W, W'), so that one station's
    # arithmetic is the paper's own, operation for operation; the columns are then read in (q, q').
    a, b = paired_state_matrices(vehicle)
    back = np.argsort(coordinate_order(vehicle))
    n, nb, ns = len(eq.coordinates), eq.body_coordinates, len(eq.stations)
    given = np.zeros((steps, ns)) if forces_n is None else np.asarray(forces_n, dtype=float).reshape(steps, ns)
    levers = [eq.body_point(i)[:nb] for i in range(ns)]

    def derivative(t, x, force):
        heights, rates = road(t)
        return a @ x + b @ np.concatenate([force, heights, rates])

    times = np.arange(steps + 1) * control_period_s
    free = road_response(lambda t, x: derivative(t, x, np.zeros(ns)), 2 * n, times)  # the road's part
    phi, gamma = held_input_matrices(a, b[:, :ns], control_period_s)
    states, rates_out = np.zeros((steps, 2 * n)), np.zeros((steps, 2 * n))
    roads, forces = np.zeros((steps, 2, ns)), given.copy()
    held = np.zeros(2 * n)  # the part the forces held so far add
    previous = np.zeros(2 * n)  # x' at the period's start under the previous forces, in (q, q')
    for k in range(steps):
        t = times[k]
        x_paired = free[k] + held
        states[k] = x = x_paired[back]
        if laws is not None:
            for i, law in enumerate(laws):
                w = nb + i
                force = float(law(station_observation(levers[i] @ x[:nb], levers[i] @ x[n:n + nb],
                                                      levers[i] @ previous[n:n + nb], x[w], x[n + w], previous[n + w])))
                forces[k, i] = force if force_limit_n is None else min(max(force, -force_limit_n), force_limit_n)
        rates_out[k] = derivative(t, x_paired, forces[k])[back]
        roads[k] = road(t)
        held = phi @ held + gamma @ forces[k]
        if laws is not None:
            previous = derivative(times[k + 1], free[k + 1] + held, forces[k])[back]
    return _columns(eq, times[:steps], states, rates_out, roads, forces)


def _columns(eq: Equations, t, states, rates, roads, forces) -> dict[str, np.ndarray]:
    n, nb, column = len(eq.coordinates), eq.body_coordinates, eq.vehicle.column
    out = {"t": t}
    for i, station in enumerate(eq.stations):
        lever = eq.body_point(i)
        out[column("W", station)] = roads[:, 0, i]
        out[column("W_dot", station)] = roads[:, 1, i]
        out[column("Y1", station)] = states[:, :n] @ lever
        out[column("Y1_dot", station)] = states[:, n:] @ lever
        out[column("Y2", station)] = states[:, nb + i]
        out[column("Y2_dot", station)] = states[:, n + nb + i]
        out[column("F", station)] = forces[:, i]
        out[column("body_acc", station)] = rates[:, n:] @ lever
    for j, dof in enumerate(eq.vehicle.body_dofs):
        name = BODY_COLUMNS[dof]
        out[name], out[f"{name}_dot"], out[f"{name}_acc"] = states[:, j], states[:, n + j], rates[:, n + j]
    return out
