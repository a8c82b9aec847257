"""A whole-vehicle controller on the quarter bus: the quarter bus's observation in, one force out.

The quarter bus is the one-station vehicle (``models.vehicle.from_plant``: station "" under a
body in heave only), and every whole-vehicle controller of ``controllers.coupled`` is built for
it as for the bus. Its observation is the quarter bus's (``sim.suite.tasks.OBSERVATIONS``,
scalars): ``OneStation`` gives the controller the station's sensors as arrays of one station,
and the body's heave velocity, which on one station at the centre of mass is the body point's
velocity (``body_velocity``: the integrated accelerometer, as the bus's ``heave_velocity``);
the controller's one force comes back as a number, so the quarter bus's episode, trace and
metrics take it as any controller's (``sim.suite.episode.build_controller`` builds it).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from controllers.base import Controller
from controllers.coupled_base import WholeVehicleController
from controllers.decoupled import CORNER_SENSORS, PREVIEW_SENSORS


class OneStation(Controller):
    """``coupled`` (built for a one-station vehicle) behind the quarter bus's controller interface.

    Attributes:
        coupled: the whole-vehicle controller; ``name``, ``params`` and ``components`` are its.
    """

    def __init__(self, coupled: WholeVehicleController):
        if len(coupled.corners) != 1 or coupled.body_dofs != ("heave",):
            raise ValueError(f"controller {coupled.name!r} is built for stations {coupled.corners} and body "
                             f"{coupled.body_dofs}; the quarter bus has one station and heave")
        self.Params = coupled.Params  # the base's check: the coupled controller's own parameters
        super().__init__(coupled.params, coupled.control_period_s, coupled.force_limit_n)
        self.coupled = coupled
        self.name = coupled.name

    @property
    def components(self):
        """The coupled controller's components (nn_coupled: F_P, F_NN), each the one station's, N."""
        return tuple(float(np.reshape(c, -1)[0]) for c in self.coupled.components)

    def reset(self) -> None:
        self.coupled.reset()

    def __call__(self, observation: Mapping[str, np.ndarray]) -> float:
        station = {key: _one_station(observation[key]) for key in CORNER_SENSORS}
        station["heave_velocity"] = station["body_velocity"][0]
        for key in PREVIEW_SENSORS:  # the road preview's scan, when the quarter bus has the sensor (full_mpc reads it)
            if key in observation:
                station[key] = observation[key]
        return float(self.coupled(station)[0])


def _one_station(value) -> np.ndarray:
    """``value`` as an array of one station: a float64 array's view (the quarter bus's 0-d values: a
    seventh of the cost of ``np.reshape(np.asarray(value, dtype=float), 1)``, the same number), else that."""
    if type(value) is np.ndarray and value.dtype.char == "d":
        return value.reshape(1)
    return np.reshape(np.asarray(value, dtype=float), 1)
