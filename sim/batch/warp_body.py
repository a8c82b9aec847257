"""``--backend warp`` for the half and the full bus: a chunk's buses as the worlds of one MuJoCo Warp model.

The C loop of the bus (``sim.batch.body_copies``, ``compiled_loop.run_body``) attaches N buses to
one MjModel; here each copy's own bus (its environment's compiled model, ``sim.suite.tasks.load``,
the C loop's copies) is one world of one MuJoCo Warp model, the first copy's model loaded once
with the constraint stage and the sensors off (the linear bus has no constraints, checked; the
laws read their observations from the state, ``warp_kernels.corner_control``). A copy's own bus
(masses, inertias, where the centre of mass sits, each corner's springs and dampers) goes into
MuJoCo Warp's per-world fields: every field on which the copies' models differ gets one row per
world, and one that is not per world is refused (``warp_backend.world_fields``), so that no world
runs another's bus.

Each copy's roads are the C loop's: the per-station road tables of its road group
(``body_copies.road_groups``, ``compiled_loop.road_tables``; the rear stations a wheelbase later,
as the track roads give them), float64 on the device. The episode is ``sim.batch.warp_body_loop``.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Sequence

import mujoco
import numpy as np

from sim.batch import warp_backend
from sim.batch.body_copies import road_groups
from sim.config import Config
from sim.suite import tasks as bus_tasks


def corner_addresses(layout, model: mujoco.MjModel) -> np.ndarray:
    """(road plate dof, wheel dof, force actuator, road actuator) of each station of ``model``, shape
    (4, stations)."""
    dofs, actuators = np.arange(model.nq), np.arange(model.nu)
    return np.stack([dofs[layout.road_dof], dofs[layout.wheel_dof], actuators[layout.force_actuator],
                     actuators[layout.road_actuator]]).astype(np.int32)


def host_model(env) -> mujoco.MjModel:
    """The bus of ``env`` as the worlds run it: its compiled model with the constraint stage and the
    sensors off.

    Raises:
        ValueError: the model has a constraint (an equality, a joint or tendon limit), which the
            constraint stage would need.
    """
    model = copy.deepcopy(env.physics.model.ptr)
    if model.neq or model.jnt_limited.any() or model.tendon_limited.any():
        raise ValueError("the bus model has constraints (bump stops or limits): its worlds need MuJoCo Warp's "
                         "constraint stage, which this loop turns off")
    model.opt.disableflags |= warp_backend.WARP_FLAGS
    return model


def load_envs(configs: Sequence[Config], roads: Sequence[str], seeds: Sequence[int], vehicle: str) -> list:
    """Each copy's own environment, reset as the lean loop resets it (``BodyCopies``'): its road and its
    rest state."""
    envs = [bus_tasks.load(vehicle, road, {"config": config, "random": seed, "record": False})
            for config, road, seed in zip(configs, roads, seeds)]
    for env in envs:
        if env.task.preview is not None:
            raise ValueError("a road preview cannot run batched")
        env.reset()
    return envs


@dataclasses.dataclass
class WarpBodies:
    """The chunk's buses as the worlds of one MuJoCo Warp model (module text).

    Args:
        configs, roads, seeds: each copy's config (its bus), road task and seed, as ``BodyCopies``'.
        vehicle: half_bus or full_bus.
        device: Warp's device (None: its default).
    """

    configs: Sequence[Config]
    roads: Sequence[str]
    seeds: Sequence[int]
    vehicle: str
    device: str | None = None

    def __post_init__(self):
        self.wp, self.mjw = warp_backend.require_warp()
        mjw = self.mjw
        self.n = n = len(self.configs)
        self.envs = envs = load_envs(self.configs, self.roads, self.seeds, self.vehicle)
        self.layouts = layouts = [env.physics.layout for env in envs]
        first = layouts[0]
        self.corners = first.corners
        self.host = host = host_model(envs[0])
        self.addresses = corner_addresses(first, host)
        body = (first.heave_dof, first.pitch_dof, -1 if first.roll_dof is None else first.roll_dof)
        for layout in layouts[1:]:
            if (layout.heave_dof, layout.pitch_dof, -1 if layout.roll_dof is None else layout.roll_dof) != body \
                    or not np.array_equal(corner_addresses(layout, host), self.addresses) \
                    or not np.array_equal(layout.road_mass, first.road_mass):
                raise ValueError("the copies' state addresses or road plates differ")
        self.heave, self.pitch, self.roll = body
        self.road_mass = first.road_mass.astype(float)
        self.lever = np.stack([np.stack([layout.x_m, layout.y_m], axis=1) for layout in layouts])  # (n, corners, 2)
        self.tyre = np.stack([np.stack([layout.tyre_spring_length, layout.tyre_stiffness, layout.tyre_damping],
                                       axis=1) for layout in layouts])  # (n, corners, 3)
        self.roads_by_group, self.road_of_copy = road_groups(self.configs, envs, self.roads, self.seeds)
        self.n_sub_steps = envs[0]._n_sub_steps  # noqa: SLF001 - the Environment's own count
        warp_fields = {f.name: f.type for f in dataclasses.fields(mjw.Model)}
        batched = {name for name, spec in warp_fields.items() if warp_backend.per_world(spec)}
        singles = [env.physics.model.ptr for env in envs]
        fields = warp_backend.world_fields(singles, set(warp_fields), batched) if n > 1 else {}
        start = [env.physics.data for env in envs]
        self.start_time = float(start[0].time)
        if any(float(d.time) != self.start_time for d in start):
            raise ValueError("the copies' episodes start at different times")
        self.start = [np.stack([np.array(getattr(d, name)) for d in start]) for name in ("qpos", "qvel", "ctrl")]
        self.model, self.data = warp_backend.load_worlds(host, fields, n, self.device)

    def reset(self) -> None:
        """Every world in its copy's reset state (``BodyCopies.run``'s: each environment's own reset)."""
        self.mjw.reset_data(self.model, self.data)
        for name, values in zip(("qpos", "qvel", "ctrl"), self.start):
            getattr(self.data, name).assign(values.astype(np.float32))

    def row_width(self) -> int:
        """Floats per world per control step on the device: qpos, qvel, qacc and the corners' forces."""
        return 3 * self.host.nq + len(self.corners)


def bytes_per_world(host: mujoco.MjModel, corners: int, trace_columns: int, steps: int) -> tuple[int, int]:
    """(device bytes, host bytes) per bus of a chunk: ``warp_backend.bytes_per_world`` with the bus's rows
    (``WarpBodies.row_width`` floats per step on the device; on the host their float32 copy, the
    float64 trace table of ``trace_columns`` and the metrics' temporaries)."""
    width = 3 * host.nq + corners
    return warp_backend.bytes_per_world(host, steps, width, trace_columns + 10 + width // 2)
