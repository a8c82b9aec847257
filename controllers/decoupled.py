"""Decoupled control of a bus, the paper's scheme: a quarter-bus controller at every wheel station.

``Decoupled`` turns any quarter-bus controller into the bus's: each corner's
controller sees only that corner's own sensors (the keys of
``sim.suite.tasks.OBSERVATIONS``, here ``CORNER_SENSORS``) and returns that
corner's force. Two ways, the same forces:

- one instance per corner (``vectorise=False``): each keeps its own state (the
  PID's integral, the nn's network, which learns on line on its own corner);
- one vectorised instance over the corners (``vectorise=True``, for controllers
  whose class says ``vectorised``: P, PI, PD, PID, skyhook, groundhook, hybrid,
  passive, nn): the observation arrays of all corners in one call, state kept per corner.

By default (``vectorise=None``) a vectorised class runs vectorised. A controller
class that sets ``per_corner = False`` (a whole-vehicle controller, or one that
needs more than its corner's sensors) is refused.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from controllers.base import Controller
from sim.errors import UserError

# The per-corner sensors, the keys of sim.suite.tasks.OBSERVATIONS (a test checks they match).
CORNER_SENSORS = ("suspension_deflection", "suspension_velocity", "body_acceleration",
                  "body_velocity", "wheel_acceleration", "wheel_velocity")
# The road preview of each corner, when the bus has the sensor (sim.suite.preview.OBSERVATIONS).
PREVIEW_SENSORS = ("road_preview", "road_preview_age_s")


def runs_per_corner(cls: type) -> bool:
    """Whether controller class ``cls`` can run on one corner's sensors (``per_corner``, default True)."""
    return bool(getattr(cls, "per_corner", True))


def check_per_corner(name: str, cls: type) -> None:
    """Raises UserError (one line) when controller ``name`` cannot run per corner."""
    if not runs_per_corner(cls):
        raise UserError(f"controller {name!r} cannot run per corner ({cls.__name__}.per_corner is False); "
                        "a bus runs quarter-bus controllers one per wheel station")


class Decoupled:
    """One quarter-bus controller per corner, or one vectorised over them (module text).

    Args:
        make: builds one controller (called once when vectorised, else once per corner).
        corners: the vehicle's corner names, in the order of the observation arrays.
        vectorise: True, False, or None for the class's own ``vectorised``.
        name: the controller's registered name, for results and messages.

    Raises:
        UserError: the controller cannot run per corner.
        ValueError: ``vectorise=True`` for a class that is not vectorised.
    """

    def __init__(self, make: Callable[[], Controller], corners: Sequence[str], vectorise: bool | None = None,
                 name: str | None = None):
        first = make()
        cls = type(first)
        self.name = name or getattr(first, "name", cls.__name__)
        check_per_corner(self.name, cls)
        vectorised = bool(getattr(cls, "vectorised", False))
        if vectorise and not vectorised:
            raise ValueError(f"controller {self.name!r} is not vectorised; run it with one instance per corner")
        self.corners = tuple(corners)
        self.vectorised = vectorised if vectorise is None else bool(vectorise)
        self.controllers = [first] if self.vectorised else [first] + [make() for _ in self.corners[1:]]

    def reset(self) -> None:
        """Resets every corner's controller."""
        for controller in self.controllers:
            controller.reset()

    def __call__(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        """The force of every corner, N, array in corner order, from each corner's own sensors."""
        keys = CORNER_SENSORS if PREVIEW_SENSORS[0] not in observation else CORNER_SENSORS + PREVIEW_SENSORS
        return self.corner_forces({key: observation[key] for key in keys})

    def corner_forces(self, sensors: dict[str, np.ndarray]) -> np.ndarray:
        """``__call__`` on a dict that holds the ``CORNER_SENSORS`` alone, or with the
        ``PREVIEW_SENSORS`` when the bus has them (what the vectorised controller is given), as
        the bus's lean loop builds it (``sim.suite.episode.build_bus_controller``)."""
        n = len(self.corners)
        if self.vectorised:
            forces = np.asarray(self.controllers[0](sensors))
            if forces.shape != (n,) or forces.dtype.kind not in "fiu":  # complex, bool, text: refused
                raise ValueError(f"vectorised controller returned {forces!r}; expected {n} real forces in N")
            return forces if forces.dtype == np.float64 else forces.astype(float)
        forces = np.empty(n)
        for i, (corner, controller) in enumerate(zip(self.corners, self.controllers)):
            force = controller({key: value[i] for key, value in sensors.items()})
            if type(force) is not float:  # the common case costs nothing more
                if isinstance(force, (bool, str, bytes)) or np.size(force) != 1 or not np.isrealobj(force):
                    raise ValueError(f"corner {corner}: controller returned {force!r}; the force in N must be "
                                     "one real number")
            forces[i] = force
        return forces
