"""Where a compiled vehicle keeps its state: the addresses every reader of one episode shares.

``StationLayout`` holds the addresses and constants of a compiled model of any vehicle (one
body on N wheel stations, ``models.vehicle``), found from the model itself: a station is a
road plate joint ``road_heave`` (the quarter bus's one station, unsuffixed) or ``<s>_road_heave``
(the bus's ``fl``, ...), in the model's order; the body's dofs are the joints ``body_heave``,
``body_pitch``, ``body_roll`` it has. The Physics (``sim.suite.physics``) and the lean loops
read the state through it, with the same functions (``observations``, ``trace_row``,
``drive_road``), so that they do the same floating-point operations.

Two ways to read, one per body (both the same numbers in exact arithmetic):

- a body in heave alone (the quarter bus): every quantity is one MuJoCo number, read as it is:
  the body point is the heave coordinate, and its acceleration is the body accelerometer less
  gravity (on a body that only slides, the accelerometer reads exactly that);
- a body that pitches (and rolls): the body point above station s at (x_s, y_s) moves as
  Z - x_s theta + y_s phi, the linear 7-DOF (half bus: 4-DOF) model's combination of the body's
  joint positions, velocities and accelerations (an accelerometer on a rotating body would
  also read its centripetal terms and the tilt of gravity). Every observation and trace entry
  is then one numpy expression over the gathered state.

Per-station values are in station order (``stations``); ISO 8855 (x forward, y left; pitch
positive nose down, roll positive left side up); SI units, rad.
"""

from __future__ import annotations

import collections
import copy

import mujoco
import numpy as np

from models import quarter_bus as qb
from models.builder import element_name
from models.bus import HEAVE_JOINT, PITCH_JOINT, ROLL_JOINT

# Each station's observation is what a sensor on a real bus gives, SI units:
OBSERVATIONS = collections.OrderedDict(
    suspension_deflection="Y1 - Y2, m: displacement sensor across the suspension",
    suspension_velocity="Y1' - Y2', m/s: relative velocity sensor across the suspension",
    body_acceleration="Y1'', m/s^2: accelerometer on the body, gravity removed",
    body_velocity="Y1', m/s: body accelerometer integrated (ideal here: no drift)",
    wheel_acceleration="Y2'', m/s^2: accelerometer on the wheel hub, gravity removed",
    wheel_velocity="Y2', m/s: wheel accelerometer integrated (ideal here: no drift)",
)

# Body observations of a body that pitches (after the per-station OBSERVATIONS), SI units, rad.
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
_OBSERVATION_NAMES = tuple(OBSERVATIONS)
_ROLL_OBSERVATIONS = ("roll", "roll_rate", "roll_acceleration")


def body_observation_names(vehicle: str) -> tuple[str, ...]:
    """The body observations of ``vehicle``: none on the quarter bus (its body point is its heave),
    no roll on the half bus."""
    if vehicle == "quarter_bus":
        return ()
    names = tuple(BODY_OBSERVATIONS)
    return names if vehicle == "full_bus" else tuple(n for n in names if n not in _ROLL_OBSERVATIONS)


def drive_road_plates(road, t, h, qpos, qvel, ctrl, road_dof, wheel_dof, road_actuator,
                      tyre_spring_length, tyre_stiffness, tyre_damping, road_mass) -> None:
    """Sets road plates on the profile at time ``t`` and their drives for the step of ``h`` s.

    Position and velocity become W(t) and W'(t); the drive gives the constant
    acceleration that reaches W(t + h) at the step's end, plus what cancels the
    tyre's reaction: the tyre tendon L = Y2 - W carries f = -k2 (L - L0) - c2 L',
    which acts on the plate as -f (its coefficient). The addresses and tyre
    constants are one plate's (ints, floats) or many plates' (index arrays or
    slices, arrays): the Physics, the lean loop and the batch all call this,
    so that they do the same floating-point operations.
    """
    height, rate = road.at(t)
    qpos[road_dof] = height
    qvel[road_dof] = rate
    acceleration = 2.0 * (road.at(t + h)[0] - height - rate * h) / (h * h)
    stretch = (qpos[wheel_dof] - height) - tyre_spring_length
    tyre_force = -tyre_stiffness * stretch - tyre_damping * (qvel[wheel_dof] - rate)
    ctrl[road_actuator] = acceleration + tyre_force / road_mass


def _index(values) -> slice | np.ndarray:
    """Addresses as a slice when they are evenly spaced (a view is several times cheaper to index)."""
    values = [int(v) for v in values]
    steps = {b - a for a, b in zip(values, values[1:])}
    if len(values) == 1:
        return slice(values[0], values[0] + 1)
    if len(steps) == 1 and (step := steps.pop()) > 0:
        return slice(values[0], values[-1] + step, step)
    return np.array(values, dtype=np.intp)


class StationLayout:
    """Addresses and constants of a compiled vehicle model (see the module text).

    The reads of a pitching body gather what they need from one concatenated copy of qpos,
    qvel, qacc (and sensordata) with precomputed indices, so that a whole observation or trace
    row costs a handful of numpy calls, whatever the number of stations.
    """

    def __init__(self, model: mujoco.MjModel):
        joint = lambda name: int(model.jnt_dofadr[model.joint(name).id])  # noqa: E731
        joints = [model.joint(i).name for i in range(model.njnt)]
        if HEAVE_JOINT not in joints:
            raise ValueError(f"model has no {HEAVE_JOINT} joint: not a vehicle")
        self.stations = self.corners = corners = tuple(
            j.removesuffix(qb.ROAD_JOINT).removesuffix("_") for j in joints if j.endswith(qb.ROAD_JOINT))
        self.n = n = len(corners)
        self.direct = PITCH_JOINT not in joints  # a body in heave alone: every read is one number
        if self.direct and n != 1:
            raise ValueError(f"a body in heave alone carries one station, the model has {corners}")
        self.vehicle = "quarter_bus" if self.direct else "full_bus" if ROLL_JOINT in joints else "half_bus"
        for i in range(model.njnt):  # qpos and qvel share indices (slide and hinge joints)
            if model.jnt_qposadr[i] != model.jnt_dofadr[i]:
                raise ValueError(f"joint {model.joint(i).name} must have equal qpos and qvel addresses")
        self.heave_dof = joint(HEAVE_JOINT)
        self.pitch_dof = None if self.direct else joint(PITCH_JOINT)
        self.roll_dof = joint(ROLL_JOINT) if self.vehicle == "full_bus" else None
        name = element_name
        road_dofs = [joint(name(c, qb.ROAD_JOINT)) for c in corners]
        wheel_dofs = [joint(name(c, qb.WHEEL_JOINT)) for c in corners]
        self.road_dof, self.wheel_dof = _index(road_dofs), _index(wheel_dofs)
        self.force_actuator = _index([model.actuator(name(c, qb.ACTIVE_FORCE)).id for c in corners])
        self.road_actuator = _index([model.actuator(name(c, qb.ROAD_DRIVE)).id for c in corners])
        self.road_mass = np.array([float(model.actuator(name(c, qb.ROAD_DRIVE)).gear[0]) for c in corners])
        for c, mass in zip(corners, self.road_mass):
            plate = float(model.body(name(c, "road_plate")).mass[0])
            if abs(plate - mass) > 1e-9 * plate:
                raise ValueError(f"{name(c, qb.ROAD_DRIVE)} gear {mass} must equal the road plate mass {plate}")
        self._tyres = [model.tendon(name(c, qb.TYRE_TENDON)).id for c in corners]
        self._plate_dofs = (road_dofs, wheel_dofs, [model.actuator(name(c, qb.ROAD_DRIVE)).id for c in corners])
        self._read_tyres(model)
        sensor = lambda c, s: int(model.sensor_adr[model.sensor(name(c, s)).id])  # noqa: E731
        deflection = [sensor(c, "suspension_deflection") for c in corners]
        deflection_rate = [sensor(c, "suspension_velocity") for c in corners]
        tyre_deflection = [sensor(c, "tyre_deflection") for c in corners]
        wheel_acc = [sensor(c, "wheel_accelerometer") + 2 for c in corners]
        self.deflection_adr, self.deflection_rate_adr = _index(deflection), _index(deflection_rate)
        self.tyre_deflection_adr, self.wheel_acc_adr = _index(tyre_deflection), _index(wheel_acc)
        self.gravity = -float(model.opt.gravity[2])
        if self.direct:
            self._direct_reads(model, corners[0], road_dofs[0], wheel_dofs[0])
            return
        # (x_c, y_c) from the centre of mass, read from the suspension tendons' coefficients
        # (body_pitch -x_c, body_roll +y_c): the model itself says where its wheels are.
        x, y = [], []
        for c in corners:
            tendon = model.tendon(name(c, qb.SUSPENSION_TENDON)).id
            start, count = model.tendon_adr[tendon], model.tendon_num[tendon]
            coefs = {int(model.wrap_objid[k]): float(model.wrap_prm[k]) for k in range(start, start + count)}
            x.append(-coefs.get(model.joint(PITCH_JOINT).id, 0.0))
            y.append(coefs.get(model.joint(ROLL_JOINT).id, 0.0) if self.roll_dof is not None else 0.0)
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

    def _read_tyres(self, model) -> None:
        tyres = self._tyres
        self.tyre_spring_length = np.array([model.tendon_lengthspring[t, 0] for t in tyres])
        self.tyre_stiffness = np.array([model.tendon_stiffness[t] for t in tyres])
        self.tyre_damping = np.array([model.tendon_damping[t] for t in tyres])
        # Per station: its plate's dof, its wheel's dof, its road drive, and the tyre's constants as floats.
        self._plates = [(int(r), int(w), int(a), *map(float, v)) for r, w, a, *v in zip(
            *self._plate_dofs, self.tyre_spring_length, self.tyre_stiffness, self.tyre_damping, self.road_mass)]

    def with_tyres_of(self, model: mujoco.MjModel) -> "StationLayout":
        """This layout with the tyre constants ``model`` holds now (its plant rewritten since it was
        compiled: the Gymnasium environment's drawn plants, ``models.quarter_bus.write_plant``)."""
        layout = copy.copy(self)
        layout._read_tyres(model)
        return layout

    def _direct_reads(self, model, station: str, road_dof: int, wheel_dof: int) -> None:
        """The one station of a body in heave alone: its observations and trace entries, each one
        MuJoCo number (the body point is the heave; its acceleration the accelerometer less gravity)."""
        sensor = lambda s: int(model.sensor_adr[model.sensor(element_name(station, s)).id])  # noqa: E731
        self.x_m = self.y_m = np.zeros(1)
        self.body_dofs = _index([self.heave_dof])
        self._road, self._wheel, self._body = road_dof, wheel_dof, self.heave_dof
        self._sensors = (sensor("suspension_deflection"), sensor("suspension_velocity"),
                         sensor("body_accelerometer") + 2, sensor("wheel_accelerometer") + 2)
        self._body_names = ()
        # A trace row's source is (qpos, qvel, sensordata, force, time, 0, 1): its entries are copied as
        # they are (no arithmetic, so a -0.0 stays -0.0) but the body's acceleration, its sensor less g.
        nq, force = model.nq, 2 * model.nq + model.nsensordata
        self._direct_row = np.array([force + 1, road_dof, nq + road_dof, self.heave_dof, nq + self.heave_dof,
                                     wheel_dof, nq + wheel_dof, force, 2 * nq + self._sensors[2]])
        self.trace_source_width = force + 4
        # ``observation_table``'s gather over (qpos, qvel, qacc, sensordata, 0, 1): the reads above as
        # entries (a sensor less gravity, or a copied value), the pitching body's form.
        sens, g = 3 * nq, self.gravity
        deflection, rate, body_acc, wheel_acc = (sens + a for a in self._sensors)
        self._obs_gather = self._gather([(deflection, None, 0.0, None, 0.0), (rate, None, 0.0, None, 0.0),
                                         (body_acc, "one", g, None, 0.0), (nq + self.heave_dof, None, 0.0, None, 0.0),
                                         (wheel_acc, "one", g, None, 0.0), (nq + wheel_dof, None, 0.0, None, 0.0)],
                                        zero=3 * nq + model.nsensordata)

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
        if self.direct:
            return values[self.body_dofs]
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
        """The OBSERVATIONS (each an array over the stations, or a 0-d array of the one station of a body
        in heave alone), then the body's (0-d arrays; none for a body in heave alone)."""
        if self.direct:
            return self._direct_observations(qvel, sensordata)
        return self.observations_of(np.concatenate((qpos, qvel, qacc, sensordata, self._constants)))

    def _direct_observations(self, qvel, sensordata) -> collections.OrderedDict:
        """A body in heave alone's OBSERVATIONS: arrays or memoryviews of MuJoCo's (``reader``), the same
        numbers either way (a memoryview reads a Python float, an array a float64: IEEE doubles)."""
        deflection, rate, body_acc, wheel_acc = self._sensors
        g = self.gravity
        values = (sensordata[deflection], sensordata[rate], sensordata[body_acc] - g, qvel[self._body],
                  sensordata[wheel_acc] - g, qvel[self._wheel])
        return collections.OrderedDict(zip(_OBSERVATION_NAMES, [np.array(v) for v in values]))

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

    def observation_table(self, sources: np.ndarray) -> np.ndarray:
        """``observations`` of many copies at once, one row each, the values in ``sim.envs``' frame order (every
        OBSERVATIONS entry at every station, then the body's): ``sources`` rows of (qpos, qvel, qacc,
        sensordata, 0, 1) of one copy each. A body in heave alone's entries are its sensors' less
        gravity or copied (x - 0.0 + 0.0: the same numbers, a -0.0 read as 0.0)."""
        return self._evaluate(sources, self._obs_gather)

    def corner_observations(self, qpos, qvel, qacc, sensordata) -> dict:
        """``observations``' first entries, the quarter bus's OBSERVATIONS alone (each an array over
        the corners), the same numbers: all that a decoupled controller reads (``controllers.decoupled``)."""
        return self.corner_observations_of(np.concatenate((qpos, qvel, qacc, sensordata, self._constants)))

    def corner_observations_of(self, source: np.ndarray) -> dict:
        """``corner_observations`` from their source (as ``observations_of``)."""
        return dict(zip(OBSERVATIONS, self._evaluate(source, self._corner_gather).reshape(6, self.n)))

    def trace_row(self, time: float, qpos, qvel, qacc, forces_n, sensordata=None):
        """One row of ``sim.suite.trace.columns(vehicle)`` (``forces_n``: one per station, or the one
        force of a body in heave alone, whose body acceleration is its accelerometer's, in ``sensordata``)."""
        if self.direct:
            return (time, qpos[self._road], qvel[self._road], qpos[self._body], qvel[self._body], qpos[self._wheel],
                    qvel[self._wheel], forces_n, sensordata[self._sensors[2]] - self.gravity)
        return self._evaluate(np.concatenate((qpos, qvel, qacc, forces_n, (time, 0.0, 1.0))), self._row_gather)

    def trace_arrays(self, data) -> tuple:
        """The arrays of ``data`` a trace row's source begins with (``trace_rows``), then come the
        forces and the time: qpos, qvel, qacc; for a body in heave alone qpos, qvel, sensordata."""
        return (data.qpos, data.qvel, data.sensordata if self.direct else data.qacc)

    def trace_rows(self, sources: np.ndarray) -> np.ndarray:
        """``trace_row`` of every row of ``sources`` at once, each row ``trace_arrays``, the forces, the
        time, 0, 1 (``trace_source_width`` columns): the same numbers."""
        if self.direct:
            rows = sources[:, self._direct_row]
            rows[:, -1] -= self.gravity
            return rows
        return self._evaluate(sources, self._row_gather)

    def reader(self, data):
        """A function of no arguments that returns ``observations`` of ``data`` now (for a loop; valid
        while ``data`` lives): a pitching body's reads through one ``ObservationSource``."""
        if self.direct:  # memoryviews: a number each, several times cheaper than an array's
            qvel, sensordata = memoryview(data.qvel), memoryview(data.sensordata)
            return lambda: self._direct_observations(qvel, sensordata)
        source = ObservationSource(data)
        return lambda: self.observations_of(source.refresh())

    def drive_road(self, road, time: float, timestep: float, qpos, qvel, ctrl) -> None:
        """Puts every road plate on its station's road: ``drive_road_plates``'s operations, in its
        order, on Python floats, one corner at a time (a few numbers: a numpy call costs more than
        the arithmetic); a body in heave alone calls ``drive_road_plates`` on its one plate. IEEE doubles either way, so the results are the
        same to the last bit (tests/test_bus_suite.py compares the two).

        ``qpos``, ``qvel``, ``ctrl``: MuJoCo's arrays, or memoryviews of them (``memoryviews``),
        which read and write one number several times cheaper than an array does.
        """
        if self.direct:  # the one station's ``Road`` (``at``, not a track's ``values``)
            drive_road_plates(road, time, timestep, qpos, qvel, ctrl, *self._plates[0])
            return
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
    """(qpos, qvel, qacc, sensordata, 0, 1) of one MjData in one buffer, what ``StationLayout.observations_of``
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


