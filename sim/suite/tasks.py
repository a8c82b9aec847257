"""dm_control tasks of every vehicle, and the suite's one door ``load(domain_name, task_name, ...)``.

The task owns the road, the observations and the reward; one ``VehicleTask`` serves the
quarter, half and full bus. The vehicles are the domains (``DOMAINS``): ``quarter_bus`` has
the tasks of ``TASKS`` (step, bump, iso, sine, chirp, bumps, csv, pothole, kerb); ``half_bus`` and
``full_bus`` those of ``BUS_TASKS``:

- ``step``: the paper's step on both tracks; the rear wheels meet it wheelbase / speed later;
- ``bump``: a (1 - cos) speed hump across the whole width, crossed at ``roads.bump.speed_m_s``;
- ``pothole``: a (1 - cos) dip under the left track only (``roads.pothole``);
- ``kerb``: a (1 - cos) bump under one track (``roads.kerb``);
- ``rig``: the in-phase four-post rig, the quarter-bus road ``roads.rig.road`` under every wheel at once;
- ``iso``: two ISO 8608 tracks with the coherence of ``roads.iso.coherence_model`` (``sim.roads.two_track``);
- ``sine``, ``chirp``: the quarter bus's, under both tracks, laid on the road at ``roads.sine.speed_m_s``
  (``roads.chirp.speed_m_s``): the rear wheels meet them wheelbase / speed later;
- ``csv``: a measured road, one height column per track (``roads.csv``).

As ``dm_control.suite.load``::

    env = sim.suite.load("full_bus", "pothole", task_kwargs={"config": config, "random": 0})

Observations: ``OBSERVATIONS`` per station (a 0-d array on the quarter bus, an array over
the stations in ``models.bus.CORNERS`` order on the bus), then the body's
(``sim.suite.layout.BODY_OBSERVATIONS``; the half bus has no roll, the quarter bus none).
The action is the active force of every station, N, in the same order. Task variants are
small factories with one signature, registered by name.
"""

from __future__ import annotations

import collections
import math

import numpy as np
from dm_control.rl import control
from dm_control.utils import rewards
from dm_env import specs

from models import quarter_bus as qb
from sim.analysis import nonlinear
from sim.config import Config, load_config
from sim.errors import DivergenceError, UserError
from sim.suite.layout import OBSERVATIONS, body_observation_names
from sim.suite.physics import Physics
from sim.suite.realism import Realism
from sim.suite.roads import ROADS, TRACK_ROADS, random_state, vehicle_road
from sim.suite.trace import TraceRecorder, bus_columns
from sim.suite.vehicles import compile_vehicle

# The reward is 1 while |Y1 - Y2| is inside the +/-2 % settling band of the road
# height and falls off as a Gaussian, reaching 0.1 at one road height (the mean over the stations).
_SETTLING_BAND = 0.02


class VehicleTask(control.Task):
    """Keep every station's suspension deflection Y1 - Y2 near R = 0 while the road moves the wheels.

    Args:
        road: the road under the quarter bus's one station (a ``Road``), or a
            ``sim.roads.tracks.VehicleRoad`` of the bus's stations.
        force_limit_n: bound on each |F|, N, or None for unlimited (the paper's runs).
        random: seed or ``np.random.RandomState``; the episode is the same for the same seed.
        record: keep a ``sim.suite.trace.TraceRecorder`` of every control step in ``self.recorder``.
        realism: one ``sim.suite.realism.Realism`` per station (actuator dynamics, sensor noise), or
            None for ideal actuators (bounded by ``force_limit_n``) and perfect sensors.
        preview: the road-preview sensor (``sim.suite.preview``), None when off.
        semi_active: every station's actuator is this semi-active damper (``nonlinear.semi_active``): each
            requested force becomes the nearest coefficient at the current s', and the trace records the
            damper's force -c s'.
    """

    def __init__(self, road, force_limit_n: float | None = None, random=None, record: bool = False,
                 realism: list[Realism] | None = None, preview=None,
                 semi_active: qb.SemiActiveDamper | None = None):
        self._random = random_state(random)
        self.road = road
        self.corners = self.stations = tuple(getattr(road, "corners", ("",)))
        self.force_limit_n = force_limit_n
        self.realism = realism
        self.preview = preview
        self.semi_active = semi_active
        self.recorder = TraceRecorder(1, bus_columns(self.stations)) if record else None

    @property
    def random(self) -> np.random.RandomState:
        return self._random

    def initialize_episode(self, physics: Physics) -> None:
        """Starts at rest on the road, with no force."""
        physics.data.qpos[:] = physics.model.key("rest").qpos
        physics.data.qvel[:] = physics.model.key("rest").qvel
        physics.data.ctrl[:] = 0.0
        physics.data.act[:] = physics.model.key("rest").act  # a semi-active damper's c starts at c_min
        physics.set_road(self.road)
        physics.drive_road()
        for station in self.realism or ():
            station.reset()
        if self.preview is not None:
            self.preview.reset()
        if self.recorder is not None:
            self.recorder.clear()

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        n = len(self.stations)
        limit = math.inf if self.force_limit_n is None else self.force_limit_n
        return specs.BoundedArray(shape=(n,), dtype=np.float64, minimum=np.full(n, -limit),
                                  maximum=np.full(n, limit), name=qb.ACTIVE_FORCE)

    def before_step(self, action, physics: Physics) -> None:
        forces = actuate(action, self.stations, self.force_limit_n, self.realism, physics.data.time)
        if self.semi_active is not None:
            forces = self.semi_active.coefficient(forces, physics.suspension_velocity())
        physics.set_active_force(forces)
        if self.recorder is not None:
            physics.drive_road()
            physics.forward()  # so that the accelerations are those with these forces applied
            if self.semi_active is not None:  # the dampers' forces now, -c s'
                forces = physics.data.actuator_force[physics.layout.force_actuator].copy()
            self.recorder.record(physics, forces[0] if physics.layout.direct else forces)

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        return observe(physics.observations(), self.realism, self._random, self.preview, physics.data.time)

    def get_reward(self, physics: Physics) -> float:
        height = max(self.road.height_m, 1e-6)
        band = _SETTLING_BAND * height
        return float(np.mean(rewards.tolerance(physics.suspension_deflection(), bounds=(-band, band),
                                               margin=height, sigmoid="gaussian", value_at_margin=0.1)))


def actuate(action, stations, force_limit_n, realism, time_s: float) -> list[float]:
    """The forces applied for ``action`` (one per station), N, a list in station order: checked, through
    each station's actuator, bounded. A few floats: Python arithmetic costs less than numpy calls."""
    # one force as a float (the quarter bus's clip gives one): the same number, without three numpy calls
    values = [float(action)] if isinstance(action, float) else np.asarray(action, dtype=float).reshape(-1).tolist()
    if len(values) != len(stations):
        raise DivergenceError(f"controller returned {len(values)} forces at t={time_s:.4f} s; "
                              f"the vehicle needs {len(stations)} ({', '.join(map(repr, stations))})")
    if not math.isfinite(sum(values)):  # finite when every force is (NaN and inf carry through a sum)
        bad = [f"{c}={f!r}" if c else repr(f) for c, f in zip(stations, values) if not math.isfinite(f)]
        if bad:
            raise DivergenceError(f"controller returned a non-finite force {', '.join(bad)} at t={time_s:.4f} s")
    if realism is not None:
        return [station.actuate(force) for station, force in zip(realism, values)]
    if force_limit_n is not None:
        limit = float(force_limit_n)
        return [limit if force > limit else -limit if force < -limit else force for force in values]
    return values


def observe(observation: collections.OrderedDict, realism, random: np.random.RandomState, preview=None,
            time_s: float = 0.0) -> collections.OrderedDict:
    """Adds each station sensor's noise (``sim.suite.realism``), drawn in OBSERVATIONS order, station by
    station, then the road preview's scans at ``time_s`` (``sim.suite.preview``) when there is one."""
    if realism and len(realism) == 1:  # one station: its sensors' 0-d values, the same draws
        realism[0].observe(observation, random)
    elif realism:
        n = len(realism)
        for name, std in realism[0].noise:
            observation[name] = observation[name] + std * random.standard_normal(n)
    if preview is not None:
        preview.observe(observation, time_s, random)
    return observation


def observation_names(vehicle: str) -> tuple[str, ...]:
    """Every observation key of ``vehicle``, in order."""
    return (*OBSERVATIONS, *body_observation_names(vehicle))


def _environment(config: Config, vehicle: str, road, random, record: bool, environment_kwargs,
                 preview=None) -> control.Environment:
    simulation = config.simulation
    physics = Physics.from_mujoco_model(compile_vehicle(config, vehicle))
    stations = tuple(getattr(road, "corners", ("",)))
    realism = None if Realism.from_config(config) is None else [Realism.from_config(config) for _ in stations]
    task = VehicleTask(road, config.actuator.force_limit_n, random=random, record=record, realism=realism,
                       preview=preview, semi_active=nonlinear.semi_active_damper(config.nonlinear))
    steps = round(simulation.duration_s / simulation.control_period_s)
    if record:
        task.recorder = TraceRecorder(steps, bus_columns(stations))
    kwargs = dict(environment_kwargs or {})
    # Half a period short of the end, so the episode has exactly `steps` steps
    # whatever the rounding of duration / period.
    kwargs.setdefault("time_limit", (steps - 0.5) * simulation.control_period_s)
    kwargs.setdefault("control_timestep", simulation.control_period_s)
    return control.Environment(physics, task, **kwargs)


def _road(config: Config, name: str, vehicle: str, random):
    """(road, preview sensor) of task ``name`` on ``vehicle``."""
    from sim.suite import preview

    if vehicle == "quarter_bus":
        road = ROADS[name](config, random)
        return road, preview.for_quarter_bus(config, name, road)
    road = vehicle_road(config, name, vehicle, random)
    return road, preview.for_bus(config, name, road, config.bus.wheelbase_m)


def _task(name: str, doc: str, default_vehicle: str):
    def factory(config: Config | None = None, random=None, record: bool = False, environment_kwargs=None,
                vehicle: str = default_vehicle) -> control.Environment:
        config = config or load_config()
        random = random_state(random)  # the road draws first (iso, rig on iso), then the episode: one stream
        road, sensors = _road(config, name, vehicle, random)
        return _environment(config, vehicle, road, random, record, environment_kwargs, sensors)

    factory.__name__ = factory.__qualname__ = name
    factory.__doc__ = doc
    return factory


_DOCS = {
    "step": "The paper's road step (``roads.step``); on the bus the rear wheels meet it wheelbase / speed later.",
    "bump": "A (1 - cos) bump crossed at constant speed (``roads.bump``), across the bus's whole width.",
    "iso": "An ISO 8608 random road (``roads.iso``), its phases drawn from ``random`` first; two coherent "
           "tracks on the bus (``sim.roads.two_track``).",
    "sine": "A sinusoidal road W = A sin(2 pi f t) (``roads.sine``); on the bus under both tracks, the rear "
            "wheels meeting it wheelbase / speed later.",
    "chirp": "A linear frequency sweep (``roads.chirp``); on the bus as the sine.",
    "bumps": "A sequence of equal (1 - cos) bumps (``roads.bumps``), across the bus's whole width.",
    "csv": "A measured profile read from a CSV file (``roads.csv``; one height column per track on the bus).",
    "pothole": "A (1 - cos) dip under the left track only (``roads.pothole``).",
    "kerb": "A (1 - cos) bump under one track (``roads.kerb``).",
    "rig": "The in-phase four-post rig: ``roads.rig.road`` under every wheel at once.",
}
TASKS = collections.OrderedDict((name, _task(name, _DOCS[name], "quarter_bus")) for name in ROADS)
BUS_TASKS = collections.OrderedDict((name, _task(name, _DOCS[name], "full_bus")) for name in TRACK_ROADS)
DOMAINS = collections.OrderedDict(quarter_bus=TASKS, half_bus=BUS_TASKS, full_bus=BUS_TASKS)


def load(domain_name: str, task_name: str, task_kwargs=None, environment_kwargs=None) -> control.Environment:
    """The environment of ``task_name`` on vehicle ``domain_name``, as ``dm_control.suite.load`` does.

    Args:
        domain_name: a vehicle of ``DOMAINS`` (quarter_bus, half_bus, full_bus).
        task_name: one of the vehicle's tasks.
        task_kwargs: keyword arguments of the task factory (config, random, record).
        environment_kwargs: keyword arguments of ``control.Environment``.

    Raises:
        UserError: unknown vehicle or task (the message lists the choices).
    """
    if domain_name not in DOMAINS:
        raise UserError(f"unknown vehicle {domain_name!r}; choose one of: {', '.join(DOMAINS)}")
    tasks = DOMAINS[domain_name]
    if task_name not in tasks:
        if domain_name == "quarter_bus":  # the quarter bus's own words (sim.load's door)
            raise UserError(f"unknown task {task_name!r}; choose one of: {', '.join(tasks)}")
        raise UserError(f"unknown task {task_name!r} of the {domain_name}; choose one of: {', '.join(tasks)}")
    return tasks[task_name](**dict(task_kwargs or {}), environment_kwargs=environment_kwargs, vehicle=domain_name)


def load_task(task_name: str, task_kwargs=None, environment_kwargs=None) -> control.Environment:
    """``load("quarter_bus", task_name, ...)``: the quarter bus's one-argument door (``sim.load``'s)."""
    return load("quarter_bus", task_name, task_kwargs, environment_kwargs)
