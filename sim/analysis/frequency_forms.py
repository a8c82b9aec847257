"""Controllers' linear state-space forms: a station's law, and the whole vehicle's.

A station law (``LinearController``) gives one station's F from that station's observations
(``sim.suite.layout.OBSERVATIONS``): the built-in passive, P, PI, PD, PID, skyhook,
groundhook, hybrid and LQR have one (``linear_form``); a plugin declares its own with a method
``linear_form(self, sampled: bool) -> LinearController``. A vehicle law (``VehicleLaw``) gives
every station's force from the vehicle's observations (``sim.analysis.frequency_plant.row_names``):
a decoupled controller is its station laws side by side (``vehicle_law``), and the whole-vehicle
ones have their own: ``modal_skyhook`` (and ``roll_skyhook``) a static gain on the body's rates
(and roll) distributed by pinv(T), ``full_lqr`` its gains and its tyre-deflection estimators.

Each form comes continuous (the usual approximation: the PID integral as 1/s, an estimator as
its ODE) or sampled (one step per control period, the recurrence the controller runs: the PID's
backward-rectangle integral, the estimators' exponential update with the mean tyre force of the
period's ends, ``full_lqr``'s own last force in its estimator). The force limit is not part of a
linear form: these are the unlimited actuator's laws (or a limited one's while it does not saturate).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from sim.suite.layout import OBSERVATIONS

OBSERVATION_NAMES = tuple(OBSERVATIONS)


@dataclasses.dataclass(frozen=True)
class VehicleLaw:
    """Forces from the observations ``inputs``: z' = A z + B y, F = C z + D y (or z_(k+1) = A z_k + B y_k).

    Attributes:
        inputs: observation names (a vehicle's: ``sim.analysis.frequency_plant.row_names``), the columns of B and D.
        a, b, c, d: (n_z x n_z, n_z x n_y, m x n_z, m x n_y), m the stations; n_z may be 0. A station law
            (``LinearController``) has one force: C and D are then vectors (n_z, n_y).
        sampled: False: continuous time; True: one step per control period, the form the controller runs.
    """

    inputs: tuple[str, ...]
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    sampled: bool = False

    def on(self, names: tuple[str, ...]) -> "VehicleLaw":
        """The same law with B and D spread over the observations ``names`` (a plant's), as float arrays."""
        unknown = [name for name in self.inputs if name not in names]
        if unknown:
            raise ValueError(f"linear form inputs {unknown} are not observations here; choose from "
                             f"{', '.join(names)}")
        columns = [names.index(name) for name in self.inputs]
        states, forces = len(self.a), np.shape(self.d)[:-1]  # forces: () for a station law
        b = np.zeros((states, len(names)))
        d = np.zeros(forces + (len(names),))
        b[:, columns] = np.asarray(self.b, dtype=float).reshape(states, len(self.inputs))
        d[..., columns] = np.asarray(self.d, dtype=float)
        return dataclasses.replace(self, inputs=tuple(names), b=b, d=d,
                                   a=np.asarray(self.a, dtype=float).reshape(states, states),
                                   c=np.asarray(self.c, dtype=float).reshape(forces + (states,)))


class LinearController(VehicleLaw):
    """A station law: one station's F from that station's observations (``sim.suite.layout.OBSERVATIONS``);
    C and D are vectors (``VehicleLaw``'s attributes)."""

    @classmethod
    def static(cls, gains: dict[str, float], sampled: bool = False) -> "LinearController":
        """F = sum of gain x observation, no state."""
        inputs = tuple(gains)
        return cls(inputs, np.zeros((0, 0)), np.zeros((0, len(inputs))), np.zeros(0),
                   np.array([gains[name] for name in inputs], dtype=float), sampled)

    def on_observations(self) -> "LinearController":
        """The same controller with B and D spread over all of ``OBSERVATION_NAMES``."""
        return self.on(OBSERVATION_NAMES)


class NotLinearError(ValueError):
    """The controller has no state-space form (the neural network, a plugin without ``linear_form``)."""


def linear_form(controller, sampled: bool = False) -> LinearController:
    """The state-space form of a built-in station controller, or the one a plugin declares (module text).

    Raises:
        NotLinearError: the controller is not linear time invariant.
    """
    from controllers.lqr import LQR
    from controllers.passive import Passive
    from controllers.pid import PID
    from controllers.skyhook import Dampers  # the family's shared base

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
    if isinstance(controller, Dampers):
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
        return lqr_form(controller, sampled)
    raise NotLinearError(f"controller {type(controller).__name__} has no linear state-space form; linear ones: "
                         "passive, p, pi, pd, pid, skyhook, groundhook, hybrid, lqr, or a plugin with linear_form(sampled); "
                         "on the half and full bus also full_lqr, modal_skyhook, roll_skyhook")


def lqr_form(controller, sampled: bool = False) -> LinearController:
    """The form of ``controllers.lqr``'s F = -K (x1, x2, x3_hat, x4) with its tyre-deflection estimator, for the
    gain ``controller.gain`` (the continuous LQR's; ``controllers.preview_lqr``'s discrete one, whose preview
    feed-forward is not part of it: ``sim.analysis.preview.sampled_loop``)."""
    p = controller.params
    period = controller.control_period_s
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


def decoupled_law(forms, vehicle) -> VehicleLaw:
    """Station laws side by side: ``forms[i]`` (a ``LinearController``) at station i of ``vehicle``, on
    that station's observations (``Vehicle.column``), each with its own state."""
    forms = [form.on_observations() for form in forms]
    sizes = [len(form.a) for form in forms]
    nz, m = sum(sizes), len(forms)
    inputs = tuple(vehicle.column(name, s.name) for s in vehicle.stations for name in OBSERVATION_NAMES)
    a, b = np.zeros((nz, nz)), np.zeros((nz, len(inputs)))
    c, d = np.zeros((m, nz)), np.zeros((m, len(inputs)))
    start, ny = 0, len(OBSERVATION_NAMES)
    for i, (form, size) in enumerate(zip(forms, sizes)):
        states, columns = slice(start, start + size), slice(i * ny, (i + 1) * ny)
        a[states, states], b[states, columns] = form.a, form.b
        c[i, states], d[i, columns] = form.c, form.d
        start += size
    return VehicleLaw(inputs, a, b, c, d, forms[0].sampled)


def vehicle_law(controller, vehicle, sampled: bool = False) -> VehicleLaw:
    """The ``VehicleLaw`` of ``controller`` on ``vehicle``: a quarter-bus controller (one station), a
    ``controllers.decoupled.Decoupled`` (its corners' station laws), ``full_lqr``, ``modal_skyhook`` or
    ``roll_skyhook`` (module text).

    Raises:
        NotLinearError: the controller (or a corner's) is not linear time invariant.
    """
    from controllers.coupled import FullLQR, ModalSkyhook
    from controllers.decoupled import Decoupled

    if isinstance(controller, FullLQR):
        return _full_lqr_law(controller, vehicle, sampled)
    if isinstance(controller, ModalSkyhook):
        return _modal_skyhook_law(controller, sampled)
    if isinstance(controller, Decoupled):
        corners = controller.controllers * (len(vehicle.stations) if controller.vectorised else 1)
        return decoupled_law([linear_form(c, sampled) for c in corners], vehicle)
    if getattr(controller, "corners", None) is not None:  # another whole-vehicle controller (nn_coupled)
        raise NotLinearError(f"controller {getattr(controller, 'name', type(controller).__name__)} has no linear "
                             "state-space form; the whole-vehicle linear ones: full_lqr, modal_skyhook, roll_skyhook")
    return decoupled_law([linear_form(controller, sampled)], vehicle)


def _body_rates(full: bool) -> list[str]:
    return ["heave_velocity", "pitch_rate"] + (["roll_rate"] if full else [])


def _modal_skyhook_law(controller, sampled: bool) -> VehicleLaw:
    """F = pinv(T) Q, Q = -c (Z', theta', phi') (- k_roll phi on the roll): controllers/coupled.py, unclipped."""
    inputs = _body_rates(controller.full)
    gains = -controller.distribution * controller.modal_damping  # column j: modal rate j's forces
    if controller.full and controller.params.k_roll:
        inputs.append("roll")
        gains = np.hstack([gains, -controller.params.k_roll * controller.distribution[:, 2:3]])
    return VehicleLaw(tuple(inputs), np.zeros((0, 0)), np.zeros((0, len(inputs))), np.zeros((len(gains), 0)),
                      gains, sampled)


def _full_lqr_law(controller, vehicle, sampled: bool) -> VehicleLaw:
    """controllers/full_lqr.py: F = -(P (d, t_hat[, phi]) + V (rates, Y2')), each corner's t_hat from
    c2 t' + k2 t = -Ft, Ft = m2 Y2'' - k1 d - c1 d' + F (sampled: the exact update with the mean Ft of the
    period's ends and the force the controller commanded the period before)."""
    corners = controller.corners
    nc = len(corners)
    stations = [controller.bus.corners[c] for c in corners]
    m2, k1, c1, k2, c2 = (np.array([getattr(s, key) for s in stations]) for key in ("m2", "k1", "c1", "k2", "c2"))
    column = lambda base: [vehicle.column(base, c) for c in corners]  # noqa: E731
    rates = _body_rates(controller.full)
    inputs = tuple(column("suspension_deflection") + column("suspension_velocity") + column("wheel_acceleration")
                   + column("wheel_velocity") + rates + (["roll"] if controller.roll_from_gyro else []))
    ny = len(inputs)
    deflection, deflection_rate, wheel_acc = (np.eye(nc, ny, k * nc) for k in range(3))
    velocities = np.vstack([np.eye(ny)[4 * nc:4 * nc + len(rates)], np.eye(ny)[3 * nc:4 * nc]])  # (rates, Y2')
    position = controller.position_gain
    on_deflection, on_tyre = position[:, :nc], position[:, nc:2 * nc]
    static = -(on_deflection @ deflection + controller.velocity_gain @ velocities)
    if controller.roll_from_gyro:
        static = static - np.outer(position[:, 2 * nc], np.eye(ny)[-1])
    tyre_input = m2[:, None] * wheel_acc - k1[:, None] * deflection - c1[:, None] * deflection_rate  # Ft - F
    if not sampled:  # z = t_hat; F = -P_t z + static y; c2 z' = -k2 z - (tyre_input y + F)
        c = -on_tyre
        a = -np.diag(k2 / c2) - c / c2[:, None]
        b = -(tyre_input + static) / c2[:, None]
        return VehicleLaw(inputs, a, b, c, static, False)
    decay = np.exp(-k2 / c2 * controller.control_period_s)
    g = (1.0 - decay) / (2.0 * k2)
    eye, zero = np.eye(nc), np.zeros((nc, nc))
    # z_k = (t_hat_(k-1), Ft_(k-1), F_(k-1)); t_hat_k = decay t_hat_(k-1) - g (Ft_(k-1) + Ft_k), Ft_k = tyre_input y_k + F_(k-1)
    estimate_state = np.hstack([np.diag(decay), -np.diag(g), -np.diag(g)])
    estimate_input = -g[:, None] * tyre_input
    c = -on_tyre @ estimate_state
    d = static - on_tyre @ estimate_input
    a = np.vstack([estimate_state, np.hstack([zero, zero, eye]), c])
    b = np.vstack([estimate_input, tyre_input, d])
    return VehicleLaw(inputs, a, b, c, d, True)
