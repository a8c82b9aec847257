"""The ``rl`` section: the Gymnasium environments' period, history and reward (``sim.envs``)."""

from dataclasses import dataclass

from sim.config.schema import checked, in_range, non_negative, positive


@dataclass(frozen=True)
class RewardConfig:
    """Weights and references of the Gymnasium environments' reward (``sim.envs``, docs/rl.md):
    r = -(comfort (Y1''/acc_ref)^2 + travel ((Y1-Y2)/travel_ref)^2 + tyre ((Y2-W)/tyre_ref)^2
    + force (F/force_ref)^2) per step; a diverged episode ends with -divergence_penalty."""

    comfort: float = checked(non_negative)
    travel: float = checked(non_negative)
    tyre: float = checked(non_negative)
    force: float = checked(non_negative)
    acc_ref_m_s2: float = checked(positive)
    travel_ref_m: float = checked(positive)
    tyre_ref_m: float = checked(positive)
    force_ref_n: float = checked(positive)
    divergence_penalty: float = checked(non_negative)


@dataclass(frozen=True)
class RlConfig:
    """The Gymnasium environments (``sim.envs``): the policy's period, its frames of history, the reward."""

    control_period_s: float = checked(positive)
    history: int = checked(in_range(1, 100))
    reward: RewardConfig
