"""Semi-active skyhook, groundhook and hybrid: laws that ask a controllable damper only for forces it can give.

Sign convention of the project: F acts +F on the body and -F on the wheel; v = Y1' - Y2' is the
suspension's deflection rate (``suspension_velocity``). A damper dissipates: F v <= 0, F = -c v
with c >= 0. Each law asks for a force; on the semi-active plant (``nonlinear.semi_active``,
``models.quarter_bus.SemiActiveDamper``) the damper gives the nearest one it can, with c in
[c_min, c_max]; on the active actuator the law's own force is applied (held over the period).

Continuous (clipped) laws: the ideal active law's force where it is dissipative, else nothing:

- ``sa_skyhook``: F = -c_sky Y1' when Y1' v > 0, else 0. Karnopp, Crosby and Harwood, "Vibration
  control using semi-active force generators", J. Eng. Industry 96 (1974) 619-626.
- ``sa_groundhook``: F = +c_ground Y2' when Y2' v < 0, else 0 (the wheel-side mirror of skyhook).
  Valasek, Novak, Sika and Vaculin, "Extended ground-hook: new concept of semi-active control of
  truck's suspension", Vehicle System Dynamics 27 (1997) 289-303.
- ``sa_hybrid``: the sum of the two clipped terms, F = -c_sky Y1' [Y1' v > 0] + c_ground Y2' [Y2' v < 0]:
  Ahmadian's hybrid, F = G (alpha sigma_sky + (1 - alpha) sigma_gnd) with G alpha = c_sky,
  G (1 - alpha) = c_ground (Goncalves and Ahmadian, "A hybrid control policy for semi-active vehicle
  suspensions", Shock and Vibration 10 (2003) 59-69). Each term dissipates, so their sum does.

On-off (two-state) laws: the damper hard (c_on) when the ideal active law's force would dissipate,
soft (c_off) otherwise, F = -c v: the simplest realisation of the same switching rule, for a valve
with two settings. The two-state skyhook damper switched by the sign of Y1' v is Karnopp's rule with a
damper of two settings (Rakheja and Sankar, "Vibration and shock isolation performance of a semi-active
'on-off' damper", J. Vib. Acoust. Stress Reliab. Des. 107 (1985) 398-403); the groundhook's and the
hybrid's on-off forms are this project's, by the same rule:

- ``sa_skyhook_onoff``: c_on when Y1' v > 0.
- ``sa_groundhook_onoff``: c_on when Y2' v < 0.
- ``sa_hybrid_onoff``: c_on when the ideal hybrid force -c_sky Y1' + c_ground Y2' dissipates,
  (-c_sky Y1' + c_ground Y2') v < 0. This project's on-off form of the hybrid (the same rule as the
  other two), not one taken from a paper.

At v = 0 every law asks for 0 (a damper gives nothing there). Defaults (``configs/default.yaml``):
the active laws' gains (c_sky 18 400, c_ground 4 000 N s/m) and c_on, c_off = the damper's
default c_max, c_min (25 000, 1 000 N s/m).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from controllers.base import Controller
from controllers.registry import register
from controllers.skyhook import GroundhookParams, HybridParams, SkyhookParams, non_negative


# The continuous laws take their active twins' parameters (and checks): the same gains, a dissipative force.
SaSkyhookParams, SaGroundhookParams, SaHybridParams = SkyhookParams, GroundhookParams, HybridParams


@dataclasses.dataclass(frozen=True)
class OnOffParams:
    """Attributes: c_on, c_off: the damper's hard and soft coefficients, N s/m (0 <= c_off <= c_on)."""

    c_on: float = 25000.0
    c_off: float = 1000.0

    def __post_init__(self):
        non_negative(c_on=self.c_on, c_off=self.c_off)
        if self.c_off > self.c_on:
            raise ValueError(f"c_off: {self.c_off!r} must be <= c_on ({self.c_on!r})")


@dataclasses.dataclass(frozen=True)
class HybridOnOffParams(OnOffParams):
    """Attributes: c_on, c_off as ``OnOffParams``; c_sky, c_ground (>= 0): the ideal hybrid whose
    force decides when the damper is hard."""

    c_sky: float = 18400.0
    c_ground: float = 4000.0

    def __post_init__(self):
        super().__post_init__()
        non_negative(c_sky=self.c_sky, c_ground=self.c_ground)


class _SemiActive(Controller):
    """Reads Y1', Y2' and v as arrays (one bus or several); subclasses give ``force(y1, y2, v)``."""

    vectorised = True

    def __call__(self, observation):
        y1 = np.asarray(observation["body_velocity"], dtype=float)
        y2 = np.asarray(observation["wheel_velocity"], dtype=float)
        v = np.asarray(observation["suspension_velocity"], dtype=float)
        if y1.ndim == y2.ndim == v.ndim == 0:  # one bus: the laws on Python floats, the same IEEE operations
            return self.clip(self.force(float(y1), float(y2), float(v)))  # (np.where costs more than the step)
        return self.clip(self.force(y1, y2, v)[()])

    def force(self, y1, y2, v):
        raise NotImplementedError


def _sky(c_sky, y1, v):
    if isinstance(y1, float):  # one bus (_SemiActive.__call__)
        return -c_sky * y1 if y1 * v > 0 else 0.0
    return np.where(y1 * v > 0, -c_sky * y1, 0.0)


def _ground(c_ground, y2, v):
    if isinstance(y2, float):
        return c_ground * y2 if y2 * v < 0 else 0.0
    return np.where(y2 * v < 0, c_ground * y2, 0.0)


@register("sa_skyhook")
class SaSkyhook(_SemiActive):
    """F = -c_sky Y1' when Y1' v > 0, else 0."""

    Params = SaSkyhookParams

    def force(self, y1, y2, v):
        return _sky(self.params.c_sky, y1, v)


@register("sa_groundhook")
class SaGroundhook(_SemiActive):
    """F = +c_ground Y2' when Y2' v < 0, else 0."""

    Params = SaGroundhookParams

    def force(self, y1, y2, v):
        return _ground(self.params.c_ground, y2, v)


@register("sa_hybrid")
class SaHybrid(_SemiActive):
    """The clipped skyhook term plus the clipped groundhook term."""

    Params = SaHybridParams

    def force(self, y1, y2, v):
        return _sky(self.params.c_sky, y1, v) + _ground(self.params.c_ground, y2, v)


class _OnOff(_SemiActive):
    Params = OnOffParams

    def on(self, y1, y2, v):
        raise NotImplementedError

    def force(self, y1, y2, v):
        if isinstance(v, float):  # one bus (_SemiActive.__call__)
            return -(self.params.c_on if self.on(y1, y2, v) else self.params.c_off) * v
        return -np.where(self.on(y1, y2, v), self.params.c_on, self.params.c_off) * v


@register("sa_skyhook_onoff")
class SaSkyhookOnOff(_OnOff):
    """F = -c v, c = c_on when Y1' v > 0, else c_off."""

    def on(self, y1, y2, v):
        return y1 * v > 0


@register("sa_groundhook_onoff")
class SaGroundhookOnOff(_OnOff):
    """F = -c v, c = c_on when Y2' v < 0, else c_off."""

    def on(self, y1, y2, v):
        return y2 * v < 0


@register("sa_hybrid_onoff")
class SaHybridOnOff(_OnOff):
    """F = -c v, c = c_on when (-c_sky Y1' + c_ground Y2') v < 0, else c_off."""

    Params = HybridOnOffParams

    def on(self, y1, y2, v):
        return (-self.params.c_sky * y1 + self.params.c_ground * y2) * v < 0
