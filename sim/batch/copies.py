"""Many copies of a vehicle in one MjModel, each with its own parameters: the batched models of sim.batch.

Each copy is the vehicle's own spec (``models.quarter_bus.build_spec``,
``models.bus.build_spec``) without what is drawn and never simulated, attached to
one ``mujoco.MjSpec`` under the prefix ``bus<i>/`` (``attach_copies``). The copies
do not interact: each body rides its own joints under the world, tendons and
actuators reference one copy only, and contacts are disabled. The attached copies
keep their element order, so copy i's qpos, qvel, qacc, ctrl and sensordata are the
i-th equal block of the batched model's (``check_blocks``).

The quarter bus's copies also leave out the visual geoms and drawing sites (no mass,
no contact: they change nothing but cost time in the kinematics) and disable the
constraint stage (the model has no constraints); its model of each size is compiled
once per process and each batch writes its plants into it (``batched_model``).
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco

from models import bus as mb
from models import quarter_bus as qb
from sim.config import Config
from sim.suite.vehicles import bus_parameters

COPY_PREFIX = "bus{}/"
_SENSOR_SITES = ("body_imu", "wheel_imu")  # the sites the sensors read; the rest only draw
# Drawn, never simulated: the skybox texture alone, built per copy, was nine tenths of compiling 256.
_SCENE_ONLY = ("cameras", "lights", "keys", "textures", "materials")




def attach_copies(modelname: str, children: Sequence[mujoco.MjSpec], disable: int = 0) -> mujoco.MjSpec:
    """A spec of ``children`` (at least one; one spec may come several times: each attach copies it),
    copy i under ``COPY_PREFIX``, with the first child's options and ``disable`` added to its flags."""
    parent = mujoco.MjSpec()
    parent.modelname = modelname
    parent.copy_during_attach = True  # each attach copies, so the copies own their elements
    first = children[0]
    parent.option.timestep = first.option.timestep
    parent.option.integrator = first.option.integrator
    parent.option.gravity = first.option.gravity
    parent.option.disableflags = first.option.disableflags | disable
    for i, child in enumerate(children):
        parent.attach(child, prefix=COPY_PREFIX.format(i), frame=parent.worldbody.add_frame())
    return parent


def copy_spec(plant, timestep_s: float, integrator: str = "RK4",
              gravity_m_s2: float = qb.STANDARD_GRAVITY_M_S2) -> mujoco.MjSpec:
    """One bus for the batch: ``build_spec`` without the world, the drawing geoms and sites."""
    spec = qb.build_spec(plant, timestep_s, integrator, gravity_m_s2)
    for kind in _SCENE_ONLY:
        for element in list(getattr(spec, kind)):
            spec.delete(element)
    for geom in list(spec.geoms):
        spec.delete(geom)
    for site in list(spec.sites):
        if site.name not in _SENSOR_SITES:
            spec.delete(site)
    return spec


def build_batched_spec(plants: Sequence, timestep_s: float, integrator: str = "RK4",
                       gravity_m_s2: float = qb.STANDARD_GRAVITY_M_S2) -> mujoco.MjSpec:
    """Returns a spec holding one copy of the bus per plant, each with its own parameters.

    Args:
        plants: one ``PlantParameters`` per copy (at least one).
        timestep_s, integrator, gravity_m_s2: as ``models.quarter_bus.build_spec``.
    """
    if not plants:
        raise ValueError("plants is empty: a batch needs at least one bus")
    children = {}  # one spec per distinct plant: each attach copies it
    for plant in plants:
        if plant not in children:
            children[plant] = copy_spec(plant, timestep_s, integrator, gravity_m_s2)
    return attach_copies(f"quarter_bus_x{len(plants)}", [children[plant] for plant in plants],
                         mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)


_COMPILED: dict[tuple, mujoco.MjModel] = {}
# Sizes kept at a time: a sweep's chunks of one group differ in length by one at most (sim.batch.sweep.chunks),
# so two sizes never compile again chunk after chunk; a model of 512 copies holds tens of MB.
_KEPT_SIZES = 2


def _key(copies: int, timestep_s: float, integrator: str, gravity_m_s2: float) -> tuple:
    return (int(copies), float(timestep_s), integrator, float(gravity_m_s2))


def batched_model(plants: Sequence, timestep_s: float, integrator: str = "RK4",
                  gravity_m_s2: float = qb.STANDARD_GRAVITY_M_S2) -> mujoco.MjModel:
    """A compiled model of ``len(plants)`` copies with the given plants.

    Building and compiling N copies costs a quarter of stepping them through a
    5-s episode (0.5 s for 256, nearly all of it ``MjSpec.attach``), so the model
    of each size is compiled once per process from ``build_batched_spec`` (or
    handed over by ``keep_model``) and each batch only writes its plants into the
    compiled copies (``set_plants``). A test checks that the result steps bit for
    bit like a model compiled with those plants.
    """
    key = _key(len(plants), timestep_s, integrator, gravity_m_s2)
    model = _COMPILED.pop(key, None)
    if model is None:  # copies of one plant: one copy_spec, and set_plants writes the others below
        model = build_batched_spec([plants[0]] * len(plants), timestep_s, integrator, gravity_m_s2).compile()
    keep_model(model, len(plants), timestep_s, integrator, gravity_m_s2)
    set_plants(model, plants, gravity_m_s2)
    return model


def keep_model(model: mujoco.MjModel, copies: int, timestep_s: float, integrator: str = "RK4",
               gravity_m_s2: float = qb.STANDARD_GRAVITY_M_S2) -> None:
    """Keeps ``model`` (``batched_model``'s of ``copies`` copies and these options, or a copy of one:
    unpickled in another process) as the compiled model of its size, the latest of the ``_KEPT_SIZES``
    kept: a process handed one compiles none of that size (``sim.batch.execute.run_local``'s workers)."""
    key = _key(copies, timestep_s, integrator, gravity_m_s2)
    _COMPILED.pop(key, None)
    _COMPILED[key] = model
    while len(_COMPILED) > _KEPT_SIZES:
        del _COMPILED[next(iter(_COMPILED))]


def set_plants(model: mujoco.MjModel, plants: Sequence, gravity_m_s2: float) -> None:
    """Writes each copy's m1, m2, k1, k2, c1, c2 (and the spring preloads) into ``model``,
    as ``build_spec`` sets them, then recomputes the constants that depend on them."""
    for i, plant in enumerate(plants):
        qb.write_plant(model, COPY_PREFIX.format(i), plant, gravity_m_s2)
    data = mujoco.MjData(model)
    mujoco.mj_setConst(model, data)  # body_subtreemass and the other derived constants


_BUS_SCENE_ONLY = ("cameras", "lights", "keys")


def _bus_copy_spec(config: Config, vehicle: str) -> mujoco.MjSpec:
    """The bus spec ``compile_bus`` compiles, without its scene-only elements."""
    simulation = config.simulation
    spec = mb.build_spec(bus_parameters(config, vehicle), simulation.timestep_s, simulation.integrator)
    for kind in _BUS_SCENE_ONLY:
        for element in list(getattr(spec, kind)):
            spec.delete(element)
    return spec


def build_batched_model(configs: Sequence[Config], vehicle: str) -> mujoco.MjModel:
    """One model of ``len(configs)`` buses, copy i the bus of ``configs[i]`` (at least one)."""
    if not configs:
        raise ValueError("configs is empty: a batch needs at least one bus")
    return attach_copies(f"{vehicle}_x{len(configs)}", [_bus_copy_spec(config, vehicle) for config in configs]).compile()


def check_blocks(model: mujoco.MjModel, single: mujoco.MjModel, i: int) -> None:
    """Copy i's joints, actuators and sensors sit at i x (the single model's sizes) + their own address."""
    prefix = COPY_PREFIX.format(i)
    for j in range(single.njnt):
        name = single.joint(j).name
        if model.jnt_qposadr[model.joint(prefix + name).id] != i * single.nq + single.jnt_qposadr[j]:
            raise ValueError(f"copy {i}: joint {name} is not in its block")
    for a in range(single.nu):
        if model.actuator(prefix + single.actuator(a).name).id != i * single.nu + a:
            raise ValueError(f"copy {i}: actuator {single.actuator(a).name} is not in its block")
    for s in range(single.nsensor):
        name = single.sensor(s).name
        if model.sensor_adr[model.sensor(prefix + name).id] != i * single.nsensordata + single.sensor_adr[s]:
            raise ValueError(f"copy {i}: sensor {name} is not in its block")


def batched_vehicle_model(configs: Sequence[Config], vehicle: str | None = None) -> mujoco.MjModel:
    """The batched model of ``vehicle`` (default: the first config's ``run.vehicle``), copy i the vehicle
    of ``configs[i]`` (its plant, or its bus): for N copies what ``sim.suite.vehicles.compile_vehicle``
    is for one. The copies share the first config's simulation section. The quarter bus's model is
    the one ``batched_model`` keeps per size: the next call of that size writes its own plants into it.
    """
    if not configs:
        raise ValueError("configs is empty: a batch needs at least one vehicle")
    vehicle = vehicle or configs[0].run.vehicle
    if vehicle != "quarter_bus":
        return build_batched_model(configs, vehicle)
    simulation = configs[0].simulation
    return batched_model([config.plant for config in configs], simulation.timestep_s, simulation.integrator)
