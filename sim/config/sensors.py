"""The ``sensors`` section: the noise on each observation."""

from dataclasses import dataclass

from sim.config.schema import checked, non_negative


@dataclass(frozen=True)
class SensorsConfig:
    """Standard deviation of the Gaussian noise on each observation, SI units; 0 is a perfect sensor."""

    suspension_deflection_std_m: float = checked(non_negative)
    suspension_velocity_std_m_s: float = checked(non_negative)
    body_acceleration_std_m_s2: float = checked(non_negative)
    body_velocity_std_m_s: float = checked(non_negative)
    wheel_acceleration_std_m_s2: float = checked(non_negative)
    wheel_velocity_std_m_s: float = checked(non_negative)
