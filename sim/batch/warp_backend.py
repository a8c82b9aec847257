"""``--backend warp``: the quarter buses of a chunk as the worlds of one MuJoCo Warp model.

The C batched loop (``sim.batch.heave_copies``) attaches N copies to one MjModel; here the
single bus of ``sim.batch.copies.copy_spec`` is loaded into MuJoCo Warp once
(``mujoco_warp.put_model``) with one world per copy (``make_data(nworld=N)``). A copy's
own plant (m1, m2, k1, k2, c1, c2 and the preloads that follow from them) goes into
MuJoCo Warp's per-world model fields: every per-world field (``batch_sizes``) that depends
on the plant gets one row per world; a field that depends on it and is not per world is
refused (``plant_fields``), so no copy silently runs another's plant.

Each control step is the C loop's, on the device (``sim.batch.warp_kernels``): the law
(passive, PID, sky/ground dampers; ``compiled_loop.law_of``), the divergence check and
clip, then per physics step the road drive from the same float64 table
(``compiled_loop.road_table``) and ``mujoco_warp.step``. The trace comes back once at the
end; body acceleration and the metrics are then computed as the C loop computes them
(``sim.batch.metrics``). On a CUDA device one control step is captured as a graph.

MuJoCo Warp computes in float32: the results agree with the C float64 loop to float32
rounding (tests/test_warp_backend.py; docs/warp.md gives the measured figures), not bit for
bit. A copy that diverged (a force past ``DIVERGED_FORCE_N``, a state past
``DIVERGED_LIMIT`` or not finite) is run again alone through the C episode loop, whose
result is the record, as in the C batched loop.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import mujoco
import numpy as np

from models import quarter_bus as qb
from sim import extras
from sim.analysis import metrics as metrics_module
from sim.batch import compiled_loop
from sim.batch import metrics as batch_metrics
from sim.batch.copies import copy_spec
from sim.config import Config, PlantConfig

WARP_FLAGS = int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT) | int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
_ROW_COLUMNS = 5  # F, Y1, Y1', Y2, Y2' per control step (warp_kernels.control)


def require_warp():
    """``(warp, mujoco_warp)``, or ``MissingExtraError``: one line naming the ``warp`` extra."""
    mjw = extras.require("warp", "mujoco_warp", "--backend warp")
    import warp as wp  # mujoco_warp's own dependency, there when it imports

    # Warp's start-up banner (at its first use, not at import) and its line per module loaded are not
    # this program's output; its warnings are.
    wp.config.log_level = wp.LOG_WARNING
    _init_without_driver_notice(wp)
    return wp, mjw


_NO_DRIVER = "Warp CUDA warning: Could not find or load the NVIDIA CUDA driver."


def _init_without_driver_notice(wp) -> None:
    """``wp.init()`` with its C library's stderr caught: on a machine without a GPU it writes one
    line saying that there is none (the plan line names the device anyway), which would make every
    refusal two lines; anything else it writes is passed on."""
    import os
    import sys
    import tempfile

    sys.stderr.flush()
    with tempfile.TemporaryFile(mode="w+b") as caught:
        saved = os.dup(2)
        os.dup2(caught.fileno(), 2)
        try:
            wp.init()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        caught.seek(0)
        text = caught.read().decode(errors="replace")
    rest = "".join(line for line in text.splitlines(keepends=True) if not line.startswith(_NO_DRIVER))
    if rest:
        sys.stderr.write(rest)


def plant_model(plant, timestep_s: float, integrator: str) -> mujoco.MjModel:
    """One bus as the worlds run it: ``copy_spec`` with the constraint stage and sensors off (no
    constraints; the trace reads the state, body acceleration is computed after the loop)."""
    spec = copy_spec(plant, timestep_s, integrator)
    spec.option.disableflags |= WARP_FLAGS
    return spec.compile()


def world_fields(models: Sequence[mujoco.MjModel], warp_fields: set[str], batched: set[str]) -> dict[str, np.ndarray]:
    """{field: one row per model} for every array field of MuJoCo Warp's model (``warp_fields``) on
    which ``models`` differ (one it does not have, such as ``dof_M0``, it does not read).

    Raises:
        ValueError: a field that differs is not one of MuJoCo Warp's per-world (``batched``) fields.
    """
    fields = {}
    first = models[0]
    for name in dir(first):
        value = getattr(first, name)
        if name.startswith("_") or name not in warp_fields or not isinstance(value, np.ndarray):
            continue
        rows = [np.asarray(getattr(model, name)) for model in models]
        if all(np.array_equal(rows[0], row) for row in rows[1:]):
            continue
        if name not in batched:
            raise ValueError(f"model field {name} differs between the plants and is not per world in MuJoCo Warp")
        fields[name] = np.stack(rows)
    return fields


def set_plant(model: mujoco.MjModel, data: mujoco.MjData, plant, gravity_m_s2: float) -> None:
    """Writes ``plant`` into a compiled bus as ``build_spec`` sets it (``copies.set_plants`` for one
    bus), then recomputes the constants that follow (``mj_setConst``)."""
    qb.write_plant(model, "", plant, gravity_m_s2)
    mujoco.mj_setConst(model, data)


def plant_fields(host: mujoco.MjModel, plants: Sequence, timestep_s: float, integrator: str,
                 warp_fields: set[str], batched: set[str]) -> dict[str, np.ndarray]:
    """{field: one row per plant} for the fields of MuJoCo Warp's model that depend on the plant.

    Which fields those are is found by compiling a bus whose six parameters all differ from the
    first plant's (``world_fields``: one that is not per world is refused); each plant's rows
    are then ``set_plant``'s on one compiled bus (compiling 100,000 Monte Carlo plants would cost
    minutes), and the last plant's are checked against its own compiled model.
    """
    if len(plants) < 2:
        return {}
    first = plants[0]
    probe = dataclasses.replace(first, m1=first.m1 * 1.1, m2=first.m2 * 1.2, k1=first.k1 * 1.3, k2=first.k2 * 1.4,
                                c1=first.c1 * 1.5, c2=first.c2 * 1.6)
    names = list(world_fields([host, plant_model(probe, timestep_s, integrator)], warp_fields, batched))
    scratch = plant_model(first, timestep_s, integrator)
    data = mujoco.MjData(scratch)
    gravity = -float(host.opt.gravity[2])
    rows = {name: [] for name in names}
    for plant in plants:
        set_plant(scratch, data, plant, gravity)
        for name in names:
            rows[name].append(np.array(getattr(scratch, name)))
    compiled = plant_model(plants[-1], timestep_s, integrator)
    for name in names:
        if not np.allclose(rows[name][-1], getattr(compiled, name), rtol=1e-12, atol=0.0):
            raise ValueError(f"model field {name}: set_plant does not give the compiled plant's values")
    return {name: np.stack(values) for name, values in rows.items()}


def per_world(spec) -> bool:
    """Whether a ``mujoco_warp.Model`` field's array spec starts with the per-world "*" (``put_model``'s
    ``batch_sizes``)."""
    shape = getattr(spec, "shape", None)
    return isinstance(shape, tuple) and shape[:1] == ("*",)


def load_worlds(host: mujoco.MjModel, per_copy: dict[str, np.ndarray], n: int, device: str | None):
    """(MuJoCo Warp's model of ``host`` with ``n`` worlds, its data) on ``device``: each field of
    ``per_copy`` (one row per world) per world, the others the host's."""
    wp, mjw = require_warp()
    with wp.ScopedDevice(device):
        model = mjw.put_model(host, batch_sizes={name: n for name in per_copy})
        for name, rows in per_copy.items():
            getattr(model, name).assign(rows.astype(np.float32))
        return model, mjw.make_data(host, nworld=n)


@dataclasses.dataclass
class WarpBuses:
    """The chunk's plants as the worlds of one MuJoCo Warp model (module text)."""

    plants: Sequence
    timestep_s: float
    integrator: str
    device: str | None = None

    def __post_init__(self):
        self.wp, self.mjw = require_warp()
        mjw = self.mjw
        self.n = n = len(self.plants)
        distinct = list(dict.fromkeys(self.plants))
        self.host = host = plant_model(distinct[0], self.timestep_s, self.integrator)
        position = {plant: i for i, plant in enumerate(distinct)}
        which = np.array([position[p] for p in self.plants])
        joint = lambda name: int(host.jnt_dofadr[host.joint(name).id])  # noqa: E731
        self.body, self.wheel, self.road = joint(qb.BODY_JOINT), joint(qb.WHEEL_JOINT), joint(qb.ROAD_JOINT)
        if not np.array_equal(host.jnt_qposadr, host.jnt_dofadr):
            raise ValueError("every joint must have equal qpos and qvel addresses")
        self.force_actuator = host.actuator(qb.ACTIVE_FORCE).id
        self.road_actuator = host.actuator(qb.ROAD_DRIVE).id
        self.road_mass = float(host.actuator_gear[self.road_actuator, 0])
        self.gravity = -float(host.opt.gravity[2])
        warp_fields = {f.name: f.type for f in dataclasses.fields(mjw.Model)}
        batched = {name for name, spec in warp_fields.items() if per_world(spec)}
        fields = plant_fields(host, distinct, self.timestep_s, self.integrator, set(warp_fields), batched)
        per_copy = {name: rows[which] for name, rows in fields.items()}

        def read(name):  # one row per copy: its own where the field depends on the plant, else the host's
            return per_copy.get(name, np.broadcast_to(getattr(host, name), (n,) + getattr(host, name).shape))

        suspension, tyre = host.tendon(qb.SUSPENSION_TENDON).id, host.tendon(qb.TYRE_TENDON).id
        self.tyre = np.stack([read("tendon_lengthspring")[:, tyre, 0], read("tendon_stiffness")[:, tyre],
                              read("tendon_damping")[:, tyre]], axis=1)
        self.suspension = np.stack([read("tendon_lengthspring")[:, suspension, 0],
                                    read("tendon_stiffness")[:, suspension], read("tendon_damping")[:, suspension]],
                                   axis=1)
        self.body_mass = read("body_mass")[:, host.body("bus_body").id].copy()
        self.model, self.data = load_worlds(host, per_copy, n, self.device)

    def reset(self) -> None:
        """Every world at rest (``qpos0``, no force): ``mj_resetData``'s state."""
        self.mjw.reset_data(self.model, self.data)


def bytes_per_world(host: mujoco.MjModel, steps: int, row_floats: int = _ROW_COLUMNS,
                    host_floats: int = 10) -> tuple[int, int]:
    """(device bytes, host bytes) per copy of a chunk: on the device MuJoCo Warp's data for one world
    (the size of ``make_data`` for two worlds less one) and the float32 trace (``row_floats`` a step);
    on the host the float64 rows and the metrics' temporaries (``host_floats`` rows of ``steps``:
    about ten for the quarter bus)."""
    wp, mjw = require_warp()
    with wp.ScopedDevice("cpu"):
        sizes = [sum(a.capacity for a in _arrays(mjw.make_data(host, nworld=w))) for w in (1, 2)]
    return int(sizes[1] - sizes[0]) + steps * row_floats * 4, steps * host_floats * 8


def _arrays(value, seen=None):
    """Every warp array under a MuJoCo Warp ``Data`` (its nested structs included)."""
    import warp as wp

    seen = set() if seen is None else seen
    if id(value) in seen:
        return
    seen.add(id(value))
    if isinstance(value, wp.array):
        yield value
    elif dataclasses.is_dataclass(value):
        for field in dataclasses.fields(value):
            yield from _arrays(getattr(value, field.name), seen)


def copy_config(config: Config, plant) -> Config:
    """``config`` with ``plant``: a copy's own run, for the C episode loop."""
    return config.replace(plant=PlantConfig(**dataclasses.asdict(plant)))


def body_acceleration(buses: WarpBuses, F, Y1, Y1_dot, Y2, Y2_dot, copies: slice) -> np.ndarray:
    """Y1'' from the rows, as ``BatchedBuses.body_acceleration``: (f + F)/m1 - g, f the suspension's force."""
    spring_length, stiffness, damping = (buses.suspension[copies, i][:, None] for i in range(3))
    tendon_force = -stiffness * ((Y1 - Y2) - spring_length) - damping * (Y1_dot - Y2_dot)
    return (tendon_force + F) / buses.body_mass[copies][:, None] - buses.gravity


def metrics_of(buses: WarpBuses, plants, t, W, W_dot, F, Y1, Y1_dot, Y2, Y2_dot, road_height_m, block=16):
    """(body_acc rows, the metrics of every copy) as ``run_batched_episodes`` computes them."""
    body_acc = np.empty_like(Y1)
    values = []
    with np.errstate(over="ignore", invalid="ignore"):
        for lo in range(0, len(plants), block):
            part = slice(lo, min(lo + block, len(plants)))
            body_acc[part] = body_acceleration(buses, F[part], Y1[part], Y1_dot[part], Y2[part], Y2_dot[part], part)
            values += batch_metrics.compute_rows(
                t, W, W_dot, Y1[part], Y1_dot[part], Y2[part], Y2_dot[part], F[part], body_acc[part], road_height_m,
                [p.k2 for p in plants[part]], [p.c2 for p in plants[part]],
                [metrics_module.static_tyre_load_n(p) for p in plants[part]])
    return body_acc, values


# The compiled loop's laws that sim.batch.warp_kernels writes out; any other (its linear state-space law) would
# run there as no force at all, so it is refused.
WARP_LAWS = (compiled_loop.PASSIVE, compiled_loop.PID, compiled_loop.DAMPERS)


def law_and_limit(ctrl):
    """(law code, gains, the controller's force limit or NaN) of a built controller, or None where the Warp
    loop has no kernel for its law."""
    law = compiled_loop.law_of(ctrl)
    if law is None or law[0] not in WARP_LAWS:
        return None
    return law[0], law[1], np.nan if ctrl.force_limit_n is None else float(ctrl.force_limit_n)


def warp_law(ctrl, controller: str):
    """``law_and_limit`` of a controller the Warp loops run; ValueError for one they do not."""
    law = law_and_limit(ctrl)
    if law is None:
        raise ValueError(f"controller {controller!r}: its law is not one the warp loop runs "
                         "(passive, the PID family, the sky/ground dampers)")
    return law

