"""The semi-active laws (``controllers.semi_active``) as the compiled loops run them: parameters, one force.

Each of the six laws asks for a force from Y1' (``body_velocity``), Y2' (``wheel_velocity``) and
v = Y1' - Y2' (``suspension_velocity``): the clipped sky/ground/hybrid laws (the ideal force where it
dissipates, else 0) and their on-off forms (F = -c v, c = c_on or c_off by the same switching rule).
``force`` does the numpy code's IEEE operations in its order (``np.where`` picks one of two values
computed the same way; ``-c * y`` is ``(-c) * y`` in both), so the compiled loop gives the Python
loop's forces bit for bit; the controller's clip to its force limit is the caller's, as for every law.

What the damper then gives is the plant's business: on the active actuator (the batched copies' only
plant) the law's force is applied; the semi-active damper of ``nonlinear.semi_active`` (its
request-to-coefficient map and first-order lag, ``models.quarter_bus.SemiActiveDamper``) is a
nonlinear plant, which the batched copies do not build (``sim.batch.eligibility.batch_reason``).
"""

from __future__ import annotations

import numpy as np

from controllers.numba_cache import cached_njit

# The laws, by their index in ``force``'s parameters.
SKY, GROUND, HYBRID, SKY_ONOFF, GROUND_ONOFF, HYBRID_ONOFF = range(6)


def parameters_and_reason(controller) -> tuple[np.ndarray | None, str]:
    """(kind, c_sky, c_ground, c_on, c_off) of a semi-active controller in its library form, and why;
    (None, "") for any other controller (a subclass that changes how it computes its force included)."""
    from controllers import semi_active as sa

    kind = type(controller)
    if kind.__call__ is not sa.SaSkyhook.__call__:  # the six share their __call__ (read, force, clip)
        return None, ""
    laws = ((sa.SaSkyhook, SKY, "force", "sa_skyhook"), (sa.SaGroundhook, GROUND, "force", "sa_groundhook"),
            (sa.SaHybrid, HYBRID, "force", "sa_hybrid"), (sa.SaSkyhookOnOff, SKY_ONOFF, "on", "sa_skyhook_onoff"),
            (sa.SaGroundhookOnOff, GROUND_ONOFF, "on", "sa_groundhook_onoff"),
            (sa.SaHybridOnOff, HYBRID_ONOFF, "on", "sa_hybrid_onoff"))
    for library, code, method, name in laws:
        if isinstance(controller, library) and getattr(kind, method) is getattr(library, method) \
                and kind.force is library.force:
            p = controller.params
            values = [float(getattr(p, key, 0.0)) for key in ("c_sky", "c_ground", "c_on", "c_off")]
            return np.array([float(code), *values]), f"law semi-active ({name})"
    return None, ""


@cached_njit
def force(parameters, y1, y2, v):  # pragma: no cover - compiled
    """The force the law of ``parameters`` asks for (before its clip), as the controller's ``force``."""
    kind = int(parameters[0])
    c_sky, c_ground, c_on, c_off = parameters[1], parameters[2], parameters[3], parameters[4]
    if kind == SKY:  # np.where(y1 * v > 0, -c_sky * y1, 0.0)
        return -c_sky * y1 if y1 * v > 0 else 0.0
    if kind == GROUND:  # np.where(y2 * v < 0, c_ground * y2, 0.0)
        return c_ground * y2 if y2 * v < 0 else 0.0
    if kind == HYBRID:  # the sum of the two
        return (-c_sky * y1 if y1 * v > 0 else 0.0) + (c_ground * y2 if y2 * v < 0 else 0.0)
    if kind == SKY_ONOFF:
        on = y1 * v > 0
    elif kind == GROUND_ONOFF:
        on = y2 * v < 0
    else:  # HYBRID_ONOFF: the ideal hybrid force dissipates
        on = (-c_sky * y1 + c_ground * y2) * v < 0
    return -(c_on if on else c_off) * v  # -np.where(on, c_on, c_off) * v
