"""What tests/test_reference.py and tests/test_bus_reference.py both build: Table 1 and a moved bus."""

from dataclasses import replace

import numpy as np

from models import bus
from models import quarter_bus as qb

TABLE_1 = qb.PlantParameters(m1=2500.0, m2=320.0, k1=80000.0, k2=500000.0, c1=350.0, c2=15020.0)


def moved(vehicle: str) -> bus.BusParameters:
    """A loaded rear, a one-sided load (full bus) and a different station on every corner."""
    params = bus.default_parameters(vehicle, TABLE_1)
    corners = {c: bus.CornerParameters(m2=300.0 + 20 * i, k1=70000.0 + 9000 * i, c1=300.0 + 40 * i,
                                       k2=450000.0 + 30000 * i, c2=14000.0 + 500 * i)
               for i, c in enumerate(bus.CORNERS[vehicle])}
    return replace(params, mass_kg=params.mass_kg * 1.3, cg_x_m=-0.8,
                   cg_y_m=0.25 if vehicle == "full_bus" else 0.0, corners=corners)


def relative(actual, expected) -> float:
    return float(np.max(np.abs(actual - expected)) / np.max(np.abs(expected)))
