"""The ``plant`` section: Table 1 of the paper, the quarter bus and every bus corner's default."""

from dataclasses import dataclass

from models.quarter_bus import PlantParameters
from sim.config.schema import checked, positive


@dataclass(frozen=True)
class PlantConfig(PlantParameters):
    """Table 1 parameters; each must be > 0."""

    m1: float = checked(positive)
    m2: float = checked(positive)
    k1: float = checked(positive)
    k2: float = checked(positive)
    c1: float = checked(positive)
    c2: float = checked(positive)
