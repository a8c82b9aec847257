"""The passive suspension: no active force."""

from __future__ import annotations

import numpy as np

from controllers.base import Controller
from controllers.registry import register


@register("passive")
class Passive(Controller):
    """F = 0: the bus on its springs and dampers alone."""

    vectorised = True

    def __call__(self, observation):
        return np.zeros_like(observation["suspension_deflection"], dtype=float)[()]
