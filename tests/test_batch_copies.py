"""The batched models of every vehicle (sim.batch.copies): copy i moves as the vehicle of its own
config compiled alone, so the copies neither share parameters nor interact."""

import dataclasses

import mujoco
import numpy as np
import pytest

from sim.batch.copies import COPY_PREFIX, batched_vehicle_model
from sim.config import load_config
from sim.suite.vehicles import compile_vehicle

_STEPS = 300  # 0.3 s with no road drive
_KICK_M_S = 0.3  # every joint starts at this velocity, so that the springs and dampers act


def _perturbed(base, vehicle):
    if vehicle == "quarter_bus":
        plant = base.plant
        return base.replace(plant=dataclasses.replace(plant, m1=plant.m1 * 1.3, k1=plant.k1 * 0.8, c2=plant.c2 * 2))
    bus = base.bus
    fl = dataclasses.replace(bus.corners.fl, k1=base.plant.k1 * 1.4, m2=base.plant.m2 * 0.7)  # None: the plant's
    return base.replace(bus=dataclasses.replace(bus, mass_kg=bus.mass_kg * 1.2, cg_x_m=-0.4,
                                                corners=dataclasses.replace(bus.corners, fl=fl)))


def _alone(config):
    model = compile_vehicle(config)
    data = mujoco.MjData(model)
    data.qvel[:] = _KICK_M_S
    for _ in range(_STEPS):
        mujoco.mj_step(model, data)
    return model, data


@pytest.mark.parametrize("vehicle", ["quarter_bus", "half_bus", "full_bus"])
def test_each_copy_of_a_batched_model_moves_as_its_own_vehicle_alone(vehicle):
    base = load_config(None, [f"run.vehicle={vehicle}"])
    configs = [base, _perturbed(base, vehicle), base]
    model = batched_vehicle_model(configs)
    data = mujoco.MjData(model)
    data.qvel[:] = _KICK_M_S
    for _ in range(_STEPS):
        mujoco.mj_step(model, data)
    moved = 0.0
    for i, config in enumerate(configs):
        single, alone = _alone(config)
        for j in range(single.njnt):
            name = single.joint(j).name
            expected = alone.qpos[single.jnt_qposadr[j]]
            got = data.qpos[model.jnt_qposadr[model.joint(COPY_PREFIX.format(i) + name).id]]
            assert got == pytest.approx(expected, rel=1e-9, abs=1e-12), (i, name)
            moved = max(moved, abs(expected - single.qpos0[single.jnt_qposadr[j]]))
    assert moved > 1e-4  # the test means something: the copies moved away from where they started
    first, second = (data.qpos[model.jnt_qposadr[model.joint(COPY_PREFIX.format(i) + single.joint(0).name).id]]
                     for i in (0, 1))
    assert first != second  # the perturbed copy has its own parameters


def test_an_empty_batch_is_refused():
    with pytest.raises(ValueError, match="at least one vehicle"):
        batched_vehicle_model([])
