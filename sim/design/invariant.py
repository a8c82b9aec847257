"""The invariant point (Hedrick & Butsuen 1990): any force acting between body and wheel leaves the
body acceleration's transmissibility at the tyre-only frequency f_t = sqrt(k2 / m2) / (2 pi) equal to
the passive bus's, when the tyre has no damping.

At f_t the wheel's own equation m2 Y2'' = k2 (W - Y2) - F_s (F_s the suspension's and the actuator's
force on the wheel, upward on the body) reads (k2 - m2 w_t^2) Y2 = 0 = k2 W - F_s, so F_s = k2 W
whatever the controller, and the body m1 Y1'' = F_s gives |Y1'' / W| = k2 / m1 (200 s^-2 for Table 1;
|Y1 / W| = m2 / m1 = 0.128). With tyre damping c2 the wheel equation holds c2 (W' - Y2') too and the
point moves: ``table`` prints, for every linear controller with the config's gains, the body
acceleration per metre of road at f_t with c2 = 0 and with the config's c2, against the passive bus.

    python -m sim.design.invariant
"""

from __future__ import annotations

import dataclasses
import math
import sys

from models.vehicle import from_plant
from sim.analysis import frequency as fr

CONTROLLERS = ("passive", "skyhook", "groundhook", "hybrid", "p", "pi", "pd", "pid", "lqr")


def tyre_only_hz(plant) -> float:
    return math.sqrt(plant.k2 / plant.m2) / (2.0 * math.pi)


def body_acceleration_gain(config, controller: str, c2: float | None = None, frequency_hz: float | None = None,
                           sampled: bool = False) -> float:
    """|Y1'' / W| (s^-2) of ``controller`` (the config's gains) at ``frequency_hz`` (default f_t) on the
    reference plant with tyre damping ``c2`` (None: the config's)."""
    import controllers

    plant_config = config.plant if c2 is None else dataclasses.replace(config.plant, c2=c2)
    plant = fr.reference_plant(from_plant(plant_config), config.simulation.control_period_s)
    built = controllers.make(controller, config.simulation.control_period_s, config.controllers.get(controller),
                             None, where=controller)
    form = fr.linear_form(built, sampled=sampled)
    frequency = tyre_only_hz(config.plant) if frequency_hz is None else frequency_hz
    return float(abs(fr.response(plant, form, [frequency])["body_acc"][0]))


def table(config) -> str:
    f_t = tyre_only_hz(config.plant)
    rows = [f"f_t = sqrt(k2/m2)/(2 pi) = {f_t:.4f} Hz; k2/m1 = {config.plant.k2 / config.plant.m1:g} s^-2",
            "", "| controller | c2 = 0: abs(Y1''/W), s^-2 | minus passive's | c2 = "
            f"{config.plant.c2:g}: abs(Y1''/W) | / passive's - 1 |", "|---|---|---|---|---|"]
    passive0 = body_acceleration_gain(config, "passive", 0.0)
    passive = body_acceleration_gain(config, "passive")
    for name in CONTROLLERS:
        undamped = body_acceleration_gain(config, name, 0.0)
        damped = body_acceleration_gain(config, name)
        rows.append(f"| {name} | {undamped:.9f} | {undamped - passive0:+.1e} | {damped:.3f} | "
                    f"{(damped / passive - 1) * 100:+.1f} % |")
    return "\n".join(rows)


def main() -> int:
    from sim.config import load_config

    print(table(load_config()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
