"""Any vehicle's linear plant: the MuJoCo model linearised about rest, or the reference's equations.

``linearise_model`` differences (central, exact for this linear model up to rounding) the
joint accelerations, the observations and the outputs of a compiled vehicle (``models/``:
one body on N wheel stations) in the body's and the wheels' coordinates, in each station's
force F_s and in each road plate's position and velocity (W_s, W_s'). The observations are
read by ``sim.suite.layout.StationLayout.observations``, the reads every controller is given,
so the plant's observations are the controllers' own. ``reference_plant`` writes the same
matrices from ``sim.analysis.reference`` (no MuJoCo): the independent check of the first.

Names are squeezed as ``models.vehicle.Vehicle.column`` squeezes them: the quarter bus's
observations are ``sim.suite.layout.OBSERVATIONS`` and its outputs ``OUTPUTS``, unsuffixed;
N stations suffix each (``suspension_travel_fl``), and a body that pitches adds its own
observations (``sim.suite.layout.BODY_OBSERVATIONS``) and outputs (``Z_acc``, ``pitch_acc``,
``roll_acc``). Units: SI, rad.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from models import quarter_bus as qb
from models.bus import HEAVE_JOINT, PITCH_JOINT, ROLL_JOINT
from models.vehicle import Vehicle
from sim.suite.layout import OBSERVATIONS, StationLayout, body_observation_names, element_name

# Each station's outputs, then the body's (a body that pitches), with their units.
OUTPUTS = ("body_acc", "suspension_travel", "dynamic_tyre_force", "tyre_deflection")
OUTPUT_UNITS = {"body_acc": "m/s^2", "suspension_travel": "m", "dynamic_tyre_force": "N",
                "tyre_deflection": "m"}
BODY_OUTPUTS = {"heave": "Z_acc", "pitch": "pitch_acc", "roll": "roll_acc"}
BODY_OUTPUT_UNITS = {"Z_acc": "m/s^2", "pitch_acc": "rad/s^2", "roll_acc": "rad/s^2"}
_JOINTS = {"heave": HEAVE_JOINT, "pitch": PITCH_JOINT, "roll": ROLL_JOINT}
_STATE_NAMES = {"heave": "Z", "pitch": "pitch", "roll": "roll"}


@dataclasses.dataclass(frozen=True)
class LinearPlant:
    """x' = A x + B_F F + B_r r; observations y = C_y x + D_yF F + D_yr r; outputs likewise.

    x = (q, q'), q = (body dofs, each station's wheel Y2_s): the quarter bus's (Y1, Y2, Y1', Y2');
    F = (F_s) one per station; r = (W_1, W_1', ..., W_m, W_m'), each station's road.

    Attributes:
        a, b_force, b_road: the state equation (n x n, n x m, n x 2m).
        c_obs, d_obs_force, d_obs_road: the observations ``observations`` (rows in that order).
        c_out, d_out_force, d_out_road: the outputs ``outputs`` (rows in that order).
        vehicle: the ``models.vehicle.Vehicle`` (its stations' names and places).
        control_period_s: T, the period the controllers run at, s.
        states: names of x.
        observations, outputs: names of the rows (``Vehicle.column``: unsuffixed for one station).
    """

    a: np.ndarray
    b_force: np.ndarray
    b_road: np.ndarray
    c_obs: np.ndarray
    d_obs_force: np.ndarray
    d_obs_road: np.ndarray
    c_out: np.ndarray
    d_out_force: np.ndarray
    d_out_road: np.ndarray
    vehicle: Vehicle
    control_period_s: float
    states: tuple[str, ...]
    observations: tuple[str, ...]
    outputs: tuple[str, ...]

    def modes(self) -> list[tuple[float, float]]:
        """(natural frequency Hz, damping ratio) of the open-loop (passive) modes, lowest first."""
        return modes_of(self.a)

    def with_seats(self, seats: dict[str, tuple[float, float]]) -> "LinearPlant":
        """The plant with an output ``seat_<name>_acc`` per seat at (x, y) m from the centre of mass:
        Z'' - x theta'' + y phi'' (``sim.analysis.seats``)."""
        rows = {name: i for i, name in enumerate(self.outputs)}
        extra = []
        for x, y in seats.values():
            weights = {"Z_acc": 1.0, "pitch_acc": -x, "roll_acc": y}
            extra.append({k: v for k, v in weights.items() if k in rows})
        combine = lambda m: np.vstack([m, *[sum(w * m[rows[k]] for k, w in e.items()) for e in extra]])  # noqa: E731
        return dataclasses.replace(self, c_out=combine(self.c_out), d_out_force=combine(self.d_out_force),
                                   d_out_road=combine(self.d_out_road),
                                   outputs=self.outputs + tuple(f"seat_{s}_acc" for s in seats))


def output_unit(name: str) -> str:
    """The unit of output ``name`` (a station's, the body's or a seat's)."""
    if name in BODY_OUTPUT_UNITS:
        return BODY_OUTPUT_UNITS[name]
    if name.startswith("seat_"):
        return "m/s^2"
    return next(unit for base, unit in OUTPUT_UNITS.items() if name == base or name.startswith(f"{base}_"))


def row_names(vehicle: Vehicle) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(observations, outputs) of ``vehicle``: per station in station order, then the body's."""
    pitching = len(vehicle.body_dofs) > 1
    body_observations = body_observation_names(vehicle.name) if pitching else ()
    observations = tuple(n for base in OBSERVATIONS for n in vehicle.columns(base)) + tuple(body_observations)
    outputs = tuple(n for base in OUTPUTS for n in vehicle.columns(base))
    return observations, outputs + (tuple(BODY_OUTPUTS[d] for d in vehicle.body_dofs) if pitching else ())


def _state_names(vehicle: Vehicle) -> tuple[str, ...]:
    body = ("Y1",) if len(vehicle.body_dofs) == 1 and len(vehicle.stations) == 1 else \
        tuple(_STATE_NAMES[d] for d in vehicle.body_dofs)
    q = body + vehicle.columns("Y2")
    return q + tuple(f"{name}_dot" for name in q)


def linearise(plant, control_period_s: float = 0.001, timestep_s: float = 0.001,
              integrator: str = "RK4") -> LinearPlant:
    """The quarter bus of ``models/quarter_bus.xml`` with Table 1 ``plant``, linearised (module text)."""
    from models.vehicle import from_plant

    return linearise_model(qb.compile_model(plant, timestep_s, integrator), from_plant(plant), control_period_s)


def linearise_config(config, vehicle: str | None = None) -> LinearPlant:
    """``vehicle`` (default ``run.vehicle``) of ``config`` linearised; the quarter bus as ``linearise``."""
    from sim.suite.vehicles import compile_vehicle, vehicle_of

    simulation = config.simulation
    vehicle = vehicle or config.run.vehicle
    if vehicle == "quarter_bus":
        return linearise(config.plant, simulation.control_period_s, simulation.timestep_s, simulation.integrator)
    return linearise_model(compile_vehicle(config, vehicle), vehicle_of(config, vehicle), simulation.control_period_s)


def linearise_model(model: mujoco.MjModel, vehicle: Vehicle, control_period_s: float) -> LinearPlant:
    """A compiled vehicle linearised about its rest keyframe (module text); ``vehicle`` names its rows."""
    layout = StationLayout(model)
    if layout.stations != vehicle.station_names:
        raise ValueError(f"model stations {layout.stations}, vehicle {vehicle.name!r} has {vehicle.station_names}")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("rest").id)
    dof = lambda joint: int(model.jnt_dofadr[model.joint(joint).id])  # noqa: E731
    stations = layout.stations
    coordinates = [dof(_JOINTS[d]) for d in vehicle.body_dofs] + [dof(element_name(s, qb.WHEEL_JOINT))
                                                                   for s in stations]
    roads = [dof(element_name(s, qb.ROAD_JOINT)) for s in stations]
    forces = [model.actuator(element_name(s, qb.ACTIVE_FORCE)).id for s in stations]
    tyres = [model.tendon(element_name(s, qb.TYRE_TENDON)).id for s in stations]
    k2, c2 = model.tendon_stiffness[tyres], model.tendon_damping[tyres]
    tyre_adr = layout.tyre_deflection_adr
    n, m = len(coordinates), len(stations)
    body_dofs = coordinates[:len(vehicle.body_dofs)] if len(vehicle.body_dofs) > 1 else []

    def evaluate(v: np.ndarray) -> np.ndarray:
        """v = (q, q', F, W, W') -> (q'', observations..., outputs...)."""
        data.qpos[:] = 0.0
        data.qvel[:] = 0.0
        data.ctrl[:] = 0.0
        data.qpos[coordinates], data.qvel[coordinates] = v[:n], v[n:2 * n]
        data.ctrl[forces] = v[2 * n:2 * n + m]
        data.qpos[roads], data.qvel[roads] = v[2 * n + m:2 * n + 2 * m], v[2 * n + 2 * m:]
        mujoco.mj_forward(model, data)
        observed = layout.observations(data.qpos, data.qvel, data.qacc, data.sensordata)
        observations = np.concatenate([np.atleast_1d(value) for value in observed.values()])
        tyre_deflection = np.atleast_1d(data.sensordata[tyre_adr])
        tyre_force = -(k2 * tyre_deflection + c2 * data.ten_velocity[tyres])
        outputs = (np.atleast_1d(observed["body_acceleration"]), np.atleast_1d(observed["suspension_deflection"]),
                   tyre_force, tyre_deflection, data.qacc[body_dofs])
        return np.concatenate([data.qacc[coordinates], observations, *outputs])

    size = 2 * n + 3 * m
    steps = np.array([1e-4] * (2 * n) + [1.0] * m + [1e-4] * (2 * m))
    jacobian = np.column_stack([(evaluate(np.eye(size)[i] * steps[i]) - evaluate(-np.eye(size)[i] * steps[i]))
                                / (2 * steps[i]) for i in range(size)])
    road = [2 * n + m + i + j * m for i in range(m) for j in (0, 1)]  # (W_1, W_1', W_2, ...)
    force = slice(2 * n, 2 * n + m)
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :] = jacobian[:n, :2 * n]
    b_force = np.vstack([np.zeros((n, m)), jacobian[:n, force]])
    b_road = np.vstack([np.zeros((n, 2 * m)), jacobian[:n, road]])
    observations, outputs = row_names(vehicle)
    obs, out = jacobian[n:n + len(observations)], jacobian[n + len(observations):]
    return LinearPlant(a, b_force, b_road, obs[:, :2 * n], obs[:, force], obs[:, road], out[:, :2 * n],
                       out[:, force], out[:, road], vehicle, float(control_period_s), _state_names(vehicle),
                       observations, outputs)


def reference_plant(vehicle: Vehicle, control_period_s: float = 0.001) -> LinearPlant:
    """The plant of ``linearise_model`` written from ``sim.analysis.reference``'s equations, without MuJoCo.

    Every observation and output is a row over (x, F, r): a body point Y1_s = Z - x_s theta + y_s phi
    (``Equations.body_point``), its wheel Y2_s, their rates (rows of x) and accelerations (rows of
    x' = A x + B_F F + B_W W + B_Wd W'); the tyre force k2 (W - Y2) + c2 (W' - Y2').
    """
    from sim.analysis import reference

    eq = reference.equations(vehicle)
    a, b_w, b_wd, b_f = reference.state_matrices(vehicle)
    n, nb, m = len(eq.coordinates), eq.body_coordinates, len(eq.stations)
    b_road = np.zeros((2 * n, 2 * m))
    b_road[:, 0::2], b_road[:, 1::2] = b_w, b_wd
    zero_f, zero_r = np.zeros(m), np.zeros(2 * m)

    def position(q_row):  # a row over q: its value, its rate, its acceleration, each (x row, F row, r row)
        x = np.concatenate([q_row, np.zeros(n)])
        rate = np.concatenate([np.zeros(n), q_row])
        return (x, zero_f, zero_r), (rate, zero_f, zero_r), (q_row @ a[n:], q_row @ b_f[n:], q_row @ b_road[n:])

    rows = {}
    for i, station in enumerate(vehicle.stations):
        wheel = np.zeros(n)
        wheel[nb + i] = 1.0
        body, body_rate, body_acc = position(eq.body_point(i))
        travel, travel_rate, _ = position(eq.body_point(i) - wheel)
        y2, y2_rate, y2_acc = position(wheel)
        road = np.zeros(2 * m)
        road[2 * i] = 1.0
        tyre_rate = np.zeros(2 * m)
        tyre_rate[2 * i + 1] = 1.0
        column = lambda base: vehicle.column(base, station.name)  # noqa: E731
        rows.update({column("suspension_deflection"): travel, column("suspension_velocity"): travel_rate,
                     column("body_acceleration"): body_acc, column("body_velocity"): body_rate,
                     column("wheel_acceleration"): y2_acc, column("wheel_velocity"): y2_rate,
                     column("body_acc"): body_acc, column("suspension_travel"): travel,
                     column("tyre_deflection"): (y2[0], zero_f, -road),
                     column("dynamic_tyre_force"): (-station.k2 * y2[0] - station.c2 * y2_rate[0], zero_f,
                                                    station.k2 * road + station.c2 * tyre_rate)})
    for j, dof in enumerate(vehicle.body_dofs):
        unit = np.zeros(n)
        unit[j] = 1.0
        value, rate, acc = position(unit)
        name = {"heave": "heave", "pitch": "pitch", "roll": "roll"}[dof]
        rows.update({name: value, {"heave": "heave_velocity"}.get(dof, f"{dof}_rate"): rate,
                     f"{name}_acceleration": acc, BODY_OUTPUTS[dof]: acc})
    observations, outputs = row_names(vehicle)
    stack = lambda names, k: np.array([rows[name][k] for name in names])  # noqa: E731
    return LinearPlant(a, b_f, b_road, stack(observations, 0), stack(observations, 1), stack(observations, 2),
                       stack(outputs, 0), stack(outputs, 1), stack(outputs, 2), vehicle, float(control_period_s),
                       _state_names(vehicle), observations, outputs)


def modes_of(a: np.ndarray) -> list[tuple[float, float]]:
    """(natural frequency Hz, damping ratio) of each oscillatory pair of eigenvalues (and real poles)."""
    poles = np.linalg.eigvals(a)
    seen = []
    for pole in sorted(poles, key=abs):
        if pole.imag < -1e-9:
            continue
        wn = abs(pole)
        seen.append((wn / (2 * math.pi), -pole.real / wn if wn > 0 else 1.0))
    return seen


def resonances_hz(plant: LinearPlant) -> dict[str, float]:
    """The body and wheel-hop natural frequencies of the passive quarter bus, Hz (its two oscillatory modes)."""
    pairs = [f for f, zeta in plant.modes() if zeta < 1.0]
    return {"body": pairs[0], "wheel_hop": pairs[-1]}
