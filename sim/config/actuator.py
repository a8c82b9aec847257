"""The ``actuator`` section: the force's bound, lag and rate limit (null: ideal)."""

from dataclasses import dataclass

from sim.config.schema import checked, positive


@dataclass(frozen=True)
class ActuatorConfig:
    """Bound on |F| in N; null means unlimited, as in the paper's runs.

    ``bandwidth_hz`` (first-order lag) and ``rate_limit_n_s`` (bound on |F'|)
    make the actuator realistic; null means ideal (``sim.suite.realism``).
    """

    force_limit_n: float | None = checked(positive)
    bandwidth_hz: float | None = checked(positive)
    rate_limit_n_s: float | None = checked(positive)
