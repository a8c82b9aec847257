"""Coupled (whole-vehicle) control of every vehicle with a body (issue 13; the quarter bus: issue 21).

The decoupled scheme of the paper (``controllers/decoupled.py``) runs one
quarter-bus controller per wheel station on that station's own sensors. A
coupled controller sees the whole bus at once, the body's heave, pitch (and
roll) as well as every corner, and returns all the corners' forces together.
They are registered here, beside the decoupled ones (``COUPLED``), not in
``controllers.registry`` (which reserves their names). On the quarter bus (one station
under a body in heave only, ``models.vehicle.from_plant``) T = [[1]] and each reduces to
its station law: ``modal_skyhook`` and ``roll_skyhook`` (whose roll loop has no roll to act
on, as on the half bus) are the skyhook F = -c_heave Y1', ``full_lqr`` is ``lqr``'s design,
``nn_coupled`` is the ``nn`` (tests/test_coupled_one_station.py); ``controllers.one_station``
runs them on the quarter bus's observation. A pitch or roll parameter set on a vehicle
without that dof is refused in one line. Their
parameters are ``controllers.<name>`` of the config, as for every controller.

Sign conventions are those of ``sim/analysis/reference.py`` (ISO 8855; F_c
acts +F on the body point above corner c, -F on its wheel). The corner forces
F act on the body's coordinates (Z, theta, phi) through the body rows of the
reference's force input B_F, the corner-to-modal map

    T = [[1 ...], [-x_c ...], [+y_c ...]]       (heave force, pitch moment, roll moment) = T F,

x_c, y_c the corner's place from the centre of mass (``models.bus.corner_positions_m``).

- ``modal_skyhook``: skyhook dampers on the body's modes. The body's heave,
  pitch and roll velocities (``heave_velocity``: the integrated accelerometer at
  the centre of mass; ``pitch_rate`` and ``roll_rate``: the gyro) give the wanted
  modal force and moments Q = -(c_heave Z', c_pitch theta', c_roll phi') (and,
  the roll option of issue 13 part 2, -k_roll phi on the roll angle,
  ``roll`` = the gyro integrated), distributed to the corners by the minimum-norm
  least-squares solution of T F = Q, F = pinv(T) Q = T' (T T')^-1 Q (half bus:
  T is 2 x 2 and invertible, F = T^-1 Q), then each corner's force clipped to the
  actuator limit. Clipping a corner changes the modal forces the others give
  (no redistribution after saturation: ``saturation: clip``, the default). With
  ``saturation: forces`` or ``accelerations`` F is the nearest in least squares to
  T F = Q within the box |F_c| <= F_max, of least norm among those, the error
  measured in N and N m, or in the body's heave, pitch and roll accelerations
  (/M, /Iyy, /Ixx) (``controllers.box_distribution``; the same F as pinv(T) Q
  whenever no corner saturates). A gain left null is the modal gain
  equivalent to the decoupled skyhook's c_sky at every corner: c_heave = c_corner
  sum_c 1, c_pitch = c_corner sum_c x_c^2, c_roll = c_corner sum_c y_c^2; on a
  bus whose T has orthogonal rows (the default: centre of mass midway), that
  modal skyhook gives exactly the decoupled skyhook's forces (a test).
- ``full_lqr``: ``FullLQR``, the full-state LQR on the reference's 7-DOF (4-DOF)
  model, module text there.
- ``full_mpc``: ``FullMPC``, full_lqr's cost and model as a constrained MPC (the corners' force and rate
  limits, their rattle space), module text in ``controllers/mpc_coupled.py``.
- ``nn_coupled``: ``NeuralCoupled``, the coupled neural scheme: one recurrent hybrid
  network for the whole bus, every station's signals in, every corner's force out,
  learning on line beside a P controller per corner (``controllers/nn_coupled.py``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from controllers.coupled_base import WholeVehicleController, corner_to_modal_map, distribution_matrix
from models.bus import BusParameters
from models.vehicle import Vehicle


SATURATIONS = ("clip", "forces", "accelerations")


def _non_negative(obj) -> None:
    for field in dataclasses.fields(obj):
        value = getattr(obj, field.name)
        if isinstance(value, str):
            continue
        if value is not None and not value >= 0:
            raise ValueError(f"{field.name}: {value!r} must be >= 0")


@dataclasses.dataclass(frozen=True)
class ModalSkyhookParams:
    """Attributes (module text):
        c_corner: per-corner skyhook damping the null modal gains are made equivalent to, N s/m.
        c_heave: heave damping, N s/m (null: c_corner x number of corners).
        c_pitch: pitch damping, N m s/rad (null: c_corner sum x_c^2).
        c_roll: roll damping, N m s/rad (null: c_corner sum y_c^2; the half bus has no roll).
        k_roll: roll-angle stiffness to the sky, N m/rad (the roll option; 0: off).
        saturation: clip (pinv(T) Q clipped per corner) | forces | accelerations (the box-constrained
            least squares of T F = Q, its error in N and N m or in the body's modal accelerations; module text).
    """

    c_corner: float = 18400.0
    c_heave: float | None = None
    c_pitch: float | None = None
    c_roll: float | None = None
    k_roll: float = 0.0
    saturation: str = "clip"

    def __post_init__(self):
        if self.saturation not in SATURATIONS:
            raise ValueError(f"saturation: {self.saturation!r} must be one of {', '.join(SATURATIONS)}")
        _non_negative(self)


class ModalSkyhook(WholeVehicleController):
    """Skyhook on heave, pitch and roll, distributed by pinv of the corner-to-modal map (module text)."""

    Params = ModalSkyhookParams
    name = "modal_skyhook"
    linear_law = True  # linear between the force limits (sim.benchmark: "no form", not "not linear")
    pitch_params = ("c_pitch",)
    roll_params = ("c_roll", "k_roll")

    def __init__(self, params, control_period_s, force_limit_n=None, bus=None):
        super().__init__(params, control_period_s, force_limit_n, bus)
        t = corner_to_modal_map(self.vehicle)
        self.distribution = np.linalg.pinv(t)
        levers = (t**2).sum(axis=1)  # sum 1, sum x^2, sum y^2
        p, vehicle = params, self.vehicle
        gains = [p.c_heave, p.c_pitch, p.c_roll][: len(levers)]
        self.modal_damping = np.array([p.c_corner * lever if g is None else g for g, lever in zip(gains, levers)])
        self.box = None
        if p.saturation != "clip" and force_limit_n is not None:
            from controllers.box_distribution import BoxDistribution

            inertias = [vehicle.mass_kg, vehicle.pitch_inertia_kg_m2, vehicle.roll_inertia_kg_m2][: len(levers)]
            weights = 1.0 / np.array(inertias) if p.saturation == "accelerations" else None
            self.box = BoxDistribution(t, force_limit_n, weights)

    def modal_forces(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        """Q: the wanted heave force (N) and pitch (and roll) moments (N m)."""
        q = -self.modal_damping * np.array(self.body_rates(observation))
        if self.full and self.params.k_roll:
            q[2] -= self.params.k_roll * float(observation["roll"])
        return q

    def __call__(self, observation):
        if self.box is not None:
            return self.box(self.modal_forces(observation))
        return self.clip(self.distribution @ self.modal_forces(observation))


@dataclasses.dataclass(frozen=True)
class RollSkyhookParams(ModalSkyhookParams):
    """The roll option as its own controller: modal skyhook with a stiffer roll loop (docs/coupled.md).

    Defaults: k_roll = 350 000 N m/rad, about the suspension's own roll stiffness
    k1 sum y_c^2 = 352 800 N m/rad (the roll angle held twice as stiffly), and
    c_roll = 184 000 N m s/rad, critical damping 2 sqrt(k I_xx) of the roll mode so
    stiffened (k = 304 138 in series with the tyres + 350 000; I_xx = 12 918.75).
    """

    c_roll: float | None = 184000.0
    k_roll: float = 350000.0


class RollSkyhook(ModalSkyhook):
    Params = RollSkyhookParams
    name = "roll_skyhook"


from controllers.full_lqr import FullLQR  # noqa: E402
from controllers.mpc_coupled import FullMPC  # noqa: E402  (OSQP only when built)
from controllers.nn_coupled import NeuralCoupled  # noqa: E402  (torch and numba only when built)
from controllers.rl_coupled import RLCoupled  # noqa: E402  (torch only when built)

# The whole-vehicle controllers, by name: beside controllers.registry's (sim.suite.episode.build_bus_controller builds them).
COUPLED: dict[str, type[WholeVehicleController]] = {
    "modal_skyhook": ModalSkyhook,
    "roll_skyhook": RollSkyhook,
    "full_lqr": FullLQR,
    "nn_coupled": NeuralCoupled,
    "full_mpc": FullMPC,
    "rl_coupled": RLCoupled,
}


def is_coupled(name: str) -> bool:
    return name in COUPLED


def vehicle_controller_names(vehicle: str) -> tuple[str, ...]:
    """Every controller that runs on ``vehicle``: the registered ones in registration order (the bus:
    those that run per station, decoupled; a lazily registered one is a built-in, per station, and is
    not imported to ask), then the whole-vehicle ones, which run on every vehicle (the quarter bus as
    one station). ``--ctrl all``, the benchmark and a sweep's ``controllers: all`` run this list."""
    import controllers
    from controllers.decoupled import runs_per_corner
    from controllers.registry import loaded_class

    if vehicle == "quarter_bus":
        return (*controllers.names(), *COUPLED)
    per_corner = [n for n in controllers.names() if loaded_class(n) is None or runs_per_corner(loaded_class(n))]
    return (*per_corner, *COUPLED)


def make_coupled(name: str, bus: BusParameters | Vehicle, control_period_s: float, params: Mapping | None = None,
                 force_limit_n: float | None = None, where: str | None = None) -> WholeVehicleController:
    """Builds whole-vehicle controller ``name`` for ``bus`` (a bus's parameters, or any ``Vehicle``:
    the quarter bus's ``models.vehicle.from_plant``) (ConfigError on a parameter not allowed)."""
    cls = COUPLED[name]
    built = cls.params_from_mapping(params, where or f"controllers.{name}")
    controller = cls(built, control_period_s, force_limit_n, bus)
    controller.reset()
    return controller


__all__ = ["COUPLED", "ModalSkyhook", "RollSkyhook", "FullLQR", "NeuralCoupled", "WholeVehicleController", "corner_to_modal_map",
           "distribution_matrix", "is_coupled", "make_coupled", "vehicle_controller_names"]
