"""``python -m sim.analysis.liftoff_mechanisms``: which of MuJoCo's one-sided tyres is the most exact.

Three ways to make the tyre push but not pull inside the model, each run open
loop on the paper's 0.1 m road step (1 ms, RK4, 2 s), against the event-located
reference ``sim.analysis.nonlinear.simulate_liftoff``:

- ``deadband``: the tyre tendon's spring with a dead band, springlength
  [d0, 1e6] (d0 the static compression, so the preload is kept): the spring
  cannot pull, but the tendon's damper c2 still does while the wheel flies.
- ``contact``: a frictionless one-sided contact (condim 1) between a sphere on
  the wheel and a box on the road plate, the tendon's spring and damper removed;
  solref in MuJoCo's direct form (-stiffness, -damping) scaled so that the
  contact force is k2 d + c2 d', solimp d constant (at MuJoCo's smallest, 1e-4,
  the soft constraint is nearest a spring). The constraint force still carries
  d x m2 x (the wheel's unconstrained acceleration), an error of order d.
- ``actuator`` (the one the project uses, ``models.quarter_bus.make_tyre_one_sided``):
  an actuator on the tyre tendon whose affine bias is the tyre's spring-damper
  and whose force range [0, inf) clips it.
"""

from __future__ import annotations

import sys

import mujoco
import numpy as np

from models import quarter_bus as qb
from sim.analysis.nonlinear import simulate_liftoff
from sim.roads.base import StepRoad
from sim.suite.physics import drive_road_plates

PLANT = qb.PlantParameters(m1=2500.0, m2=320.0, k1=80000.0, k2=500000.0, c1=350.0, c2=15020.0)
ROAD = StepRoad(0.1, 0.02, 0.0)
PLATE_MASS_KG = 1e8
MECHANISMS = ("deadband", "contact", "actuator")


def build(mechanism: str, timestep_s: float = 1e-3, impedance: float = 1e-4) -> mujoco.MjModel:
    g = qb.STANDARD_GRAVITY_M_S2
    d0 = qb.static_deflections_m(PLANT, g)[1]
    spec = qb.build_spec(PLANT, timestep_s, tyre_liftoff=mechanism == "actuator")
    tyre = spec.tendon(qb.TYRE_TENDON)
    if mechanism == "deadband":
        tyre.springlength = [d0, 1e6]
    elif mechanism == "contact":
        tyre.stiffness = [0.0, 0.0, 0.0]
        tyre.damping = [0.0, 0.0, 0.0]
        spec.option.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        spec.option.tolerance = 1e-14
        spec.option.iterations = 100
        inverse_mass = 1.0 / PLANT.m2 + 1.0 / PLATE_MASS_KG
        # Measured: the contact force is -solref[0] r / (inverse mass) + d (m1 + m2) g at rest,
        # -solref[1] v / (inverse mass) in damping; the sphere sits d0 (1 - d) deep at rest.
        contact = dict(contype=2, conaffinity=2, condim=1, margin=0.0, density=0.0,
                       solref=[-PLANT.k2 * inverse_mass, -PLANT.c2 * inverse_mass],
                       solimp=[impedance, impedance, 0.001, 0.5, 2.0])
        radius = 0.1
        spec.body("wheel").add_geom(name="tyre_patch", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0, 0],
                                    pos=[0, 0, -0.5 + radius - d0 * (1 - impedance)], **contact)
        spec.body("road_plate").add_geom(name="road_contact", type=mujoco.mjtGeom.mjGEOM_BOX, size=[1.5, 0.6, 0.05],
                                         pos=[0, 0, -0.05], **contact)
    elif mechanism != "actuator":
        raise ValueError(f"mechanism {mechanism!r}: expected one of {MECHANISMS}")
    return spec.compile()


def run(model: mujoco.MjModel, duration_s: float, period_s: float = 1e-3) -> np.ndarray:
    """Open loop: Y1 - Y2 at every period start, with the road plate driven as the simulator drives it."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    dof = lambda name: int(model.jnt_dofadr[model.joint(name).id])  # noqa: E731
    road, wheel, body = dof(qb.ROAD_JOINT), dof(qb.WHEEL_JOINT), dof(qb.BODY_JOINT)
    tyre, drive = model.tendon(qb.TYRE_TENDON).id, model.actuator(qb.ROAD_DRIVE).id
    sub = round(period_s / model.opt.timestep)
    out = [0.0]
    for _ in range(round(duration_s / period_s)):
        for _ in range(sub):
            drive_road_plates(ROAD, data.time, model.opt.timestep, data.qpos, data.qvel, data.ctrl, road, wheel,
                              drive, model.tendon_lengthspring[tyre, 0], model.tendon_stiffness[tyre],
                              model.tendon_damping[tyre], PLATE_MASS_KG)
            mujoco.mj_step(model, data)
        out.append(data.qpos[body] - data.qpos[wheel])
    return np.array(out[:-1])


def errors(duration_s: float = 2.0) -> dict[str, float]:
    """{mechanism: max |error of Y1 - Y2| / peak |Y1 - Y2|} against the reference."""
    steps = round(duration_s / 1e-3)
    expected = simulate_liftoff(PLANT, ROAD, 1e-3, steps)
    deflection = expected["Y1"] - expected["Y2"]
    peak = float(np.max(np.abs(deflection)))
    return {m: float(np.max(np.abs(run(build(m), duration_s) - deflection)) / peak) for m in MECHANISMS}


def main() -> int:
    print("One-sided tyre, 0.1 m road step, open loop, 1 ms RK4, 2 s: max error of Y1 - Y2 / peak against the "
          "event-located reference")
    for mechanism, error in errors().items():
        print(f"{mechanism:9s} {error:.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
