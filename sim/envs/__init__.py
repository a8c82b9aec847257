"""Gymnasium environments of every vehicle; importing this module registers them.

The quarter bus's ids are ``quarter_bus/<Task>-v0`` (below); the half and full bus's
``half_bus/<Task>-v0`` and ``full_bus/<Task>-v0``, one per road of the vehicle and Random
(``VEHICLE_ENV_IDS``): the same ``sim.envs.quarter.VehicleEnv`` with one force per station. Every
id's vector entry point is ``sim.envs.vector.BatchedVehicleEnv``, N copies of the vehicle in one
MjModel (docs/rl.md, "The vector environment").

    import gymnasium as gym
    import sim.envs  # noqa: F401  (or gym.make("sim.envs:quarter_bus/Step-v0"))

    env = gym.make("quarter_bus/Step-v0")                      # sim.envs.quarter.VehicleEnv
    envs = gym.make_vec("quarter_bus/Iso-v0", num_envs=256,    # sim.envs.vector.BatchedVehicleEnv:
                        vectorization_mode="vector_entry_point")  # 256 buses in one MjModel

One id per road task of ``sim.suite.tasks`` (Step, Bump, Iso, Sine, Chirp, Bumps, Csv)
and ``quarter_bus/Random-v0``, the training roads (steps, bumps and ISO B-D roads
drawn per episode: ``sim.envs.setup.random_road``).

* Observation: Box float32 of shape (6 x history,): the task's sensors in
  ``sim.suite.tasks.OBSERVATIONS`` order, SI units -- suspension deflection Y1 - Y2 (m),
  its rate (m/s), body acceleration Y1'' (m/s^2), body velocity Y1' (m/s), wheel
  acceleration Y2'' (m/s^2), wheel velocity Y2' (m/s); ``history`` frames, oldest first.
* Action: Box [-1, 1] of shape (1,): the force as a fraction of ``actuator.force_limit_n``
  (clipped to the box), held over the policy's period ``rl.control_period_s`` (10 ms).
* Reward per step: ``-(comfort (Y1''/a)^2 + travel ((Y1-Y2)/s)^2 + tyre ((Y2-W)/t)^2 +
  force (F/Fr)^2)`` at the step's end, weights and references from ``rl.reward`` (or the
  ``reward_weights`` option); each weighted term is in ``info`` (``reward_comfort`` ...).
* Termination: divergence (a MuJoCo warning, or a state beyond 1e6), with reward
  ``-rl.reward.divergence_penalty``; truncation at ``episode_s`` (default ``simulation.duration_s``).

Options (keyword arguments of ``gym.make`` / ``gym.make_vec``): ``sim.envs.setup.Setup``.
docs/rl.md has the whole description.

Without the ``rl`` extra (Gymnasium), ``import sim.envs`` still works and registers nothing, so
that ``python -m sim.envs.evaluate`` (which needs no Gymnasium) runs; ``make``, ``register_all``
and importing ``sim.envs.quarter`` / ``sim.envs.vector`` then raise
``sim.errors.MissingExtraError`` (an ImportError and a UserError) naming the extra.
"""

from __future__ import annotations

from sim.envs.setup import VEHICLE_TASKS
from sim.errors import MissingExtraError
from sim.extras import require

NAMESPACE = "quarter_bus"  # the quarter bus's ids; every vehicle's namespace is its name
ENV_IDS = {task: f"{NAMESPACE}/{task.capitalize()}-v0" for task in VEHICLE_TASKS[NAMESPACE]}
# Every vehicle's ids: {vehicle: {task: id}}; the quarter bus's are ENV_IDS.
VEHICLE_ENV_IDS = {vehicle: {task: f"{vehicle}/{task.capitalize()}-v0" for task in tasks}
                   for vehicle, tasks in VEHICLE_TASKS.items()}
ALL_ENV_IDS = tuple(env_id for ids in VEHICLE_ENV_IDS.values() for env_id in ids.values())
# Every vehicle's vector env: N copies in one MjModel (sim.envs.vector).
_VECTOR_ENTRY_POINT = "sim.envs.vector:BatchedVehicleEnv"


def register_all() -> None:
    """Registers every id of ``VEHICLE_ENV_IDS`` (idempotent); ``MissingExtraError`` without Gymnasium."""
    gym = require("rl", "gymnasium", "sim.envs")
    for vehicle, ids in VEHICLE_ENV_IDS.items():
        for task, env_id in ids.items():
            if env_id in gym.registry:
                continue
            kwargs = {"task": task} if vehicle == "quarter_bus" else {"task": task, "vehicle": vehicle}
            gym.register(id=env_id, entry_point="sim.envs.quarter:VehicleEnv", vector_entry_point=_VECTOR_ENTRY_POINT,
                         kwargs=kwargs, disable_env_checker=False)


def make(env_id: str, **options):
    """``gym.make`` with an unknown id as one clear error (``sim.errors.UserError``) listing the ids."""
    from sim.errors import UserError

    gym = require("rl", "gymnasium", "sim.envs")
    if env_id not in ALL_ENV_IDS:
        raise UserError(f"unknown environment id {env_id!r}; choose one of: {', '.join(ALL_ENV_IDS)}")
    return gym.make(env_id, **options)


try:
    register_all()
except MissingExtraError:  # registered once Gymnasium is there: sim.envs.evaluate needs none
    pass

__all__ = ["ALL_ENV_IDS", "ENV_IDS", "NAMESPACE", "VEHICLE_ENV_IDS", "make", "register_all"]
