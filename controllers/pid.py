"""The PID family of Section 3.1 (Eq. 1): P, PI and PD are presets of one PID.

The controlled output is the suspension deflection Y1 - Y2 with reference
R = 0, so the error is e = R - (Y1 - Y2) and

    F = Kp e + Ki * integral(e dt) + Kd de/dt.

The derivative is taken from the measured deflection rate (a relative
velocity sensor), not from differences of e, so it carries no extra lag or
noise amplification. The integral advances by Ki e dt each period (backward
rectangle). Anti-windup when the actuator saturates: the integral term is
clamped to the force limit, and it stops growing while the output is
saturated in the direction the error pushes it (conditional integration).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from controllers.base import Controller
from controllers.registry import register


@dataclasses.dataclass(frozen=True)
class _Gains:
    """Checks, for every preset, that the gains it has are >= 0."""

    def __post_init__(self):
        for name in ("kp", "ki", "kd"):
            value = getattr(self, name, 0.0)
            if value < 0:
                raise ValueError(f"{name}: {value!r} must be >= 0 (e = R - (Y1 - Y2) already carries the sign)")


@dataclasses.dataclass(frozen=True)
class PIDParams(_Gains):
    """Gains of Eq. (1) and the reference deflection.

    Attributes:
        kp: proportional gain, N/m.
        ki: integral gain, N/(m s).
        kd: derivative gain, N s/m.
        setpoint_m: reference deflection R, m (0 in the paper).
    """

    kp: float
    ki: float
    kd: float
    setpoint_m: float = 0.0


@dataclasses.dataclass(frozen=True)
class PParams(_Gains):
    kp: float
    setpoint_m: float = 0.0


@dataclasses.dataclass(frozen=True)
class PIParams(_Gains):
    kp: float
    ki: float
    setpoint_m: float = 0.0


@dataclasses.dataclass(frozen=True)
class PDParams(_Gains):
    kp: float
    kd: float
    setpoint_m: float = 0.0


def pid_law(kp, ki, kd, period, setpoint, limit, held, measured, measured_rate):
    """One step of Eq. (1) for one bus: the Python controller calls it on floats (a few buses),
    ``controllers.pid_compiled`` compiles it with numba for ``sim.batch``'s loops.

    Args:
        kp, ki, kd: the gains, N/m, N/(m s), N s/m; period: the control period, s.
        setpoint: the reference deflection R, m.
        limit: the force limit, N; NaN for none (the comparisons are then false).
        held: the I term after the previous step, N.
        measured, measured_rate: the deflection Y1 - Y2, m, and its rate, m/s.

    Returns:
        (F before the controller's clip, N; the I term now, N). The integral is clamped to
        +-limit and held while the output is saturated the way the error pushes it (module
        text). Comparisons only bound a value, so a NaN passes as through np.minimum/np.maximum;
        the sign test is written as comparisons, which numba and Python read alike.
    """
    error = setpoint - measured
    proportional = kp * error
    derivative = kd * -measured_rate
    integral = held + ki * error * period
    if limit == limit:
        if integral > limit:
            integral = limit
        elif integral < -limit:
            integral = -limit
        unclamped = proportional + integral + derivative
        if abs(unclamped) > limit and (error > 0.0) == (unclamped > 0.0) and (error < 0.0) == (unclamped < 0.0):
            integral = held  # winding up: hold it
    return proportional + integral + derivative, integral


@register("pid")
class PID(Controller):
    """F = Kp e + Ki integral(e) + Kd de/dt with e = R - (Y1 - Y2); see the module text.

    After each call, ``components`` holds the (P, I, D) terms in N, for debugging.
    """

    Params = PIDParams
    vectorised = True  # numpy operations for many buses; the integral is kept per bus

    def __init__(self, params, control_period_s, force_limit_n=None):
        super().__init__(params, control_period_s, force_limit_n)
        self.kp = params.kp
        self.ki = getattr(params, "ki", 0.0)
        self.kd = getattr(params, "kd", 0.0)
        self.setpoint_m = params.setpoint_m
        self.reset()

    def reset(self) -> None:
        self._integral = 0.0  # the I term itself, N (a list of floats per bus on the float path)
        self._components, self._float_terms = (0.0, 0.0, 0.0), None

    @property
    def components(self) -> tuple:
        """The (P, I, D) terms of the last call, N: floats for one bus, arrays for several."""
        if self._float_terms is not None:  # the float path's, by the expressions of pid_law
            deflections, rates, integrals, one = self._float_terms
            terms = ([self.kp * (self.setpoint_m - measured) for measured in deflections], integrals,
                     [self.kd * -measured_rate for measured_rate in rates])
            self._components, self._float_terms = (tuple(term[0] for term in terms) if one
                                             else tuple(np.array(term) for term in terms)), None
        return self._components

    def __call__(self, observation):
        deflection = np.asarray(observation["suspension_deflection"], dtype=float)
        rate = np.asarray(observation["suspension_velocity"], dtype=float)
        if deflection.ndim <= 1 and deflection.size <= _FLOAT_PATH_MAX and rate.shape == deflection.shape:
            return self._call_floats(deflection, rate)
        # Many buses: numpy, the same operations as pid_law element by element (a test holds them
        # to each other bit for bit); a numba call here measured slower than these array operations.
        error = self.setpoint_m - deflection
        error_rate = -rate
        proportional = self.kp * error
        derivative = self.kd * error_rate
        integral = self._integral + self.ki * error * self.control_period_s
        if self.force_limit_n is not None:
            limit = self.force_limit_n
            integral = np.minimum(np.maximum(integral, -limit), limit)  # np.clip, at a third of its cost
            unclamped = proportional + integral + derivative
            winding_up = (np.abs(unclamped) > limit) & (np.sign(error) == np.sign(unclamped))
            integral = np.where(winding_up, self._integral, integral)
        self._integral = integral
        self._components, self._float_terms = (proportional, integral, derivative), None
        return self.clip(np.asarray(proportional + integral + derivative)[()])

    def _call_floats(self, deflection: np.ndarray, rate: np.ndarray):
        """``__call__`` for one bus or a few (a bus's corners) on Python floats, for a fraction of
        the cost of some twenty numpy calls on four numbers; ``pid_law``, the law the compiled loops run
        too (a test holds both paths to the numpy expressions bit for bit)."""
        one = deflection.ndim == 0
        deflections, rates = ([deflection.item()], [rate.item()]) if one else (deflection.tolist(), rate.tolist())
        previous = self._integral
        if type(previous) is not list:  # 0.0 after reset, or an array left by the array path
            previous = np.broadcast_to(np.asarray(previous, dtype=float), (len(deflections),)).tolist()
        kp, ki, kd, period, setpoint = self.kp, self.ki, self.kd, self.control_period_s, self.setpoint_m
        limit = math.nan if self.force_limit_n is None else float(self.force_limit_n)
        integrals, forces = [], []
        for measured, measured_rate, held in zip(deflections, rates, previous):
            force, integral = pid_law(kp, ki, kd, period, setpoint, limit, held, measured, measured_rate)
            if force > limit:  # Controller.clip by comparisons (false for no limit, NaN)
                force = limit
            elif force < -limit:
                force = -limit
            integrals.append(integral)
            forces.append(force)
        self._integral = integrals
        self._float_terms = (deflections, rates, integrals, one)  # components, computed when asked
        return forces[0] if one else np.array(forces)


# Up to this many buses (a bus's corners), the PID runs on Python floats (PID._call_floats).
_FLOAT_PATH_MAX = 8


@register("p")
class P(PID):
    """The P preset: Ki = Kd = 0."""

    Params = PParams


@register("pi")
class PI(PID):
    """The PI preset: Kd = 0."""

    Params = PIParams


@register("pd")
class PD(PID):
    """The PD preset: Ki = 0."""

    Params = PDParams
