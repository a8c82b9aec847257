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
TYRE_FORCE = "tyre_force"  # the one-sided tyre (tyre_liftoff): an actuator on the tyre tendon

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
    tyre_liftoff: bool = False,
) -> mujoco.MjSpec:
    """Returns the scene's spec with ``plant`` and the simulation options applied.

    ``tyre_liftoff``: the tyre pushes but cannot pull (``make_tyre_one_sided``);
    False leaves the paper's linear tyre, the model unchanged.
    """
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
    if tyre_liftoff:
        make_tyre_one_sided(spec, "", plant.k2, plant.c2, tyre_preload)
    return spec


def make_tyre_one_sided(spec: mujoco.MjSpec, prefix: str, k2: float, c2: float, preload_m: float) -> None:
    """Makes the tyre tendon ``prefix + "tyre"`` push but never pull, inside the model.

    The tendon's own linear spring and damper are removed and an actuator on the
    tendon carries the whole tyre force instead: its affine bias is the tyre's
    spring-damper, k2 (d0 - L) - c2 L' with L = Y2 - W and d0 the static
    compression (the preload), and its force range [0, inf) clips it, so the
    force is max(0, k2 (d0 - L) - c2 L'). MuJoCo evaluates it at every RK4
    stage: the wheel leaves the road inside the step at which the force would
    turn negative, flies with no tyre force, and lands when it would push again.
    Its control is unused (gain 0). Measured against a tendon spring with a dead
    band and a one-sided contact: docs/nonlinear.md.
    """
    tendon = spec.tendon(prefix + TYRE_TENDON)
    tendon.stiffness = [0.0, 0.0, 0.0]
    tendon.damping = [0.0, 0.0, 0.0]
    actuator = spec.add_actuator(name=prefix + TYRE_FORCE, target=tendon.name,
                                 trntype=mujoco.mjtTrn.mjTRN_TENDON)
    actuator.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    actuator.gainprm = [0.0] * len(actuator.gainprm)
    actuator.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    actuator.biasprm = [k2 * preload_m, -k2, -c2] + [0.0] * (len(actuator.biasprm) - 3)
    actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    actuator.forcerange = [0.0, 1.0e300]


def compile_model(
    plant: PlantParameters,
    timestep_s: float,
    integrator: str = "RK4",
    gravity_m_s2: float = STANDARD_GRAVITY_M_S2,
    tyre_liftoff: bool = False,
) -> mujoco.MjModel:
    """Compiles the scene with ``plant`` and the simulation options applied."""
    return build_spec(plant, timestep_s, integrator, gravity_m_s2, tyre_liftoff).compile()
