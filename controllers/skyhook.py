"""Skyhook, groundhook and their hybrid: ideal active dampers to the sky and to the ground.

Sign convention of the project: F acts +F on the body and -F on the wheel.

- skyhook (Karnopp): a damper from the body to an inertial "sky", F = -c_sky Y1';
- groundhook: a damper from the wheel to the ground, whose force on the wheel is
  -c_ground Y2', so F = +c_ground Y2';
- hybrid: both at once, F = -c_sky Y1' + c_ground Y2'.

These are the ideal active versions (the actuator may push as well as brake;
a semi-active damper would clip the force to the dissipative quadrant). Y1'
and Y2' are the ``body_velocity`` and ``wheel_velocity`` observations
(integrated accelerometers). Defaults (``configs/default.yaml``):
c_sky = 2 zeta sqrt(k_eq m1) with zeta = 0.7 for the body mode on the series
spring k_eq = k1 k2 / (k1 + k2) (18 400 N s/m for Table 1); c_ground = 4 000 N s/m
raises the wheel mode's damping ratio from 0.56 to about 0.71.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from controllers.base import Controller
from controllers.registry import register


def non_negative(**values: float) -> None:
    for name, value in values.items():
        if value < 0:
            raise ValueError(f"{name}: {value!r} must be >= 0 (the sign of each term is fixed, module text)")


@dataclasses.dataclass(frozen=True)
class SkyhookParams:
    """Attributes: c_sky: damping to the sky, N s/m (>= 0)."""

    c_sky: float = 18400.0

    def __post_init__(self):
        non_negative(c_sky=self.c_sky)


@dataclasses.dataclass(frozen=True)
class GroundhookParams:
    """Attributes: c_ground: damping to the ground, N s/m (>= 0)."""

    c_ground: float = 4000.0

    def __post_init__(self):
        non_negative(c_ground=self.c_ground)


@dataclasses.dataclass(frozen=True)
class HybridParams:
    """Attributes: c_sky, c_ground: N s/m (>= 0), as in skyhook and groundhook."""

    c_sky: float = 18400.0
    c_ground: float = 4000.0

    def __post_init__(self):
        non_negative(c_sky=self.c_sky, c_ground=self.c_ground)


class Dampers(Controller):
    """F = -c_sky Y1' + c_ground Y2' (a missing gain is 0), clipped to the force limit; vectorised."""

    vectorised = True

    def __call__(self, observation):
        c_sky = getattr(self.params, "c_sky", 0.0)
        c_ground = getattr(self.params, "c_ground", 0.0)
        force = (-c_sky * np.asarray(observation["body_velocity"], dtype=float)
                 + c_ground * np.asarray(observation["wheel_velocity"], dtype=float))
        return self.clip(force[()])


@register("skyhook")
class Skyhook(Dampers):
    """F = -c_sky Y1'."""

    Params = SkyhookParams


@register("groundhook")
class Groundhook(Dampers):
    """F = +c_ground Y2'."""

    Params = GroundhookParams


@register("hybrid")
class Hybrid(Dampers):
    """F = -c_sky Y1' + c_ground Y2'."""

    Params = HybridParams
