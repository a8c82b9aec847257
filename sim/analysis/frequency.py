"""Closed-loop frequency response of the quarter bus with a linear time-invariant controller.

The plant is the MuJoCo model itself, linearised about its rest state: the
joint accelerations and the sensors of ``models/quarter_bus.xml`` are
differenced (central, exact for this linear model up to rounding) in the
body and wheel coordinates, in the force F and in the road plate's position
and velocity (W, W'). The road enters as its two inputs (W, W'), so a
displacement input W = e^(jwt) is the pair (1, jw) and a velocity input is
(1/(jw), 1). Each road input carries a longitudinal offset behind the front
axle (``LinearPlant.road_offsets_m``: one input per wheel; 0 for the quarter
bus), so a vehicle that meets one road with several wheels sums the inputs
with the delay offset / speed (``road_response``).

A controller is linear when it has a state-space form from the observations
of ``sim.suite.tasks.OBSERVATIONS`` to F (``LinearController``): the built-in
passive, P, PI, PD, PID, skyhook, groundhook, hybrid and LQR have one
(``linear_form``); a plugin declares its own with a method
``linear_form(self, sampled: bool) -> LinearController``. The force limit is
not part of a linear model: these are the responses of the unlimited
actuator (or of a limited one while it does not saturate).

Sampling. Every controller runs once per control period T (1 kHz) with its
force held, and the acceleration observations are read with the force of
the previous period. Two responses are computed:

- ``continuous``: the continuous-time loop, the usual approximation
  (PID integral as 1/s, the LQR estimator as its ODE);
- ``sampled``: the discrete loop the simulator really runs: the plant's
  exact zero-order-hold discretisation over T, the road's sinusoid
  integrated exactly within the period, the controller's own discrete
  recurrence (the PID's backward-rectangle integral, the LQR estimator's
  exponential update), the accelerometers one period late. The sampled
  outputs of a sine road are then exactly O e^(jw k T): the response at t_k
  of the trace (tests/test_frequency.py holds the simulator to it).

Outputs (``OUTPUTS``): body acceleration Y1'' (m/s^2), suspension travel
Y1 - Y2 (m), the dynamic tyre force Ft = k2 (W - Y2) + c2 (W' - Y2') (N,
positive when the tyre is more compressed than at rest) and the tyre
deflection Y2 - W (m), each per metre of road (displacement input) or per
m/s of road rate (velocity input); ``response`` also gives the force F (N).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import mujoco
import numpy as np
from scipy import linalg, signal

from models import quarter_bus as qb
from sim.suite.tasks import OBSERVATIONS

OUTPUTS = ("body_acc", "suspension_travel", "dynamic_tyre_force", "tyre_deflection")
OUTPUT_UNITS = {"body_acc": "m/s^2", "suspension_travel": "m", "dynamic_tyre_force": "N",
                "tyre_deflection": "m"}
OBSERVATION_NAMES = tuple(OBSERVATIONS)


@dataclasses.dataclass(frozen=True)
class LinearPlant:
    """x' = A x + B_F F + B_r r; observations y = C_y x + D_yF F + D_yr r; outputs likewise.

    x = (Y1, Y2, Y1', Y2') for the quarter bus; r = (W_1, W_1', ..., W_m, W_m') for m road inputs.

    Attributes:
        a, b_force, b_road: the state equation (n x n, n, n x 2m).
        c_obs, d_obs_force, d_obs_road: the observations of ``OBSERVATION_NAMES`` (rows in that order).
        c_out, d_out_force, d_out_road: the outputs of ``OUTPUTS`` (rows in that order).
        road_offsets_m: per road input, its distance behind the first wheel, m (quarter bus: (0.0,)).
        control_period_s: T, the period the controller runs at, s.
        states: names of x.
    """

    a: np.ndarray
    b_force: np.ndarray
    b_road: np.ndarray
    c_obs: np.ndarray
    d_obs_force: np.ndarray
    d_obs_road: np.ndarray
    c_out: np.ndarray
    d_out_force: np.ndarray
    d_out_road: np.ndarray
    road_offsets_m: tuple[float, ...]
    control_period_s: float
    states: tuple[str, ...]

    def modes(self) -> list[tuple[float, float]]:
        """(natural frequency Hz, damping ratio) of the open-loop (passive) modes, lowest first."""
        return modes_of(self.a)


@dataclasses.dataclass(frozen=True)
class LinearController:
    """F from the observations ``inputs``: z' = A z + B y, F = C z + D y (or z_(k+1) = A z_k + B y_k).

    Attributes:
        inputs: observation names (``sim.suite.tasks.OBSERVATIONS``), the columns of B and D.
        a, b, c, d: the state-space matrices (n_z x n_z, n_z x n_y, n_z, n_y); n_z may be 0.
        sampled: False: continuous time; True: one step per control period, the form the controller runs.
    """

    inputs: tuple[str, ...]
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    sampled: bool = False

    @classmethod
    def static(cls, gains: dict[str, float], sampled: bool = False) -> "LinearController":
        """F = sum of gain x observation, no state."""
        inputs = tuple(gains)
        return cls(inputs, np.zeros((0, 0)), np.zeros((0, len(inputs))), np.zeros(0),
                   np.array([gains[name] for name in inputs], dtype=float), sampled)

    def on_observations(self) -> "LinearController":
        """The same controller with B and D spread over all of ``OBSERVATION_NAMES``."""
        unknown = [name for name in self.inputs if name not in OBSERVATION_NAMES]
        if unknown:
            raise ValueError(f"linear form inputs {unknown} are not observations; choose from "
                             f"{', '.join(OBSERVATION_NAMES)}")
        columns = [OBSERVATION_NAMES.index(name) for name in self.inputs]
        b = np.zeros((len(self.a), len(OBSERVATION_NAMES)))
        d = np.zeros(len(OBSERVATION_NAMES))
        b[:, columns] = np.asarray(self.b, dtype=float).reshape(len(self.a), len(self.inputs))
        d[columns] = np.asarray(self.d, dtype=float)
        return dataclasses.replace(self, inputs=OBSERVATION_NAMES, a=np.asarray(self.a, dtype=float).reshape(
            len(self.a), len(self.a)), b=b, c=np.asarray(self.c, dtype=float).reshape(len(self.a)), d=d)


class NotLinearError(ValueError):
    """The controller has no state-space form (the neural network, a plugin without ``linear_form``)."""


# -- the plant from MuJoCo -----------------------------------------------------------------

def linearise(plant, control_period_s: float = 0.001, timestep_s: float = 0.001,
              integrator: str = "RK4") -> LinearPlant:
    """The quarter bus of ``models/quarter_bus.xml`` with Table 1 ``plant``, linearised (module text)."""
    model = qb.compile_model(plant, timestep_s, integrator)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("rest").id)
    dof = {name: int(model.jnt_dofadr[model.joint(name).id]) for name in (qb.BODY_JOINT, qb.WHEEL_JOINT,
                                                                          qb.ROAD_JOINT)}
    body, wheel, road = dof[qb.BODY_JOINT], dof[qb.WHEEL_JOINT], dof[qb.ROAD_JOINT]
    sensor = {model.sensor(i).name: int(model.sensor_adr[i]) for i in range(model.nsensor)}
    force_actuator = model.actuator(qb.ACTIVE_FORCE).id
    tyre = model.tendon(qb.TYRE_TENDON).id
    k2, c2 = float(model.tendon_stiffness[tyre]), float(model.tendon_damping[tyre])

    def evaluate(v: np.ndarray) -> np.ndarray:
        """v = (Y1, Y2, Y1', Y2', F, W, W') -> (Y1'', Y2'', observations..., outputs...)."""
        data.qpos[:] = 0.0
        data.qvel[:] = 0.0
        data.ctrl[:] = 0.0
        data.qpos[body], data.qpos[wheel], data.qvel[body], data.qvel[wheel] = v[:4]
        data.ctrl[force_actuator] = v[4]
        data.qpos[road], data.qvel[road] = v[5], v[6]
        mujoco.mj_forward(model, data)
        s = data.sensordata
        body_acc = s[sensor["body_accelerometer"] + 2]
        wheel_acc = s[sensor["wheel_accelerometer"] + 2]
        tyre_deflection = s[sensor["tyre_deflection"]]
        tyre_rate = data.ten_velocity[tyre]
        observations = (s[sensor["suspension_deflection"]], s[sensor["suspension_velocity"]], body_acc,
                        data.qvel[body], wheel_acc, data.qvel[wheel])
        outputs = (body_acc, s[sensor["suspension_deflection"]], -(k2 * tyre_deflection + c2 * tyre_rate),
                   tyre_deflection)
        return np.array([data.qacc[body], data.qacc[wheel], *observations, *outputs])

    rest = evaluate(np.zeros(7))  # the rest state: zero accelerations, sensors at their rest readings
    steps = np.array([1e-4, 1e-4, 1e-4, 1e-4, 1.0, 1e-4, 1e-4])
    jacobian = np.column_stack([(evaluate(np.eye(7)[i] * steps[i]) - evaluate(-np.eye(7)[i] * steps[i]))
                                / (2 * steps[i]) for i in range(7)])
    del rest
    a = np.zeros((4, 4))
    a[0, 2] = a[1, 3] = 1.0
    a[2:, :] = jacobian[:2, :4]
    b_force = np.concatenate([[0.0, 0.0], jacobian[:2, 4]])
    b_road = np.vstack([np.zeros((2, 2)), jacobian[:2, 5:7]])
    n_obs = len(OBSERVATION_NAMES)
    obs, out = jacobian[2:2 + n_obs], jacobian[2 + n_obs:]
    return LinearPlant(a, b_force, b_road, obs[:, :4], obs[:, 4], obs[:, 5:7], out[:, :4], out[:, 4],
                       out[:, 5:7], (0.0,), float(control_period_s), ("Y1", "Y2", "Y1_dot", "Y2_dot"))


def modes_of(a: np.ndarray) -> list[tuple[float, float]]:
    """(natural frequency Hz, damping ratio) of each oscillatory pair of eigenvalues (and real poles)."""
    poles = np.linalg.eigvals(a)
    seen = []
    for pole in sorted(poles, key=abs):
        if pole.imag < -1e-9:
            continue
        wn = abs(pole)
        seen.append((wn / (2 * math.pi), -pole.real / wn if wn > 0 else 1.0))
    return seen


def resonances_hz(plant: LinearPlant) -> dict[str, float]:
    """The body and wheel-hop natural frequencies of the passive bus, Hz (its two oscillatory modes)."""
    pairs = [f for f, zeta in plant.modes() if zeta < 1.0]
    return {"body": pairs[0], "wheel_hop": pairs[-1]}


# -- controllers' linear forms -------------------------------------------------------------

def linear_form(controller, sampled: bool = False) -> LinearController:
    """The state-space form of a built-in controller, or the one a plugin declares (module text).

    Raises:
        NotLinearError: the controller is not linear time invariant.
    """
    from controllers.lqr import LQR
    from controllers.passive import Passive
    from controllers.pid import PID
    from controllers.skyhook import Dampers as _Dampers  # the family's shared base

    declared = getattr(controller, "linear_form", None)
    if callable(declared):
        form = declared(sampled)
        if not isinstance(form, LinearController):
            raise NotLinearError(f"{type(controller).__name__}.linear_form returned {type(form).__name__}, "
                                 "not a LinearController")
        return form
    period = controller.control_period_s
    if isinstance(controller, Passive):
        return LinearController.static({"suspension_deflection": 0.0}, sampled)
    if isinstance(controller, _Dampers):
        return LinearController.static({"body_velocity": -getattr(controller.params, "c_sky", 0.0),
                                        "wheel_velocity": getattr(controller.params, "c_ground", 0.0)}, sampled)
    if isinstance(controller, PID):
        kp, ki, kd = controller.kp, controller.ki, controller.kd
        inputs = ("suspension_deflection", "suspension_velocity")
        if ki == 0.0:
            return LinearController.static({"suspension_deflection": -kp, "suspension_velocity": -kd}, sampled)
        if not sampled:  # z = integral of e = -(Y1 - Y2); F = Ki z + Kp e + Kd e'
            return LinearController(inputs, np.zeros((1, 1)), np.array([[-1.0, 0.0]]), np.array([ki]),
                                    np.array([-kp, -kd]))
        # controllers/pid.py: I_k = I_(k-1) + Ki e_k T, F_k = Kp e_k + I_k + Kd e'_k; z_k = I_(k-1).
        return LinearController(inputs, np.ones((1, 1)), np.array([[-ki * period, 0.0]]), np.array([1.0]),
                                np.array([-kp - ki * period, -kd]), True)
    if isinstance(controller, LQR):
        p = controller.params
        k1, k2_gain, k3, k4 = controller.gain
        inputs = ("suspension_deflection", "body_velocity", "wheel_velocity", "body_acceleration",
                  "wheel_acceleration")
        static = np.array([-k1, -k2_gain, -k4, 0.0, 0.0])
        if not sampled:  # c2 x3' + k2 x3 = -Ft, Ft = m1 Y1'' + m2 Y2''
            b = np.array([[0.0, 0.0, 0.0, -p.m1 / p.c2, -p.m2 / p.c2]])
            return LinearController(inputs, np.array([[-p.k2 / p.c2]]), b, np.array([-k3]), static)
        # controllers/lqr.py: x3_k = d x3_(k-1) - (1 - d) (Ft_(k-1) + Ft_k) / (2 k2); z_k = (x3_(k-1), Ft_(k-1)).
        d = math.exp(-p.k2 / p.c2 * period)
        g = (1.0 - d) / (2.0 * p.k2)
        ft = np.array([0.0, 0.0, 0.0, p.m1, p.m2])
        x3_state = np.array([d, -g])          # x3_k = x3_state . z_k + x3_input . y_k
        x3_input = -g * ft
        a = np.vstack([x3_state, [0.0, 0.0]])
        b = np.vstack([x3_input, ft])
        return LinearController(inputs, a, b, -k3 * x3_state, static - k3 * x3_input, True)
    raise NotLinearError(f"controller {type(controller).__name__} has no linear state-space form; linear ones: "
                         "passive, p, pi, pd, pid, skyhook, groundhook, hybrid, lqr, or a plugin with "
                         "linear_form(sampled)")


def _to_sampled(form: LinearController, period_s: float) -> LinearController:
    """A continuous form run once per period (bilinear map of its dynamics; a static gain is unchanged)."""
    if form.sampled or len(form.a) == 0:
        return dataclasses.replace(form, sampled=True)
    ad, bd, cd, dd, _ = signal.cont2discrete((form.a, form.b, form.c.reshape(1, -1), form.d.reshape(1, -1)),
                                             period_s, method="bilinear")
    return LinearController(form.inputs, ad, bd, cd.ravel(), dd.ravel(), True)


# -- closed-loop responses ------------------------------------------------------------------

def _road_columns(omega: np.ndarray, kind: str) -> np.ndarray:
    """(K, 2): the (W, W') of a unit displacement or a unit velocity input at each omega."""
    s = 1j * omega
    if kind == "displacement":
        return np.stack([np.ones_like(s), s], axis=1)
    if kind == "velocity":
        return np.stack([1.0 / s, np.ones_like(s)], axis=1)
    raise ValueError(f"input kind {kind!r}: choose displacement or velocity")


def _continuous_loop(plant: LinearPlant, form: LinearController):
    """(A, B_r, C, D_r) of the continuous closed loop, state (x, z)."""
    form = form.on_observations()
    dy = float(form.d @ plant.d_obs_force)
    if abs(1.0 - dy) < 1e-12:
        raise ValueError("the controller's feedthrough of the accelerations makes an algebraic loop with no solution")
    s = 1.0 / (1.0 - dy)
    kx = s * (form.d @ plant.c_obs)           # F = kx x + kz z + kr r
    kz = s * form.c
    kr = s * (form.d @ plant.d_obs_road)
    n, m = len(plant.a), len(form.a)
    a = np.zeros((n + m, n + m))
    a[:n, :n] = plant.a + np.outer(plant.b_force, kx)
    a[:n, n:] = np.outer(plant.b_force, kz)
    a[n:, :n] = form.b @ (plant.c_obs + np.outer(plant.d_obs_force, kx))
    a[n:, n:] = form.a + form.b @ np.outer(plant.d_obs_force, kz)
    b = np.vstack([plant.b_road + np.outer(plant.b_force, kr), form.b @ (plant.d_obs_road + np.outer(
        plant.d_obs_force, kr))])
    c = np.hstack([plant.c_out + np.outer(plant.d_out_force, kx), np.outer(plant.d_out_force, kz)])
    d = plant.d_out_road + np.outer(plant.d_out_force, kr)
    return a, b, c, d


def closed_loop_poles(plant: LinearPlant, form: LinearController) -> np.ndarray:
    """Eigenvalues of the continuous closed loop, rad/s."""
    if form.sampled:
        raise ValueError("closed_loop_poles takes the continuous form")
    return np.linalg.eigvals(_continuous_loop(plant, form)[0])


def _zoh_road(a: np.ndarray, b_road: np.ndarray, period: float, omega: np.ndarray) -> np.ndarray:
    """(K, n, 2m): integral over [0, T] of e^(A (T - t)) B_r e^(j w t) dt for each omega."""
    eigenvalues, vectors = np.linalg.eig(a)
    projected = np.linalg.solve(vectors, b_road.astype(complex))
    s = 1j * omega[:, None]
    lam = eigenvalues[None, :]
    difference = lam - s
    near = np.abs(difference * period) < 1e-8
    safe = np.where(near, 1.0, difference)
    weights = np.where(near, period * np.exp(lam * period), (np.exp(lam * period) - np.exp(s * period)) / safe)
    return np.einsum("ij,kj,jl->kil", vectors, weights, projected)


def response(plant: LinearPlant, form: LinearController, frequency_hz: Sequence[float],
             kind: str = "displacement", road_input: int = 0) -> dict[str, np.ndarray]:
    """Complex response of every output of ``OUTPUTS`` to one road input's unit sinusoid, per frequency.

    Args:
        plant: from ``linearise``.
        form: from ``linear_form``: continuous gives the continuous loop, sampled the discrete loop
            the simulator runs (module text).
        frequency_hz: frequencies, Hz (> 0).
        kind: "displacement" (per m of W) or "velocity" (per m/s of W').
        road_input: which road input (one per wheel), 0 for the quarter bus.
    """
    frequency = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    omega = 2.0 * math.pi * frequency
    columns = slice(2 * road_input, 2 * road_input + 2)
    road = _road_columns(omega, kind)  # (K, 2)
    if not form.sampled:
        a, b, c, d = _continuous_loop(plant, form)
        b, d = b[:, columns], d[:, columns]
        n = len(a)
        rhs = np.einsum("ij,kj->ki", b, road)[..., None]
        states = np.linalg.solve(1j * omega[:, None, None] * np.eye(n) - a, rhs)[..., 0]
        values = states @ c.T + road @ d.T
        kx, kz, kr = _force_law(plant, form.on_observations())
        force = states[:, :len(plant.a)] @ kx + states[:, len(plant.a):] @ kz + road @ kr[columns]
    else:
        values, force = _sampled_response(plant, form.on_observations(), omega, road, columns)
    return {**dict(zip(OUTPUTS, values.T)), "force": force}


def _force_law(plant: LinearPlant, form: LinearController):
    """(kx, kz, kr) of F = kx x + kz z + kr r in the continuous loop (the algebraic loop of the
    accelerations solved)."""
    dy = float(form.d @ plant.d_obs_force)
    s = 1.0 / (1.0 - dy)
    return s * (form.d @ plant.c_obs), s * form.c, s * (form.d @ plant.d_obs_road)


def _sampled_response(plant: LinearPlant, form: LinearController, omega, road, columns) -> np.ndarray:
    """The discrete loop: state (x_k, z_k, F_(k-1)); outputs at t_k with F_k (module text)."""
    period = plant.control_period_s
    n, m = len(plant.a), len(form.a)
    phi = linalg.expm(plant.a * period)
    augmented = np.zeros((n + 1, n + 1))
    augmented[:n, :n], augmented[:n, n] = plant.a, plant.b_force
    gamma = linalg.expm(augmented * period)[:n, n]
    psi = _zoh_road(plant.a, plant.b_road[:, columns], period, omega) @ road[..., None]  # (K, n, 1)
    cy, dyf, dyr = plant.c_obs, plant.d_obs_force, plant.d_obs_road[:, columns] @ road.T  # dyr (n_obs, K)
    # F_k = fx x + fz z + fp p + fr r_k
    fx, fz, fp = form.d @ cy, form.c, float(form.d @ dyf)
    fr = form.d @ dyr  # (K,)
    size = n + m + 1
    ad = np.zeros((size, size))
    ad[:n, :n] = phi + np.outer(gamma, fx)
    ad[:n, n:n + m] = np.outer(gamma, fz)
    ad[:n, -1] = gamma * fp
    ad[n:n + m, :n] = form.b @ cy
    ad[n:n + m, n:n + m] = form.a
    ad[n:n + m, -1] = form.b @ dyf
    ad[-1, :n], ad[-1, n:n + m], ad[-1, -1] = fx, fz, fp
    bd = np.zeros((len(omega), size), dtype=complex)
    bd[:, :n] = psi[..., 0] + np.outer(fr, gamma)
    bd[:, n:n + m] = (form.b @ dyr).T
    bd[:, -1] = fr
    q = np.exp(1j * omega * period)
    states = np.linalg.solve(q[:, None, None] * np.eye(size) - ad, bd[..., None])[..., 0]
    x, z, p = states[:, :n], states[:, n:n + m], states[:, -1]
    force = x @ fx + z @ fz + p * fp + fr
    d_out_road = plant.d_out_road[:, columns] @ road.T  # (n_out, K)
    return x @ plant.c_out.T + np.outer(force, plant.d_out_force) + d_out_road.T, force


def sampled_loop_stable(plant: LinearPlant, form: LinearController) -> bool:
    """Whether the discrete loop the simulator runs is stable (every eigenvalue inside the unit circle)."""
    probe = _sampled_matrix(plant, form.on_observations())
    return bool(np.max(np.abs(np.linalg.eigvals(probe))) < 1.0)


def _sampled_matrix(plant: LinearPlant, form: LinearController) -> np.ndarray:
    period = plant.control_period_s
    n, m = len(plant.a), len(form.a)
    phi = linalg.expm(plant.a * period)
    augmented = np.zeros((n + 1, n + 1))
    augmented[:n, :n], augmented[:n, n] = plant.a, plant.b_force
    gamma = linalg.expm(augmented * period)[:n, n]
    fx, fz, fp = form.d @ plant.c_obs, form.c, float(form.d @ plant.d_obs_force)
    size = n + m + 1
    ad = np.zeros((size, size))
    ad[:n, :n] = phi + np.outer(gamma, fx)
    ad[:n, n:n + m] = np.outer(gamma, fz)
    ad[:n, -1] = gamma * fp
    ad[n:n + m, :n] = form.b @ plant.c_obs
    ad[n:n + m, n:n + m] = form.a
    ad[n:n + m, -1] = form.b @ plant.d_obs_force
    ad[-1, :n], ad[-1, n:n + m], ad[-1, -1] = fx, fz, fp
    return ad


def road_response(plant: LinearPlant, form: LinearController, frequency_hz, speed_m_s: float,
                  kind: str = "displacement") -> dict[str, np.ndarray]:
    """Response to one road met by every road input in turn, each delayed by its offset / speed."""
    frequency = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    total = {name: np.zeros(len(frequency), dtype=complex) for name in (*OUTPUTS, "force")}
    for index, offset in enumerate(plant.road_offsets_m):
        delay = np.exp(-2j * math.pi * frequency * offset / speed_m_s)
        for name, value in response(plant, form, frequency, kind, index).items():
            total[name] += value * delay
    return total


# -- the independent reference: Appendix A and python-control ---------------------------------

def reference_response(plant_parameters, controller, frequency_hz) -> dict[str, np.ndarray]:
    """The continuous closed loop from Appendix A (``sim.analysis.reference``, one station) with python-control.

    Written from the equations, not from MuJoCo or ``linear_form``: the controllers' laws as
    the papers state them, the LQR with the true tyre deflection (its estimator obeys the tyre's
    own ODE, so in steady state it equals x3), a road displacement input.
    """
    from sim.extras import require

    control = require("dev", "control", "the Appendix A reference (python-control)")
    from controllers.lqr import LQR
    from controllers.passive import Passive
    from controllers.pid import PID
    from controllers.skyhook import Dampers as _Dampers
    from models.vehicle import from_plant
    from sim.analysis.reference import paired_state_matrices

    p = plant_parameters
    a, b = paired_state_matrices(from_plant(p))  # x = (Y1, Y1', Y2, Y2'), u = (F, W, W')
    # measured: defl, defl rate, Y1', Y2', Y2 - W; outputs: Y1'', defl, Ft, Y2 - W
    c_meas = np.array([[1, 0, -1, 0], [0, 1, 0, -1], [0, 1, 0, 0], [0, 0, 0, 1], [0, 0, 1, 0]], dtype=float)
    d_meas = np.zeros((5, 3))
    d_meas[4, 1] = -1.0
    c_out = np.vstack([a[1], [1, 0, -1, 0], [0, 0, -p.k2, -p.c2], [0, 0, 1, 0]])
    d_out = np.vstack([b[1], [0, 0, 0], [0, p.k2, p.c2], [0, -1, 0]])
    plant_ss = control.ss(a, b, np.vstack([c_out, c_meas]), np.vstack([d_out, d_meas]))
    # controller: F from (defl, defl rate, Y1', Y2', x3)
    if isinstance(controller, Passive):
        gains, integral = np.zeros(5), 0.0
    elif isinstance(controller, _Dampers):
        gains = np.array([0, 0, -getattr(controller.params, "c_sky", 0.0),
                          getattr(controller.params, "c_ground", 0.0), 0.0])
        integral = 0.0
    elif isinstance(controller, PID):
        gains, integral = np.array([-controller.kp, -controller.kd, 0, 0, 0]), controller.ki
    elif isinstance(controller, LQR):
        k = controller.gain
        gains, integral = np.array([-k[0], 0, -k[1], -k[3], -k[2]]), 0.0
    else:
        raise NotLinearError(f"no reference law for {type(controller).__name__}")
    if integral:
        law = control.ss([[0.0]], [[-1.0, 0, 0, 0, 0]], [[integral]], [gains])
    else:
        law = control.ss(np.zeros((0, 0)), np.zeros((0, 5)), np.zeros((1, 0)), [gains])
    # feedback from the measured outputs (rows 4..8) into F (input 0)
    route_in = np.zeros((9, 5))
    route_in[4:, :] = np.eye(5)
    route_out = np.zeros((3, 1))
    route_out[0, 0] = 1.0
    loop = control.feedback(plant_ss, control.ss([], [], [], route_out) * law * control.ss([], [], [], route_in.T),
                            sign=+1)
    omega = 2 * math.pi * np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    values = np.array([loop(1j * w) for w in omega])  # (K, 9, 3)
    displacement = values[:, :4, 1] + 1j * omega[:, None] * values[:, :4, 2]
    return dict(zip(OUTPUTS, displacement.T))


def reference_difference(plant_parameters, controller, linear: LinearPlant, frequency_hz) -> float:
    """Max relative difference of MuJoCo's continuous loop from the Appendix A reference, all outputs."""
    ours = response(linear, linear_form(controller, sampled=False), frequency_hz)
    theirs = reference_response(plant_parameters, controller, frequency_hz)
    return max(float(np.max(np.abs(ours[k] - theirs[k]) / np.maximum(np.abs(theirs[k]), 1e-300)))
               for k in OUTPUTS)


def wk_gain(frequency_hz, sample_rate_hz: float | None = None) -> np.ndarray:
    """|Wk| of ISO 2631-1 at ``frequency_hz``: the analogue filter, or the digital one the metrics run."""
    from sim.analysis.comfort import wk_analog_gain, wk_filter

    frequency = np.asarray(frequency_hz, dtype=float)
    if sample_rate_hz is None:
        return wk_analog_gain(frequency)
    _, h = signal.sosfreqz(wk_filter(sample_rate_hz), worN=frequency, fs=sample_rate_hz)
    return np.abs(h)


def sine_fit(t: np.ndarray, values: np.ndarray, frequency_hz: float) -> complex:
    """The complex amplitude X of X e^(j 2 pi f t) fitted (least squares, with a constant) to real samples."""
    w = 2 * math.pi * frequency_hz
    basis = np.column_stack([np.cos(w * t), -np.sin(w * t), np.ones_like(t)])
    coefficients, *_ = np.linalg.lstsq(basis, values, rcond=None)
    return complex(coefficients[0], coefficients[1])


def body_transmissibility(plant: LinearPlant, form: LinearController, frequency_hz) -> np.ndarray:
    """|Y1/W|, the body's displacement per metre of road displacement: |Y1''/W| / omega^2."""
    frequency = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    return np.abs(response(plant, form, frequency)["body_acc"]) / (2.0 * math.pi * frequency) ** 2


def transmissibility_peak(plant: LinearPlant, form: LinearController, fmin_hz: float = 0.1,
                          fmax_hz: float = 100.0) -> tuple[float, float]:
    """(frequency Hz, |Y1/W|) of the body transmissibility's largest peak in [fmin_hz, fmax_hz].

    A fine log grid (2001 points) brackets the peak; scipy's bounded minimiser then locates it on
    the response itself to 1e-9 Hz, so the value is the peak's, not a grid point's (a 400-point grid
    misses the passive bus's lightly damped body peak, 24.34 at 0.8355 Hz, by 5 %).
    """
    from scipy.optimize import minimize_scalar

    grid = np.logspace(math.log10(fmin_hz), math.log10(fmax_hz), 2001)
    values = body_transmissibility(plant, form, grid)
    k = int(np.argmax(values))
    low, high = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    found = minimize_scalar(lambda f: -body_transmissibility(plant, form, [f])[0], bounds=(low, high),
                            method="bounded", options={"xatol": 1e-9})
    if -found.fun < values[k]:  # the peak at an end of the band: the grid point is the maximum
        return float(grid[k]), float(values[k])
    return float(found.x), float(-found.fun)
