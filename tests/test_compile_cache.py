"""compile_vehicle compiles each model once per process and hands out copies: each caller's own, every number the same."""

import mujoco
import numpy as np

from models import builder
from sim.config import load_config
from sim.suite.vehicles import compile_vehicle, vehicle_of


def test_copies_are_the_compiled_model_and_each_callers_own():
    config = load_config(None, ["run.vehicle=half_bus"])
    first, second = compile_vehicle(config), compile_vehicle(config)
    fresh = builder.compile_model(vehicle_of(config, "half_bus"), config.simulation.timestep_s,
                                  config.simulation.integrator, tyre_liftoff=config.nonlinear.tyre_liftoff)
    assert first is not second
    for name in ("body_mass", "tendon_stiffness", "tendon_damping", "actuator_gear", "key_qpos", "opt"):
        a, b, c = (np.asarray(getattr(m, name) if name != "opt" else [m.opt.timestep]) for m in (first, second, fresh))
        np.testing.assert_array_equal(a, c)
        np.testing.assert_array_equal(b, c)
    first.body_mass[:] = 1.0  # a caller rewriting its model (domain randomisation) keeps it to itself
    np.testing.assert_array_equal(compile_vehicle(config).body_mass, fresh.body_mass)
    data, fresh_data = mujoco.MjData(second), mujoco.MjData(fresh)
    for _ in range(200):
        mujoco.mj_step(second, data)
        mujoco.mj_step(fresh, fresh_data)
    np.testing.assert_array_equal(data.qpos, fresh_data.qpos)


def test_another_plant_is_another_model():
    base = compile_vehicle(load_config(None, []), "quarter_bus")
    heavier = compile_vehicle(load_config(None, ["plant.m1=2600.0"]), "quarter_bus")
    assert heavier.body_mass.sum() - base.body_mass.sum() == 100.0
