"""Full-state LQR of the whole bus on the reference's linear 7-DOF (half bus: 4-DOF; quarter bus: 2-DOF) model.

Design model: ``sim.analysis.reference.state_matrices`` of the bus the
controller is built for (its own copy, taken when it is built), road held level
(W = 0): x = (q, q'), q = (Z, theta, [phi], Y2_c...), 14 states for the full
bus, 8 for the half bus; x' = A x + B_F F. With the road level, Y2_c is the tyre
deflection. Cost, each term over the square of its reference (Bryson's rule, as
``controllers/lqr.py``):

    J = integral (Z''/a_z)^2 + (theta''/a_theta)^2 + (phi''/a_phi)^2
                 + sum_c ((Y1_c - Y2_c)/s)^2 + (Y2_c/t)^2 + (F_c/F_r)^2 [+ (phi/phi_r)^2] dt;

by default (null modal references) a_z, a_theta, a_phi are the per-corner LQR's
acc_ref over sqrt(sum_c lever_c^2), so that on the default bus J is the sum of the
four per-corner LQRs' costs (``FullLQRParams``): one cost, coupled or decoupled.

The accelerations are rows of A and B_F, so the cost has a cross term:
with z = C x + D F, Q = C' W C, N = C' W D, R = D' W D + I/F_r^2, and F = -K x,
K = R^-1 (B_F' P + N'), P from ``scipy.linalg.solve_continuous_are``
(tests/test_coupled.py checks K against python-control's ``lqr``).

On the quarter bus (one station under a body in heave only) x = (Z, Y2, Z', Y2') and J is
``controllers/lqr.py``'s term by term, so K is lqr's gain in these coordinates (lqr's x =
(Z - Y2, Z', Y2, Y2') = M x, K = K_lqr M; tests/test_coupled_one_station.py, to 1e-9, and
both against python-control). The two differ in the tyre estimate's Ft only: lqr's
m1 Y1'' + m2 Y2'' and this m2 Y2'' + f, equal in the model, not in the last bits.

State estimate from sensors a bus carries, no road sensor and no absolute
height: velocities measured: Z' (integrated accelerometer at the centre of
mass, ``heave_velocity``), theta' and phi' (gyro), Y2_c' (integrated wheel
accelerometers). Positions: each corner's suspension deflection d_c (the
displacement sensor) and an estimate of its tyre deflection t_c = Y2_c - W_c,
from Newton's law for that corner's wheel: the tyre's force
Ft_c = k2 (W - Y2) + c2 (W' - Y2') = m2 Y2_c'' + f_c with the suspension force
f_c = -k1 d_c - c1 d_c' + F_c (the wheel accelerometer, the two suspension
sensors, and the force the controller itself commanded over the last period),
and c2 t_c' + k2 t_c = -Ft_c, integrated as ``controllers/lqr.py`` integrates it
(exactly over each period, Ft the mean of its ends; pole -k2/c2 = -33 rad/s).
Unlike the quarter-bus LQR's Ft = m1 Y1'' + m2 Y2'', this needs no share of the
body's mass per corner. Then q is the least-squares solution of (d, t) = G q
(G: d_c = Z - x_c theta + y_c phi - Y2_c, t_c = Y2_c; 8 equations for 7 unknowns
on the full bus, exact when the road under the four wheels is a plane, the
nearest q when it is warped; 4 for 4 on the half bus), folded into the gain:
F = -K_q pinv(G) (d, t) - K_v q'.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
from scipy import linalg

from controllers.coupled_base import WholeVehicleController, as_vehicle, corner_to_modal_map
from controllers.lqr import checked_design, tyre_deflection_step
from models.bus import BusParameters
from models.vehicle import Vehicle
from sim.analysis import reference


@dataclasses.dataclass(frozen=True)
class FullLQRParams:
    """Cost references (Bryson's rule), each > 0.

    Attributes:
        acc_ref_m_s2: the body-point acceleration reference of the per-corner LQR (controllers/lqr.py);
            a null modal reference below is made from it (see ``modal_references``).
        heave_acc_ref_m_s2: body heave acceleration, m/s^2 (null: acc_ref / sqrt(corners)).
        pitch_acc_ref_rad_s2: pitch acceleration, rad/s^2 (null: acc_ref / sqrt(sum x_c^2)).
        roll_acc_ref_rad_s2: roll acceleration, rad/s^2 (null: acc_ref / sqrt(sum y_c^2); full bus only).
        travel_ref_m: each corner's suspension travel, m.
        tyre_ref_m: each corner's tyre deflection, m.
        force_ref_n: each corner's actuator force, N.
        roll_ref_rad: the roll angle, rad (the roll option of issue 13: a term (phi/phi_r)^2 in J;
            null: none; full bus only).
        roll_angle: where the estimate's phi comes from: "estimated" (the least squares of (d, t) with
            the others: the body's roll relative to the plane of the road under the wheels) or "gyro"
            (the ``roll`` observation, the gyro integrated: the body's roll in space; the other
            coordinates then the least squares of (d, t) given it). Full bus only.

    With the null modal references, sum_c (Y1_c''/acc_ref)^2 = (Z''/a_z)^2 + (theta''/a_theta)^2 +
    (phi''/a_phi)^2 whenever T's rows are orthogonal (the default bus): the cost is then exactly the
    sum of the per-corner LQRs' costs with the same references, so the two schemes are compared on one cost.
    """

    acc_ref_m_s2: float = 1.0
    heave_acc_ref_m_s2: float | None = None
    pitch_acc_ref_rad_s2: float | None = None
    roll_acc_ref_rad_s2: float | None = None
    travel_ref_m: float = 0.05
    tyre_ref_m: float = 0.005
    force_ref_n: float = 5000.0
    roll_ref_rad: float | None = None
    roll_angle: str = "estimated"

    def __post_init__(self):
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if field.name == "roll_angle":
                if value not in ("estimated", "gyro"):
                    raise ValueError(f"roll_angle: {value!r} must be 'estimated' or 'gyro'")
            elif value is not None and not isinstance(value, (bool, str)) and not value > 0:  # (full_mpc's polish, solver)
                raise ValueError(f"{field.name}: {value!r} must be > 0")


def modal_references(bus: BusParameters | Vehicle, p: FullLQRParams) -> list[float]:
    """(a_z[, a_theta[, a_phi]]): the given ones, or acc_ref / sqrt(sum of the corners' lever^2)."""
    levers = (corner_to_modal_map(bus) ** 2).sum(axis=1)
    given = [p.heave_acc_ref_m_s2, p.pitch_acc_ref_rad_s2, p.roll_acc_ref_rad_s2][: len(levers)]
    return [p.acc_ref_m_s2 / math.sqrt(lever) if ref is None else ref for ref, lever in zip(given, levers)]


def design(bus: BusParameters | Vehicle, p: FullLQRParams):
    """(A, B, Q, R, N, G) of the module text, from the reference's matrices of ``bus`` (any vehicle)."""
    vehicle = as_vehicle(bus)
    a, _, _, b = reference.state_matrices(vehicle)
    eq = reference.equations(vehicle)
    n, nb, nc = len(eq.coordinates), eq.body_coordinates, len(eq.stations)
    refs = modal_references(vehicle, p)
    c_acc, d_acc = a[n:n + nb], b[n:n + nb]
    travel = np.zeros((nc, n))
    tyre = np.zeros((nc, n))
    for i, station in enumerate(vehicle.stations):
        x, y = station.x_m, station.y_m
        travel[i, :nb] = [1.0, -x, y][:nb]
        travel[i, nb + i] = -1.0
        tyre[i, nb + i] = 1.0
    w_acc = np.diag(1.0 / np.square(refs))
    q = np.zeros((2 * n, 2 * n))
    q += c_acc.T @ w_acc @ c_acc
    positions = np.zeros((2 * nc, 2 * n))
    positions[:nc, :n], positions[nc:, :n] = travel, tyre
    q[:n, :n] += travel.T @ travel / p.travel_ref_m**2 + tyre.T @ tyre / p.tyre_ref_m**2
    if p.roll_ref_rad is not None and nb == 3:
        q[2, 2] += 1.0 / p.roll_ref_rad**2  # the roll angle phi, the third coordinate
    r = d_acc.T @ w_acc @ d_acc + np.eye(nc) / p.force_ref_n**2
    cross = c_acc.T @ w_acc @ d_acc
    return a, b, q, r, cross, np.vstack([travel, tyre])


def lqr_gain(bus: BusParameters | Vehicle, p: FullLQRParams) -> np.ndarray:
    """K (corners x 2n) of F = -K x, x = (q, q') of the reference."""
    a, b, q, r, cross, _ = design(bus, p)
    riccati = linalg.solve_continuous_are(a, b, q, r, s=cross)
    return np.linalg.solve(r, b.T @ riccati + cross.T)


def _gain_and_loop(bus: BusParameters | Vehicle, p: FullLQRParams) -> tuple[np.ndarray, np.ndarray]:
    a, b, *_ = design(bus, p)
    gain = lqr_gain(bus, p)
    return gain, a - b @ gain


@functools.lru_cache(maxsize=16)
def _cached_design(name: str, vehicle, params: FullLQRParams, roll_from_gyro: bool) -> tuple[np.ndarray, ...]:
    """(K, position_map, position_gain, velocity_gain) of ``FullLQR``, once per vehicle and parameters in a
    process (a Riccati solve, a pole check and a pseudo-inverse: ~10 ms on a busy machine, more than an
    episode's control law); read-only, copied by each controller. A refused design raises each time."""
    gain = checked_design(name, params, lambda: _gain_and_loop(vehicle, params))
    *_, g = design(vehicle, params)
    n = g.shape[1]
    if roll_from_gyro:  # q = S (d, t, phi): phi given, the rest the least squares of (d, t) - G_phi phi
        rest = [i for i in range(n) if i != 2]
        solve = np.linalg.pinv(g[:, rest])
        position_map = np.zeros((n, g.shape[0] + 1))
        position_map[rest, :-1] = solve
        position_map[rest, -1] = -solve @ g[:, 2]
        position_map[2, -1] = 1.0  # q from (d, t_hat, phi)
    else:
        position_map = np.linalg.pinv(g)  # q from (d, t_hat)
    matrices = (gain, position_map, gain[:, :n] @ position_map, gain[:, n:])
    for matrix in matrices:
        matrix.flags.writeable = False
    return matrices


class FullLQR(WholeVehicleController):
    """F = -K x_hat, clipped per corner to the force limit; x_hat of the module text.

    After each call ``tyre_deflection_estimate`` holds t_hat (array over the corners), m.
    """

    Params = FullLQRParams
    name = "full_lqr"
    linear_law = True  # linear between the force limits (sim.benchmark: "no form", not "not linear")
    pitch_params = ("pitch_acc_ref_rad_s2",)
    roll_params = ("roll_acc_ref_rad_s2", "roll_ref_rad", "roll_angle")

    def __init__(self, params, control_period_s, force_limit_n=None, bus=None):
        super().__init__(params, control_period_s, force_limit_n, bus)
        self.roll_from_gyro = self.full and params.roll_angle == "gyro"
        self.gain, self.position_map, self.position_gain, self.velocity_gain = (
            m.copy() for m in _cached_design(self.name, self.vehicle, params, self.roll_from_gyro))
        vehicle = self.vehicle
        stations = vehicle.stations
        self._m2, self._k1, self._c1, self._k2, self._c2 = (np.array([getattr(s, k) for s in stations])
                                                            for k in ("m2", "k1", "c1", "k2", "c2"))
        self._decay = np.exp(-self._k2 / self._c2 * control_period_s)
        self.reset()

    def reset(self) -> None:
        self._tyre_force = None
        self._force = np.zeros(len(self.corners))
        self.tyre_deflection_estimate = np.zeros(len(self.corners))

    def __call__(self, observation):
        positions, velocities = self.measured(observation)
        force = -(self.position_gain @ positions + self.velocity_gain @ velocities)
        self._force = np.asarray(self.clip(force), dtype=float)
        return self._force

    def measured(self, observation) -> tuple[np.ndarray, np.ndarray]:
        """((d, t_hat[, phi]), (body rates, Y2_c')) of the module text; advances the t_hat estimators, which
        use the force last commanded (``_force``). q_hat = ``position_map`` @ the first."""
        d = np.asarray(observation["suspension_deflection"], dtype=float)
        suspension_force = -self._k1 * d - self._c1 * np.asarray(observation["suspension_velocity"], dtype=float) \
            + self._force
        tyre_force = self._m2 * np.asarray(observation["wheel_acceleration"], dtype=float) + suspension_force
        estimate = tyre_deflection_step(self._tyre_force, self.tyre_deflection_estimate, tyre_force, self._decay,
                                        self._k2)
        self._tyre_force, self.tyre_deflection_estimate = tyre_force, estimate
        velocities = np.concatenate([self.body_rates(observation), np.asarray(observation["wheel_velocity"], dtype=float)])
        positions = [d, estimate, [float(observation["roll"])]] if self.roll_from_gyro else [d, estimate]
        return np.concatenate(positions), velocities


__all__ = ["FullLQR", "FullLQRParams", "design", "lqr_gain", "modal_references"]
