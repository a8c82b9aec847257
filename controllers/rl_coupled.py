"""The ``rl_coupled`` controller: one policy for the whole vehicle, of ``python -m sim.train --vehicle V --ctrl rl``.

PPO on a bus's ``<vehicle>/Random-v0`` (sim.envs.training) trains one policy that sees every
station's sensors and the body's degrees of freedom (the environment's observation,
``sim.envs.setup.Setup.observation_names``) and gives one force per station. This controller
runs it in ``sim.run``'s loop as the environment does (``controllers.rl.PolicyRunner``): every
policy period it takes the frame, the suite observation's entries in
``sim.suite.tasks.observation_names`` order, each station sensor over the stations in station
order (what the environment's ``SuiteStepper`` concatenates), and holds the forces in between.

On the quarter bus (one station under a body in heave only) the environment's observation is the
station's sensors and its policy is ``rl``'s (``controllers/weights/rl_default.pt``): there
``rl_coupled`` is ``rl``, force for force (tests/test_rl_coupled.py). Its ``weights`` are given
per vehicle in configs/default.yaml (``sim.config.vehicle_weights``), each the policy trained on
that vehicle; a policy of another vehicle or other stations is refused in one line.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from controllers.coupled_base import WholeVehicleController
from controllers.rl import POLICY_FORMAT, PolicyRunner, load_policy
from sim.errors import UserError


@dataclasses.dataclass(frozen=True)
class RLCoupledParams:
    """Attributes: weights: the policy file of the vehicle (``python -m sim.train --vehicle V --ctrl rl --out FILE``)."""

    weights: str = "controllers/weights/rl_default.pt"


def policy_format(vehicle: str) -> str:
    """The format a policy of ``vehicle`` is saved in (sim.envs.training.save_policy)."""
    return POLICY_FORMAT if vehicle == "quarter_bus" else f"{vehicle} rl policy v1"


class RLCoupled(WholeVehicleController):
    """Every station's force from one trained policy of the whole vehicle (module text).

    Raises:
        UserError: the file is not a policy of this vehicle and its stations, or its period is not a
            whole number of control periods.
    """

    Params = RLCoupledParams
    name = "rl_coupled"

    def __init__(self, params, control_period_s, force_limit_n=None, bus=None):
        super().__init__(params, control_period_s, force_limit_n, bus)
        from sim.suite.tasks import observation_names

        vehicle = self.vehicle.name
        self.keys = observation_names(vehicle)
        names = tuple(name for key in self.keys for name in
                      (self.vehicle.columns(key) if key in _station_sensors() else (key,)))
        key = f"controllers.{self.name}.weights"
        network, data = load_policy(params.weights, names, policy_format(vehicle), len(self.corners), key)
        if vehicle != "quarter_bus" and list(data.get("stations", ())) != list(self.corners):
            raise UserError(f"{params.weights}: a policy of stations {data.get('stations')}; the {vehicle} has "
                            f"{list(self.corners)}")
        self.policy = PolicyRunner(network, data, control_period_s, params.weights)
        self.hold = self.policy.hold
        self.reset()

    def reset(self) -> None:
        self._calls = 0
        self.policy.reset()
        self._forces = np.zeros(len(self.corners))

    def __call__(self, observation) -> np.ndarray:
        if self._calls % self.hold == 0:
            frame = np.concatenate([np.ravel(observation[key]) for key in self.keys]).astype(np.float64)
            self._forces = self.policy.forces(frame)[0]
        self._calls += 1
        return self.clip(self._forces)


def _station_sensors() -> tuple[str, ...]:
    from sim.suite.tasks import OBSERVATIONS

    return tuple(OBSERVATIONS)
