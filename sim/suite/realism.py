"""A realistic actuator and noisy sensors, between the controller and the bus.

The task (``sim.suite.tasks.VehicleTask``) calls ``Realism.actuate`` on each
command and ``Realism.observe`` on each observation when the config asks for
any of it (``configs/realistic.yaml``); with an ideal actuator and perfect
sensors (``configs/default.yaml``, ``configs/paper.yaml``) there is no
``Realism`` at all and the task runs exactly its old arithmetic.

Actuator, once per control period T (the force is held over the period, as before):

1. first-order lag with bandwidth f: F_k = F_(k-1) + (1 - exp(-2 pi f T)) (u_k - F_(k-1)),
   the exact step response of F' = 2 pi f (u - F) sampled every T;
2. rate limit R: |F_k - F_(k-1)| <= R T;
3. force limit: |F_k| <= force_limit_n.

F_k is the force the bus feels and the trace records; the controller's
command u_k is not recorded. Sensors: each observation gets Gaussian noise
of its configured standard deviation, drawn from the task's random state in
the order of ``sim.suite.tasks.OBSERVATIONS``, so the same seed gives the same noise.
The velocity "sensors" (integrated accelerometers on a real bus) get white
noise too; their drift is not modelled.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

# Observation name -> the sensors config key of its noise std.
NOISE_KEYS = {
    "suspension_deflection": "suspension_deflection_std_m",
    "suspension_velocity": "suspension_velocity_std_m_s",
    "body_acceleration": "body_acceleration_std_m_s2",
    "body_velocity": "body_velocity_std_m_s",
    "wheel_acceleration": "wheel_acceleration_std_m_s2",
    "wheel_velocity": "wheel_velocity_std_m_s",
}


class Realism:
    """The actuator dynamics and sensor noise of the module text.

    Args:
        control_period_s: T, s.
        force_limit_n: bound on |F|, N, or None.
        bandwidth_hz: the lag's bandwidth f, Hz, or None for no lag.
        rate_limit_n_s: bound on |F'|, N/s, or None.
        noise_std: observation name -> noise std in SI units (missing: 0).
    """

    def __init__(self, control_period_s: float, force_limit_n: float | None = None,
                 bandwidth_hz: float | None = None, rate_limit_n_s: float | None = None,
                 noise_std: Mapping[str, float] | None = None):
        unknown = set(noise_std or {}) - set(NOISE_KEYS)
        if unknown:
            raise ValueError(f"noise_std has unknown observations {sorted(unknown)}; allowed: {', '.join(NOISE_KEYS)}")
        self.control_period_s = control_period_s
        self.force_limit_n = force_limit_n
        self.lag_gain = None if bandwidth_hz is None else 1.0 - math.exp(-2.0 * math.pi * bandwidth_hz * control_period_s)
        self.max_step_n = None if rate_limit_n_s is None else rate_limit_n_s * control_period_s
        self.noise = [(name, float(std)) for name, std in (noise_std or {}).items() if std > 0]
        self.noise.sort(key=lambda item: list(NOISE_KEYS).index(item[0]))
        self.force_n = 0.0

    @classmethod
    def from_config(cls, config) -> "Realism | None":
        """The config's realism, or None when the actuator is ideal and every sensor perfect."""
        actuator, sensors = config.actuator, config.sensors
        noise = {name: getattr(sensors, key) for name, key in NOISE_KEYS.items()}
        if actuator.bandwidth_hz is None and actuator.rate_limit_n_s is None and not any(noise.values()):
            return None
        return cls(config.simulation.control_period_s, actuator.force_limit_n, actuator.bandwidth_hz,
                   actuator.rate_limit_n_s, noise)

    def reset(self) -> None:
        """The actuator starts the episode at rest, F = 0."""
        self.force_n = 0.0

    def actuate(self, command_n: float) -> float:
        """Returns the force applied over the next period for command ``command_n``, N."""
        previous = self.force_n
        force = command_n
        if self.lag_gain is not None:
            force = previous + self.lag_gain * (command_n - previous)
        if self.max_step_n is not None:
            force = min(max(force, previous - self.max_step_n), previous + self.max_step_n)
        if self.force_limit_n is not None:
            force = min(max(force, -self.force_limit_n), self.force_limit_n)
        self.force_n = force
        return force

    def observe(self, observation, random: np.random.RandomState):
        """Adds each sensor's noise to ``observation`` (an ordered dict of arrays) in place; returns it."""
        for name, std in self.noise:
            observation[name] = np.array(observation[name] + std * random.standard_normal(), dtype=np.float64)
        return observation
