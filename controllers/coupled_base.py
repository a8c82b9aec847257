"""The base of the whole-vehicle controllers (``controllers/coupled.py``) and the corner-to-modal map.

A whole-vehicle controller is built for a ``models.vehicle.Vehicle``: the half and full bus
(``models.bus.BusParameters`` is taken too, through ``models.vehicle.from_bus``) or the quarter
bus (``models.vehicle.from_plant``: one station "" under a body in heave only, where the modal
map is T = [[1]] and each law reduces to its station form; ``controllers.one_station`` runs it
on the quarter bus's observation).
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from controllers.base import Controller
from models.bus import BusParameters
from models.vehicle import Vehicle, from_bus
from sim.errors import ConfigError

# The observation each body dof's rate is read from (the bus's heave velocity: the integrated
# accelerometer at the centre of mass; pitch and roll: the gyro).
BODY_RATES = {"heave": "heave_velocity", "pitch": "pitch_rate", "roll": "roll_rate"}


def as_vehicle(described: Vehicle | BusParameters) -> Vehicle:
    """The ``Vehicle`` of ``described`` (a Vehicle, or a bus's parameters)."""
    if isinstance(described, Vehicle):
        return described
    if isinstance(described, BusParameters):
        return from_bus(described)
    raise TypeError(f"a whole-vehicle controller needs the vehicle (models.vehicle.Vehicle or "
                    f"models.bus.BusParameters), got {described!r}")


def corner_to_modal_map(described: Vehicle | BusParameters) -> np.ndarray:
    """T (rows the body dofs: heave, pitch, [roll]; columns the stations): the body's generalised
    forces of the station forces (the coefficients of ``Vehicle.suspension_coefficients``)."""
    vehicle = as_vehicle(described)
    coefficients = vehicle.suspension_coefficients()
    return np.array([[coefficients[s][dof] for s in vehicle.station_names] for dof in vehicle.body_dofs])


def distribution_matrix(described: Vehicle | BusParameters) -> np.ndarray:
    """pinv(T): the corner forces of least norm that give the wanted modal forces exactly (T has full row rank)."""
    return np.linalg.pinv(corner_to_modal_map(described))


class WholeVehicleController(Controller):
    """A controller of the whole vehicle: its observation in, every station's force (array, N) out.

    Built with the vehicle (``models.vehicle.Vehicle``, or the bus's ``models.bus.BusParameters``)
    besides the parameters, the control period and the force limit; ``corners`` and ``name`` are
    what ``sim.suite.fast_episode`` reads.
    """

    per_corner: ClassVar[bool] = False  # controllers.decoupled refuses it
    name: ClassVar[str] = ""
    # Parameters of a body dof, which a vehicle without that dof does not have (the half bus: roll;
    # the quarter bus: pitch and roll): one set to other than its default is refused there.
    pitch_params: ClassVar[tuple[str, ...]] = ()
    roll_params: ClassVar[tuple[str, ...]] = ()
    linear_law: ClassVar[bool] = False  # a linear time-invariant law (its tables say "no form", not "not linear")

    def __init__(self, params, control_period_s, force_limit_n=None, bus: Vehicle | BusParameters | None = None):
        super().__init__(params, control_period_s, force_limit_n)
        self.vehicle = vehicle = as_vehicle(bus)
        self.bus = bus if isinstance(bus, BusParameters) else None
        self.corners = vehicle.station_names
        self.body_dofs = vehicle.body_dofs
        self.full = "roll" in vehicle.body_dofs
        for dof, keys in (("pitch", self.pitch_params), ("roll", self.roll_params)):
            if dof not in vehicle.body_dofs:
                self._refuse_params(params, keys, dof)

    def body_rates(self, observation) -> list[float]:
        """The body's rates, one per body dof (``BODY_RATES``)."""
        return [float(observation[BODY_RATES[dof]]) for dof in self.body_dofs]

    def _refuse_params(self, params, keys, dof: str) -> None:
        """On a vehicle without ``dof`` its parameters do nothing: one set to other than its default is refused."""
        defaults = {f.name: f.default for f in dataclasses.fields(params)}
        for key in keys:
            value = getattr(params, key)
            if value != defaults[key]:
                raise ConfigError(f"controllers.{self.name}.{key}: {value!r} does nothing on the {self.vehicle.name} "
                                  f"(it has no {dof}); allowed: its default {defaults[key]!r}, or run.vehicle "
                                  f"{'full_bus' if dof == 'roll' else 'half_bus or full_bus'}")
