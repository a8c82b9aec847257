"""The half and full bus as a dm_control Physics, with accessors named for physical quantities.

Every quantity is a deviation from the rest state, SI units, angles in rad
(ISO 8855: x forward, y left, z up; pitch theta positive nose down, roll phi
positive left side up). Per-corner accessors return arrays in the vehicle's
corner order (``models.bus.CORNERS``); the body point above corner c at
(x_c, y_c) from the centre of mass moves by Y1_c = Z - x_c theta + y_c phi,
and its velocity and acceleration are the same combination of the body's
joint velocities and accelerations (``body_point_*``): exactly the linear
7-DOF (half bus: 4-DOF) model's, as the suspension tendons are.

``BusLayout`` holds the addresses of one compiled bus model; the Physics and
the lean loop (``sim.suite.bus_episode``) both read the state through it, with
the same functions (``observations``, ``trace_row``, ``drive_road``), so that
they do the same floating-point operations.
"""

from __future__ import annotations

import collections
import warnings

import mujoco
import numpy as np

with warnings.catch_warnings():  # dm_control's GLFW probe warns without a display: sim.suite.physics
    warnings.filterwarnings("ignore", module="glfw")
    from dm_control import mujoco as dm_mujoco
    from dm_control.mujoco import wrapper as dm_wrapper

from models import bus as mb
from models import quarter_bus as qb
from sim.suite.tasks import OBSERVATIONS

# Body observations (after the per-corner OBSERVATIONS), SI units, rad.
BODY_OBSERVATIONS = collections.OrderedDict(
    heave="Z, m: body heave at the centre of mass",
    heave_velocity="Z', m/s",
    heave_acceleration="Z'', m/s^2: accelerometer at the centre of mass, gravity removed",
    pitch="theta, rad: positive nose down",
    pitch_rate="theta', rad/s: gyro",
    pitch_acceleration="theta'', rad/s^2",
    roll="phi, rad: positive left side up (full bus)",
    roll_rate="phi', rad/s: gyro (full bus)",
    roll_acceleration="phi'', rad/s^2 (full bus)",
)
_ROLL_OBSERVATIONS = ("roll", "roll_rate", "roll_acceleration")


def body_observation_names(vehicle: str) -> tuple[str, ...]:
    """The body observations of ``vehicle``: the half bus has no roll."""
    names = tuple(BODY_OBSERVATIONS)
    return names if vehicle == "full_bus" else tuple(n for n in names if n not in _ROLL_OBSERVATIONS)


def _index(values) -> slice | np.ndarray:
    """Addresses as a slice when they are evenly spaced (a view is several times cheaper to index)."""
    values = [int(v) for v in values]
    steps = {b - a for a, b in zip(values, values[1:])}
    if len(values) == 1:
        return slice(values[0], values[0] + 1)
    if len(steps) == 1 and (step := steps.pop()) > 0:
        return slice(values[0], values[-1] + step, step)
    return np.array(values, dtype=np.intp)


class BusLayout:
    """Addresses and constants of a compiled half- or full-bus model (see the module text).

    The reads gather what they need from one concatenated copy of qpos, qvel, qacc
    (and sensordata) with precomputed indices, so that a whole observation or trace
    row costs a handful of numpy calls, whatever the number of corners.
    """

    def __init__(self, model: mujoco.MjModel):
        joint = lambda name: int(model.jnt_dofadr[model.joint(name).id])  # noqa: E731
        names = {model.joint(i).name for i in range(model.njnt)}
        if mb.PITCH_JOINT not in names:
            raise ValueError(f"model has no {mb.PITCH_JOINT} joint: not a bus")
        self.vehicle = "full_bus" if mb.ROLL_JOINT in names else "half_bus"
        self.corners = corners = mb.CORNERS[self.vehicle]
        self.n = n = len(corners)
        for i in range(model.njnt):  # qpos and qvel share indices (slide and hinge joints)
            if model.jnt_qposadr[i] != model.jnt_dofadr[i]:
                raise ValueError(f"joint {model.joint(i).name} must have equal qpos and qvel addresses")
        self.heave_dof, self.pitch_dof = joint(mb.HEAVE_JOINT), joint(mb.PITCH_JOINT)
        self.roll_dof = joint(mb.ROLL_JOINT) if self.vehicle == "full_bus" else None
        name = mb.corner_name
        road_dofs = [joint(name(c, qb.ROAD_JOINT)) for c in corners]
        wheel_dofs = [joint(name(c, qb.WHEEL_JOINT)) for c in corners]
        self.road_dof, self.wheel_dof = _index(road_dofs), _index(wheel_dofs)
        self.force_actuator = _index([model.actuator(name(c, qb.ACTIVE_FORCE)).id for c in corners])
        self.road_actuator = _index([model.actuator(name(c, qb.ROAD_DRIVE)).id for c in corners])
        self.road_mass = np.array([float(model.actuator(name(c, qb.ROAD_DRIVE)).gear[0]) for c in corners])
        for c, mass in zip(corners, self.road_mass):
            plate = float(model.body(name(c, "road_plate")).mass[0])
            if abs(plate - mass) > 1e-9 * plate:
                raise ValueError(f"{c}_road_drive gear {mass} must equal the road plate mass {plate}")
        tyres = [model.tendon(name(c, qb.TYRE_TENDON)).id for c in corners]
        self.tyre_spring_length = np.array([model.tendon_lengthspring[t, 0] for t in tyres])
        self.tyre_stiffness = np.array([model.tendon_stiffness[t] for t in tyres])
        self.tyre_damping = np.array([model.tendon_damping[t] for t in tyres])
        # Per corner: its plate's dof, its wheel's dof, its road drive, and the tyre's constants as floats.
        self._plates = [(int(r), int(w), int(a), *map(float, v)) for r, w, a, *v in zip(
            road_dofs, wheel_dofs, [model.actuator(name(c, qb.ROAD_DRIVE)).id for c in corners],
            self.tyre_spring_length, self.tyre_stiffness, self.tyre_damping, self.road_mass)]
        sensor = lambda c, s: int(model.sensor_adr[model.sensor(name(c, s)).id])  # noqa: E731
        deflection = [sensor(c, "suspension_deflection") for c in corners]
        deflection_rate = [sensor(c, "suspension_velocity") for c in corners]
        tyre_deflection = [sensor(c, "tyre_deflection") for c in corners]
        wheel_acc = [sensor(c, "wheel_accelerometer") + 2 for c in corners]
        self.deflection_adr, self.deflection_rate_adr = _index(deflection), _index(deflection_rate)
        self.tyre_deflection_adr, self.wheel_acc_adr = _index(tyre_deflection), _index(wheel_acc)
        self.gravity = -float(model.opt.gravity[2])
        # (x_c, y_c) from the centre of mass, read from the suspension tendons' coefficients
        # (body_pitch -x_c, body_roll +y_c): the model itself says where its wheels are.
        x, y = [], []
        for c in corners:
            tendon = model.tendon(name(c, qb.SUSPENSION_TENDON)).id
            start, count = model.tendon_adr[tendon], model.tendon_num[tendon]
            coefs = {int(model.wrap_objid[k]): float(model.wrap_prm[k]) for k in range(start, start + count)}
            x.append(-coefs.get(model.joint(mb.PITCH_JOINT).id, 0.0))
            y.append(coefs.get(model.joint(mb.ROLL_JOINT).id, 0.0) if self.roll_dof is not None else 0.0)
        self.x_m, self.y_m = np.array(x), np.array(y)
        body = [self.heave_dof, self.pitch_dof] + ([self.roll_dof] if self.roll_dof is not None else [])
        self.body_dofs = _index(body)

        # Every observation and trace entry is one expression of gathered values,
        #     a - x b + y c,
        # over concatenate((qpos, qvel, qacc, <sensordata or forces, time>, [0, 1])): a body point
        # (a = heave, b = pitch, c = roll), a copied value (x = y = 0 on the zeros), or a value less
        # gravity (b = the one, x = g). One numpy expression then gives them all.
        nq = model.nq
        vel, acc = nq, 2 * nq
        body_entries = [(o + dof, None, 0.0, None, 0.0) for dof in body for o in (0, vel, acc)]

        def point(offset):  # the body point above each corner in qpos (0), qvel or qacc
            return [(offset + self.heave_dof, offset + self.pitch_dof, xc,
                     None if self.roll_dof is None else offset + self.roll_dof, yc) for xc, yc in zip(x, y)]

        def copied(addresses, minus=0.0):
            return [(a, "one" if minus else None, minus, None, 0.0) for a in addresses]

        sens = 3 * nq
        self._obs_gather = self._gather(
            copied(sens + a for a in deflection) + copied(sens + a for a in deflection_rate) + point(acc)
            + point(vel) + copied((sens + a for a in wheel_acc), self.gravity) + copied(vel + d for d in wheel_dofs)
            + body_entries, zero=3 * nq + model.nsensordata)
        forces = 3 * nq  # then the time
        corner_entries = []
        for i in range(n):
            y1, y1_dot, y1_acc = (point(o)[i] for o in (0, vel, acc))
            corner_entries += copied([road_dofs[i], vel + road_dofs[i]]) + [y1, y1_dot] + copied(
                [wheel_dofs[i], vel + wheel_dofs[i], forces + i]) + [y1_acc]
        self._row_gather = self._gather(copied([forces + n]) + corner_entries + body_entries, zero=forces + n + 1)
        self._corner_gather = tuple(g[: 6 * n] for g in self._obs_gather)  # the OBSERVATIONS alone
        self.trace_source_width = forces + n + 3  # qpos, qvel, qacc, forces, then time, 0, 1
        self._constants = np.array([0.0, 1.0])
        self._body_names = body_observation_names(self.vehicle)

    @staticmethod
    def _gather(entries, zero: int):
        """Index and coefficient arrays of ``entries`` (a, b, x, c, y); None is the zero slot."""
        one = zero + 1
        a = [e[0] for e in entries]
        b = [one if e[1] == "one" else zero if e[1] is None else e[1] for e in entries]
        c = [zero if e[3] is None else e[3] for e in entries]
        return (np.array(a), np.array(b), np.array([e[2] for e in entries]), np.array(c),
                np.array([e[4] for e in entries]))

    # -- the shared reads ---------------------------------------------------------------
    def body_points(self, values: np.ndarray) -> np.ndarray:
        """Z - x_c theta (+ y_c phi) of a qpos, qvel or qacc array: the body point above each corner."""
        points = values[self.heave_dof] - self.x_m * values[self.pitch_dof]
        if self.roll_dof is not None:
            points = points + self.y_m * values[self.roll_dof]
        return points

    @staticmethod
    def _evaluate(source, gather) -> np.ndarray:
        """The entries of one source row, or of every row of a table of them (the same operations)."""
        a, b, x, c, y = gather
        if source.ndim == 1:  # one row (source[..., a] costs five times source[a])
            return source[a] - x * source[b] + y * source[c]
        return source[:, a] - x * source[:, b] + y * source[:, c]

    def observations(self, qpos, qvel, qacc, sensordata) -> collections.OrderedDict:
        """The quarter bus's OBSERVATIONS (each an array over the corners), then the body's (0-d arrays)."""
        return self.observations_of(np.concatenate((qpos, qvel, qacc, sensordata, self._constants)))

    def observations_of(self, source: np.ndarray) -> collections.OrderedDict:
        """``observations`` from their source, (qpos, qvel, qacc, sensordata, 0, 1) in one array
        (``ObservationSource`` keeps one up to date for a loop)."""
        values = self._evaluate(source, self._obs_gather)
        n6 = 6 * self.n
        observation = collections.OrderedDict(zip(OBSERVATIONS, values[:n6].reshape(6, self.n)))
        body = values[n6:]
        for i, key in enumerate(self._body_names):
            observation[key] = body[i, ...]
        return observation

    def corner_observations(self, qpos, qvel, qacc, sensordata) -> dict:
        """``observations``' first entries, the quarter bus's OBSERVATIONS alone (each an array over
        the corners), the same numbers: all that a decoupled controller reads (``controllers.decoupled``)."""
        return self.corner_observations_of(np.concatenate((qpos, qvel, qacc, sensordata, self._constants)))

    def corner_observations_of(self, source: np.ndarray) -> dict:
        """``corner_observations`` from their source (as ``observations_of``)."""
        return dict(zip(OBSERVATIONS, self._evaluate(source, self._corner_gather).reshape(6, self.n)))

    def trace_row(self, time: float, qpos, qvel, qacc, forces_n) -> np.ndarray:
        """One row of ``sim.suite.trace.bus_columns(corners)``."""
        return self._evaluate(np.concatenate((qpos, qvel, qacc, forces_n, (time, 0.0, 1.0))), self._row_gather)

    def trace_rows(self, sources: np.ndarray) -> np.ndarray:
        """``trace_row`` of every row of ``sources`` at once, each row what ``trace_row`` concatenates
        (qpos, qvel, qacc, forces, time, 0, 1; ``trace_source_width`` columns): the same numbers."""
        return self._evaluate(sources, self._row_gather)

    def drive_road(self, road, time: float, timestep: float, qpos, qvel, ctrl) -> None:
        """Puts every road plate on its corner's road: ``sim.suite.physics.drive_road_plates``'s
        operations, in its order, on Python floats, one corner at a time (a few numbers: a numpy
        call costs more than the arithmetic). IEEE doubles either way, so the results are the
        same to the last bit (tests/test_bus_suite.py compares the two).

        ``qpos``, ``qvel``, ``ctrl``: MuJoCo's arrays, or memoryviews of them (``memoryviews``),
        which read and write one number several times cheaper than an array does.
        """
        heights, rates = road.values(time)
        ahead = road.values(time + timestep)[0]
        h, hh = timestep, timestep * timestep
        for w_next, w, w_dot, (road_dof, wheel_dof, actuator, length, k, c, mass) in zip(ahead, heights, rates,
                                                                                        self._plates):
            qpos[road_dof] = w
            qvel[road_dof] = w_dot
            tyre_force = -k * ((qpos[wheel_dof] - w) - length) - c * (qvel[wheel_dof] - w_dot)
            ctrl[actuator] = 2.0 * (w_next - w - w_dot * h) / hh + tyre_force / mass

    @staticmethod
    def memoryviews(data) -> tuple[memoryview, memoryview, memoryview]:
        """Memoryviews of ``data``'s qpos, qvel and ctrl, for ``drive_road`` (valid while ``data`` lives)."""
        return memoryview(data.qpos), memoryview(data.qvel), memoryview(data.ctrl)


class ObservationSource:
    """(qpos, qvel, qacc, sensordata, 0, 1) of one MjData in one buffer, what ``BusLayout.observations_of``
    reads: ``refresh()`` copies MuJoCo's arrays in through memoryviews, a fraction of the cost of
    ``np.concatenate`` (the values are the same; valid while ``data`` lives)."""

    def __init__(self, data):
        arrays = (data.qpos, data.qvel, data.qacc, data.sensordata)
        self.buffer = np.empty(sum(len(a) for a in arrays) + 2)
        self.buffer[-2:] = (0.0, 1.0)
        view, start, self._copies = memoryview(self.buffer), 0, []
        for array in arrays:
            self._copies.append((view[start:start + len(array)], memoryview(array)))
            start += len(array)

    def refresh(self) -> np.ndarray:
        for target, source in self._copies:
            target[:] = source
        return self.buffer


class BusPhysics(dm_mujoco.Physics):
    """Physics of the half or full bus (see the module text); roads from ``sim.roads.tracks``.

    The road plates follow a ``VehicleRoad`` given with ``set_road``, driven as the
    quarter bus's plate is (``sim.suite.physics.Physics``): at the start of every
    physics step each is set on its corner's W(t), W'(t) and driven to W(t + h).
    """

    _road = None

    @classmethod
    def from_mujoco_model(cls, model: mujoco.MjModel) -> "BusPhysics":
        """Wraps a compiled ``mujoco.MjModel`` (``from_model`` wants dm_control's wrapper)."""
        return cls(dm_wrapper.MjData(dm_wrapper.MjModel(model)))

    def _reload_from_data(self, data) -> None:
        super()._reload_from_data(data)
        self.layout = BusLayout(self.model.ptr)
        self._views = BusLayout.memoryviews(data)

    def set_road(self, road) -> None:
        if road is not None and tuple(road.corners) != self.layout.corners:
            raise ValueError(f"road for corners {road.corners}, the {self.vehicle} has {self.layout.corners}")
        self._road = road

    @property
    def road(self):
        return self._road

    @property
    def vehicle(self) -> str:
        return self.layout.vehicle

    @property
    def corners(self) -> tuple[str, ...]:
        return self.layout.corners

    def corner_positions_m(self) -> dict[str, tuple[float, float]]:
        """{c: (x_c, y_c)} from the centre of mass, m, as the model's tendons hold them."""
        layout = self.layout
        return {c: (float(x), float(y)) for c, x, y in zip(layout.corners, layout.x_m, layout.y_m)}

    # -- body ---------------------------------------------------------------------------
    def _body(self, array, dof) -> float:
        if dof is None:
            raise ValueError("the half bus has no roll")
        return float(array[dof])

    def heave(self) -> float:
        """Z, m."""
        return self._body(self.data.qpos, self.layout.heave_dof)

    def heave_velocity(self) -> float:
        """Z', m/s."""
        return self._body(self.data.qvel, self.layout.heave_dof)

    def heave_acceleration(self) -> float:
        """Z'', m/s^2."""
        return self._body(self.data.qacc, self.layout.heave_dof)

    def pitch(self) -> float:
        """theta, rad (positive nose down)."""
        return self._body(self.data.qpos, self.layout.pitch_dof)

    def pitch_rate(self) -> float:
        """theta', rad/s."""
        return self._body(self.data.qvel, self.layout.pitch_dof)

    def pitch_acceleration(self) -> float:
        """theta'', rad/s^2."""
        return self._body(self.data.qacc, self.layout.pitch_dof)

    def roll(self) -> float:
        """phi, rad (positive left side up; full bus only)."""
        return self._body(self.data.qpos, self.layout.roll_dof)

    def roll_rate(self) -> float:
        """phi', rad/s (full bus only)."""
        return self._body(self.data.qvel, self.layout.roll_dof)

    def roll_acceleration(self) -> float:
        """phi'', rad/s^2 (full bus only)."""
        return self._body(self.data.qacc, self.layout.roll_dof)

    # -- corners (arrays in corner order) ------------------------------------------------
    def body_point_displacement(self) -> np.ndarray:
        """Y1_c = Z - x_c theta + y_c phi, m."""
        return self.layout.body_points(self.data.qpos)

    def body_velocity(self) -> np.ndarray:
        """Y1_c', m/s (the quarter bus's observation name)."""
        return self.layout.body_points(self.data.qvel)

    def body_acceleration(self) -> np.ndarray:
        """Y1_c'', m/s^2 (the quarter bus's observation name)."""
        return self.layout.body_points(self.data.qacc)

    def wheel_displacement(self) -> np.ndarray:
        """Y2_c, m."""
        return self.data.qpos[self.layout.wheel_dof].copy()

    def wheel_velocity(self) -> np.ndarray:
        """Y2_c', m/s."""
        return self.data.qvel[self.layout.wheel_dof].copy()

    def wheel_acceleration(self) -> np.ndarray:
        """Y2_c'', m/s^2: each wheel's accelerometer with gravity taken out."""
        return self.data.sensordata[self.layout.wheel_acc_adr] - self.layout.gravity

    def road_height(self) -> np.ndarray:
        """W_c, m."""
        return self.data.qpos[self.layout.road_dof].copy()

    def road_rate(self) -> np.ndarray:
        """W_c', m/s."""
        return self.data.qvel[self.layout.road_dof].copy()

    def suspension_deflection(self) -> np.ndarray:
        """Y1_c - Y2_c, m (the sensor across each suspension)."""
        return self.data.sensordata[self.layout.deflection_adr].copy()

    def suspension_velocity(self) -> np.ndarray:
        """Y1_c' - Y2_c', m/s."""
        return self.data.sensordata[self.layout.deflection_rate_adr].copy()

    def tyre_deflection(self) -> np.ndarray:
        """Y2_c - W_c, m."""
        return self.data.sensordata[self.layout.tyre_deflection_adr].copy()

    def active_force(self) -> np.ndarray:
        """F_c, N: the forces the actuators apply now."""
        return self.data.ctrl[self.layout.force_actuator].copy()

    def set_active_force(self, forces_n) -> None:
        self.data.ctrl[self.layout.force_actuator] = forces_n

    # -- task helpers -------------------------------------------------------------------
    def observations(self) -> collections.OrderedDict:
        """Every corner's OBSERVATIONS (arrays in corner order), then the body's."""
        data = self.data
        return self.layout.observations(data.qpos, data.qvel, data.qacc, data.sensordata)

    def trace_row(self, forces_n) -> np.ndarray:
        data = self.data
        return self.layout.trace_row(data.time, data.qpos, data.qvel, data.qacc, forces_n)

    def drive_road(self) -> None:
        """Puts every road plate on its profile at the current time (see the class text)."""
        if self._road is None:
            return
        self.layout.drive_road(self._road, self.data.time, self.model.opt.timestep, *self._views)

    def step(self, nstep: int = 1) -> None:
        """Advances ``nstep`` physics steps with the roads on their profiles, then syncs every
        derived quantity (sensors and accelerations included) with the new state."""
        with self.check_invalid_state():
            for _ in range(nstep):
                self.drive_road()
                mujoco.mj_step(self.model.ptr, self.data.ptr)
            self.drive_road()
            mujoco.mj_forward(self.model.ptr, self.data.ptr)
