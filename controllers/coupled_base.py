"""The base of the whole-vehicle controllers (``controllers/coupled.py``) and the corner-to-modal map."""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from controllers.base import Controller
from models.bus import CORNERS, BusParameters, corner_positions_m
from sim.errors import ConfigError


def corner_to_modal_map(bus: BusParameters) -> np.ndarray:
    """T (rows heave, pitch, [roll]; columns the corners): the body's generalised forces of the corner forces."""
    where = corner_positions_m(bus)
    corners = CORNERS[bus.vehicle]
    rows = [[1.0] * len(corners), [-where[c][0] for c in corners]]
    if bus.vehicle == "full_bus":
        rows.append([where[c][1] for c in corners])
    return np.array(rows)


def distribution_matrix(bus: BusParameters) -> np.ndarray:
    """pinv(T): the corner forces of least norm that give the wanted modal forces exactly (T has full row rank)."""
    return np.linalg.pinv(corner_to_modal_map(bus))


class WholeVehicleController(Controller):
    """A controller of the whole bus: the bus observation in, every corner's force (array, N) out.

    Built with the bus (``models.bus.BusParameters``) besides the parameters, the
    control period and the force limit; ``corners`` and ``name`` are what
    ``sim.suite.fast_episode`` reads.
    """

    per_corner: ClassVar[bool] = False  # controllers.decoupled refuses it
    name: ClassVar[str] = ""
    roll_params: ClassVar[tuple[str, ...]] = ()  # parameters of the roll, which the half bus does not have

    def __init__(self, params, control_period_s, force_limit_n=None, bus: BusParameters | None = None):
        super().__init__(params, control_period_s, force_limit_n)
        if not isinstance(bus, BusParameters):
            raise TypeError(f"a whole-vehicle controller needs the bus (models.bus.BusParameters), got {bus!r}")
        self.bus = bus
        self.corners = CORNERS[bus.vehicle]
        self.full = bus.vehicle == "full_bus"
        if not self.full:
            self._refuse_roll_params(params)

    def _refuse_roll_params(self, params) -> None:
        """On the half bus a roll parameter does nothing: one set to other than its default is refused."""
        defaults = {f.name: f.default for f in dataclasses.fields(params)}
        for key in self.roll_params:
            value = getattr(params, key)
            if value != defaults[key]:
                raise ConfigError(f"controllers.{self.name}.{key}: {value!r} does nothing on the {self.bus.vehicle} "
                                  f"(it has no roll); allowed: its default {defaults[key]!r}, or run.vehicle full_bus")
