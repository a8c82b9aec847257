"""Compiles the quarter-bus scene with the plant and simulation parameters of a config.

Parameters reach the model through ``mujoco.MjSpec``, never by editing XML text.
"""

from __future__ import annotations

import pathlib
from dataclasses import dataclass

import mujoco

SCENE_PATH = pathlib.Path(__file__).with_name("scene.xml")
STANDARD_GRAVITY_M_S2 = 9.81

# Element names used across the project (they repeat the MJCF names).
BODY_JOINT = "body_heave"
WHEEL_JOINT = "wheel_heave"
ROAD_JOINT = "road_heave"
SUSPENSION_TENDON = "suspension"
TYRE_TENDON = "tyre"
ACTIVE_FORCE = "active_force"
ROAD_DRIVE = "road_drive"

_INTEGRATORS = {
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}
INTEGRATOR_NAMES = tuple(_INTEGRATORS)


@dataclass(frozen=True)
class PlantParameters:
    """The six parameters of Table 1, in SI units.

    Attributes:
        m1: bus body mass, kg.
        m2: suspension (wheel) mass, kg.
        k1: suspension spring constant, N/m.
        k2: wheel and tyre spring constant, N/m.
        c1: suspension damping constant, N s/m.
        c2: wheel and tyre damping constant, N s/m.
    """

    m1: float
    m2: float
    k1: float
    k2: float
    c1: float
    c2: float


def static_deflections_m(plant: PlantParameters, gravity_m_s2: float) -> tuple[float, float]:
    """Returns how far the suspension and tyre springs are compressed at rest, m."""
    suspension = plant.m1 * gravity_m_s2 / plant.k1
    tyre = (plant.m1 + plant.m2) * gravity_m_s2 / plant.k2
    return suspension, tyre


def build_spec(
    plant: PlantParameters,
    timestep_s: float,
    integrator: str = "RK4",
    gravity_m_s2: float = STANDARD_GRAVITY_M_S2,
) -> mujoco.MjSpec:
    """Returns the scene's spec with ``plant`` and the simulation options applied."""
    spec = mujoco.MjSpec.from_file(str(SCENE_PATH))
    spec.option.timestep = timestep_s
    spec.option.integrator = _INTEGRATORS[integrator]
    spec.option.gravity = [0.0, 0.0, -gravity_m_s2]
    spec.body("bus_body").mass = plant.m1
    spec.body("wheel").mass = plant.m2

    suspension_preload, tyre_preload = static_deflections_m(plant, gravity_m_s2)
    for name, stiffness, damping, preload in (
        (SUSPENSION_TENDON, plant.k1, plant.c1, suspension_preload),
        (TYRE_TENDON, plant.k2, plant.c2, tyre_preload),
    ):
        tendon = spec.tendon(name)
        tendon.stiffness = [stiffness, 0.0, 0.0]
        tendon.damping = [damping, 0.0, 0.0]
        # Length is zero at rest, so a spring preloaded by its static load holds
        # the weight above it and the deviation dynamics are those of Appendix A.
        tendon.springlength = [preload, preload]
    return spec


def compile_model(
    plant: PlantParameters,
    timestep_s: float,
    integrator: str = "RK4",
    gravity_m_s2: float = STANDARD_GRAVITY_M_S2,
) -> mujoco.MjModel:
    """Compiles the scene with ``plant`` and the simulation options applied."""
    return build_spec(plant, timestep_s, integrator, gravity_m_s2).compile()
