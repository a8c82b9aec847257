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


@register("pid")
class PID(Controller):
    """F = Kp e + Ki integral(e) + Kd de/dt with e = R - (Y1 - Y2); see the module text.

    After each call, ``components`` holds the (P, I, D) terms in N, for debugging.
    """

    Params = PIDParams
    vectorised = True  # numpy operations only; the integral is kept per bus

    def __init__(self, params, control_period_s, force_limit_n=None):
        super().__init__(params, control_period_s, force_limit_n)
        self.kp = params.kp
        self.ki = getattr(params, "ki", 0.0)
        self.kd = getattr(params, "kd", 0.0)
        self.setpoint_m = params.setpoint_m
        self.reset()

    def reset(self) -> None:
        self._integral = 0.0  # the I term itself, N
        self.components = (0.0, 0.0, 0.0)

    def __call__(self, observation):
        error = self.setpoint_m - np.asarray(observation["suspension_deflection"], dtype=float)
        error_rate = -np.asarray(observation["suspension_velocity"], dtype=float)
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
        self.components = (proportional, integral, derivative)
        return self.clip(np.asarray(proportional + integral + derivative)[()])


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
