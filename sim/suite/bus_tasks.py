"""dm_control tasks of the half and full bus, and the suite's one door ``load(domain_name, task_name, ...)``.

The vehicles are the domains (``models.bus.VEHICLES``): ``quarter_bus`` has the
tasks of ``sim.suite.tasks``; ``half_bus`` and ``full_bus`` have ``BUS_TASKS``:

- ``step``: the paper's step on both tracks; the rear wheels meet it wheelbase / speed later;
- ``bump``: a (1 - cos) speed hump across the whole width, crossed at ``roads.bump.speed_m_s``;
- ``pothole``: a (1 - cos) dip under the left track only (``roads.pothole``);
- ``kerb``: a (1 - cos) bump under one track (``roads.kerb``);
- ``rig``: the in-phase four-post rig, the quarter-bus road ``roads.rig.road`` under every wheel at once;
- ``iso``: two ISO 8608 tracks with the coherence of ``roads.iso.coherence_model`` (``sim.roads.two_track``);
- ``csv``: a measured road, one height column per track (``roads.csv``).

As ``dm_control.suite.load``::

    env = sim.suite.load("full_bus", "pothole", task_kwargs={"config": config, "random": 0})

Observations: the quarter bus's (``sim.suite.tasks.OBSERVATIONS``), each an
array over the corners in ``models.bus.CORNERS`` order, then the body's
(``sim.suite.layout.BODY_OBSERVATIONS``; the half bus has no roll). The
action is the active force of every corner, N, in the same order.
"""

from __future__ import annotations

import collections
import dataclasses
import math

import numpy as np
from dm_control.rl import control
from dm_control.utils import rewards
from dm_env import specs

from models import bus as mb
from models import quarter_bus as qb
from sim.analysis import nonlinear
from sim.config import Config, load_config, resolve_path
from sim.errors import ConfigError, DivergenceError, UserError
from sim.roads.base import BumpRoad, check_reached, check_rise
from sim.roads.tracks import LevelRoad, VehicleRoad, csv_tracks, rig_road, track_road
from sim.suite import tasks as quarter_tasks
from sim.suite.layout import body_observation_names
from sim.suite.physics import Physics
from sim.suite.realism import Realism
from sim.suite.tasks import OBSERVATIONS
from sim.suite.trace import TraceRecorder, bus_columns

BUS_VEHICLES = tuple(mb.CORNERS)
_SETTLING_BAND = 0.02  # as the quarter bus's reward: the +/-2 % band of the road height


def bus_parameters(config: Config, vehicle: str | None = None) -> mb.BusParameters:
    """The ``models.bus.BusParameters`` of ``config``'s ``bus`` section for ``vehicle`` (default run.vehicle).

    The half bus is the left half of the configured bus: mass and inertias / 2,
    its wheels in one plane. A corner's null Table 1 value is ``plant``'s.

    Raises:
        ConfigError: naming the config and the key (the vehicle is not a bus, or a value is not allowed).
    """
    vehicle = vehicle or config.run.vehicle
    if vehicle not in mb.CORNERS:
        raise ConfigError(f"{config.source}: run.vehicle: {vehicle!r} is not a bus; choose one of "
                          f"{', '.join(mb.CORNERS)}")
    bus, plant = config.bus, config.plant
    corners = mb.CORNERS[vehicle]
    share = len(corners) / 4
    stations = {}
    for corner in corners:
        overrides = getattr(bus.corners, corner)
        stations[corner] = mb.CornerParameters(**{
            key: getattr(plant, key) if getattr(overrides, key) is None else getattr(overrides, key)
            for key in ("m2", "k1", "c1", "k2", "c2")})
    try:
        params = mb.BusParameters(vehicle=vehicle, mass_kg=bus.mass_kg * share,
                                  pitch_inertia_kg_m2=bus.pitch_inertia_kg_m2 * share,
                                  roll_inertia_kg_m2=bus.roll_inertia_kg_m2 * share,
                                  yaw_inertia_kg_m2=bus.yaw_inertia_kg_m2 * share, wheelbase_m=bus.wheelbase_m,
                                  track_m=bus.track_m, cg_x_m=bus.cg_x_m, cg_y_m=bus.cg_y_m, corners=stations)
    except ValueError as error:
        raise ConfigError(f"{config.source}: bus: {error} (run.vehicle {vehicle})") from None
    _check_static_loads(config, params)
    return params


def _check_static_loads(config: Config, params: mb.BusParameters) -> None:
    """Every corner carries the body at rest: a centre of mass far towards one corner (inside the
    wheelbase and track, the config's own check) leaves the diagonal one a load <= 0 on four
    springs, the body hanging from that wheel and its tyre pulling on the road. Such a rest state
    is no bus at all (with ``nonlinear.tyre_liftoff`` it could not even be one), so it is refused."""
    from sim.config import origin

    for corner, (suspension, tyre) in mb.static_spring_forces_n(params).items():
        if not suspension > 0:
            where = origin(config.source, config.overrides, ("bus.cg_x_m", "bus.cg_y_m", "bus.wheelbase_m", "bus.track_m"))
            raise ConfigError(f"{where}: bus.cg_x_m, bus.cg_y_m: ({config.bus.cg_x_m:g}, {config.bus.cg_y_m:g}) m "
                              f"leave corner {corner} a static load of {suspension:.0f} N at rest (its tyre "
                              f"{tyre:.0f} N, < 0 is a tyre in tension): the body would hang from that wheel; "
                              f"allowed: a centre of mass (and stations) that load every corner, > 0 N")


def compile_bus(config: Config, vehicle: str | None = None):
    """The compiled model of ``config``'s bus; MuJoCo's refusals become one ConfigError line."""
    params = bus_parameters(config, vehicle)
    simulation = config.simulation
    try:
        return mb.compile_model(params, simulation.timestep_s, simulation.integrator,
                                tyre_liftoff=config.nonlinear.tyre_liftoff,
                                bump_stops=nonlinear.bump_stops(config.nonlinear),
                                suspension=nonlinear.suspension_nonlinearity(config.nonlinear),
                                semi_active=nonlinear.semi_active_damper(config.nonlinear))
    except ValueError as error:
        raise ConfigError(f"{config.source}: bus: MuJoCo cannot compile the model with these values: "
                          f"{' '.join(str(error).split())}") from None


# -- roads -----------------------------------------------------------------------------
def _step_tracks(config: Config, params, random) -> VehicleRoad:
    step = quarter_tasks.step_road(config, random)  # the quarter bus's step, its rise checked
    return track_road(mb.CORNERS[params.vehicle], {"left": step, "right": step}, params.wheelbase_m,
                      config.roads.step.speed_m_s, "step")


def _bump_tracks(config: Config, params, random) -> VehicleRoad:
    hump = quarter_tasks.bump_road(config, random)  # the quarter bus's hump, its rise checked
    return track_road(mb.CORNERS[params.vehicle], {"left": hump, "right": hump}, params.wheelbase_m,
                      config.roads.bump.speed_m_s, "bump")


def _pothole_tracks(config: Config, params, random) -> VehicleRoad:
    road = config.roads.pothole
    check_rise(road.length_m / road.speed_m_s / 2, config.simulation.timestep_s,
               "roads.pothole.length_m / speed_m_s / 2", config.source,  # a (1 - cos) dip falls over half its length
               config.overrides, ("roads.pothole.length_m", "roads.pothole.speed_m_s"))
    check_reached(road.start_m / road.speed_m_s, config.simulation.duration_s, "roads.pothole.start_m / speed_m_s",
                  "the pothole", config.source, config.overrides, ("roads.pothole.start_m", "roads.pothole.speed_m_s"))
    dip = BumpRoad(-road.depth_m, road.length_m, road.speed_m_s, road.start_m)
    return track_road(mb.CORNERS[params.vehicle], {"left": dip, "right": LevelRoad()}, params.wheelbase_m,
                      road.speed_m_s, "pothole")


def _kerb_tracks(config: Config, params, random) -> VehicleRoad:
    road = config.roads.kerb
    corners = mb.CORNERS[params.vehicle]
    if road.side == "right" and "fr" not in corners:
        raise ConfigError(f"{config.source}: roads.kerb.side: 'right' must be left for the {params.vehicle} "
                          "(the half bus stands on the left track only)")
    check_rise(road.length_m / road.speed_m_s / 2, config.simulation.timestep_s,
               "roads.kerb.length_m / speed_m_s / 2", config.source, config.overrides,
               ("roads.kerb.length_m", "roads.kerb.speed_m_s"))
    check_reached(road.start_m / road.speed_m_s, config.simulation.duration_s, "roads.kerb.start_m / speed_m_s",
                  "the kerb", config.source, config.overrides, ("roads.kerb.start_m", "roads.kerb.speed_m_s"))
    kerb = BumpRoad(road.height_m, road.length_m, road.speed_m_s, road.start_m)
    other = "left" if road.side == "right" else "right"
    return track_road(corners, {road.side: kerb, other: LevelRoad()}, params.wheelbase_m, road.speed_m_s, "kerb",
                      reference_height_m=kerb.height_m)


def _rig_tracks(config: Config, params, random) -> VehicleRoad:
    name = config.roads.rig.road
    return rig_road(mb.CORNERS[params.vehicle], quarter_tasks.ROADS[name](config, random), "rig")


def _iso_tracks(config: Config, params, random) -> VehicleRoad:
    from sim.roads.iso8608 import road_length_m
    from sim.roads.two_track import two_track_roads

    road = config.roads.iso
    driven_m = road.speed_m_s * config.simulation.duration_s
    if road.length_m is not None and driven_m > road.length_m:  # the quarter bus's rule (sim.suite.tasks.iso_road)
        raise ConfigError(f"{config.source}: roads.iso.length_m: {road.length_m!r} m is shorter than the "
                          f"distance driven, speed x duration = {driven_m:g} m; make it at least that long, "
                          "or null to follow the run")
    length_m = road_length_m(road.speed_m_s, config.simulation.duration_s, road.fade_in_m, road.n_min_cycles_m,
                             road.length_m)
    if params.wheelbase_m >= length_m:
        raise ConfigError(f"{config.source}: bus.wheelbase_m: {params.wheelbase_m!r} m makes the rear wheels' delay "
                          f"({params.wheelbase_m / road.speed_m_s:g} s) longer than the generated profile "
                          f"({length_m:g} m, {length_m / road.speed_m_s:g} s at roads.iso.speed_m_s); "
                          "make roads.iso.length_m longer than the wheelbase")
    separation_m = road.coherence_separation_m if road.coherence_separation_m is not None else params.track_m
    corners = mb.CORNERS[params.vehicle]
    tracks = two_track_roads(road.road_class, road.speed_m_s, random, length_m, road.waviness,
                             (road.n_min_cycles_m, road.n_max_cycles_m), road.fade_in_m, road.coherence_model,
                             separation_m, right="fr" in corners)
    return track_road(corners, tracks, params.wheelbase_m, road.speed_m_s, "iso")


def _csv_tracks(config: Config, params, random) -> VehicleRoad:
    road = config.roads.csv
    path = road.two_track_path if params.vehicle == "full_bus" else road.path
    return csv_tracks(resolve_path(path), mb.CORNERS[params.vehicle], road.speed_m_s, road.start_m,
                      params.wheelbase_m, config.simulation.duration_s)


ROADS = collections.OrderedDict(step=_step_tracks, bump=_bump_tracks, pothole=_pothole_tracks, kerb=_kerb_tracks,
                                rig=_rig_tracks, iso=_iso_tracks, csv=_csv_tracks)


def vehicle_road(config: Config, task_name: str, vehicle: str | None = None, random=None) -> VehicleRoad:
    """The road of bus task ``task_name`` (no model is built: the CLI checks a road before any work).

    Raises:
        UserError: unknown task, or the road's file or values are not allowed (one line).
    """
    if task_name not in ROADS:
        raise UserError(f"unknown task {task_name!r} of the {vehicle or config.run.vehicle}; "
                        f"choose one of: {', '.join(ROADS)}")
    return ROADS[task_name](config, bus_parameters(config, vehicle), _random_state(random))


def _random_state(random) -> np.random.RandomState:
    return random if isinstance(random, np.random.RandomState) else np.random.RandomState(random)


# -- the task --------------------------------------------------------------------------
class BusTask(control.Task):
    """Keep every corner's suspension deflection Y1_c - Y2_c near 0 while the roads move the wheels.

    Args:
        road: a ``sim.roads.tracks.VehicleRoad`` for the vehicle's corners.
        force_limit_n: bound on each |F_c|, N, or None for unlimited.
        random: seed or ``np.random.RandomState``; the same seed gives the same episode.
        record: keep a ``sim.suite.trace.TraceRecorder`` of every control step in ``self.recorder``.
        realism: one ``sim.suite.realism.Realism`` per corner (actuator dynamics, sensor noise), or None.
        semi_active: every corner's actuator is this semi-active damper (``sim.suite.tasks.QuarterBusTask``).
    """

    def __init__(self, road: VehicleRoad, force_limit_n: float | None = None, random=None, record: bool = False,
                 realism: list[Realism] | None = None, preview=None,
                 semi_active: qb.SemiActiveDamper | None = None):
        self._random = _random_state(random)
        self.road = road
        self.corners = tuple(road.corners)
        self.force_limit_n = force_limit_n
        self.realism = realism
        self.preview = preview  # the road-preview sensors (sim.suite.preview), None when off
        self.semi_active = semi_active
        self.recorder = TraceRecorder(1, bus_columns(self.corners)) if record else None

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
        n = len(self.corners)
        limit = math.inf if self.force_limit_n is None else self.force_limit_n
        return specs.BoundedArray(shape=(n,), dtype=np.float64, minimum=np.full(n, -limit),
                                  maximum=np.full(n, limit), name=qb.ACTIVE_FORCE)

    def before_step(self, action, physics: Physics) -> None:
        forces = actuate(action, self.corners, self.force_limit_n, self.realism, physics.data.time)
        if self.semi_active is not None:
            forces = self.semi_active.coefficient(forces, physics.suspension_velocity())
        physics.set_active_force(forces)
        if self.recorder is not None:
            physics.drive_road()
            physics.forward()  # so that the accelerations are those with these forces applied
            if self.semi_active is not None:  # the dampers' forces now, -c s'
                forces = physics.data.actuator_force[physics.layout.force_actuator].copy()
            self.recorder.record(physics, forces)

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        return observe(physics.observations(), self.realism, self._random, self.preview, physics.data.time)

    def get_reward(self, physics: Physics) -> float:
        height = max(self.road.height_m, 1e-6)
        band = _SETTLING_BAND * height
        return float(np.mean(rewards.tolerance(physics.suspension_deflection(), bounds=(-band, band),
                                               margin=height, sigmoid="gaussian", value_at_margin=0.1)))


def actuate(action, corners, force_limit_n, realism, time_s: float) -> list[float]:
    """The forces applied for ``action`` (one per corner), N, a list in corner order: checked, through
    each corner's actuator, bounded. A few floats: Python arithmetic costs less than numpy calls."""
    values = np.asarray(action, dtype=float).reshape(-1).tolist()
    if len(values) != len(corners):
        raise DivergenceError(f"controller returned {len(values)} forces at t={time_s:.4f} s; "
                              f"the bus needs {len(corners)} ({', '.join(corners)})")
    if not math.isfinite(sum(values)):  # finite when every force is (NaN and inf carry through a sum)
        bad = [f"{c}={f!r}" for c, f in zip(corners, values) if not math.isfinite(f)]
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
    """Adds each corner sensor's noise (``sim.suite.realism``), drawn in OBSERVATIONS order, corner by corner,
    then the road preview's scans at ``time_s`` (``sim.suite.preview``) when there is a preview sensor."""
    if realism:
        n = len(realism)
        for name, std in realism[0].noise:
            observation[name] = observation[name] + std * random.standard_normal(n)
    if preview is not None:
        preview.observe(observation, time_s, random)
    return observation


def observation_names(vehicle: str) -> tuple[str, ...]:
    """Every observation key of a bus vehicle, in order."""
    return (*OBSERVATIONS, *body_observation_names(vehicle))


def _environment(config: Config, vehicle: str, road: VehicleRoad, random, record: bool,
                 environment_kwargs, preview=None) -> control.Environment:
    simulation = config.simulation
    physics = Physics.from_mujoco_model(compile_bus(config, vehicle))
    template = Realism.from_config(config)
    realism = None if template is None else [Realism.from_config(config) for _ in road.corners]
    task = BusTask(road, config.actuator.force_limit_n, random=random, record=record, realism=realism,
                   preview=preview, semi_active=nonlinear.semi_active_damper(config.nonlinear))
    steps = round(simulation.duration_s / simulation.control_period_s)
    if record:
        task.recorder = TraceRecorder(steps, bus_columns(road.corners))
    kwargs = dict(environment_kwargs or {})
    # As the quarter bus: half a period short of the end, so the episode has exactly `steps` steps.
    kwargs.setdefault("time_limit", (steps - 0.5) * simulation.control_period_s)
    kwargs.setdefault("control_timestep", simulation.control_period_s)
    return control.Environment(physics, task, **kwargs)


def _bus_task(name: str, doc: str):
    def factory(config: Config | None = None, random=None, record: bool = False, environment_kwargs=None,
                vehicle: str = "full_bus") -> control.Environment:
        config = config or load_config()
        random = _random_state(random)  # the road draws first (rig on iso), then the episode
        road = vehicle_road(config, name, vehicle, random)
        from sim.suite import preview

        sensors = preview.for_bus(config, name, road, config.bus.wheelbase_m)
        return _environment(config, vehicle, road, random, record, environment_kwargs, sensors)

    factory.__name__ = factory.__qualname__ = name
    factory.__doc__ = doc
    return factory


BUS_TASKS = collections.OrderedDict(
    step=_bus_task("step", "The paper's road step under both tracks; the rear wheels wheelbase / speed later."),
    bump=_bus_task("bump", "A (1 - cos) speed hump across the whole width (``roads.bump``)."),
    pothole=_bus_task("pothole", "A (1 - cos) dip under the left track only (``roads.pothole``)."),
    kerb=_bus_task("kerb", "A (1 - cos) bump under one track (``roads.kerb``)."),
    rig=_bus_task("rig", "The in-phase four-post rig: ``roads.rig.road`` under every wheel at once."),
    iso=_bus_task("iso", "Two ISO 8608 tracks with a published coherence (``roads.iso``, ``sim.roads.two_track``)."),
    csv=_bus_task("csv", "A measured road, one height column per track (``roads.csv``)."),
)

DOMAINS = collections.OrderedDict(quarter_bus=quarter_tasks.TASKS, half_bus=BUS_TASKS, full_bus=BUS_TASKS)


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
        raise UserError(f"unknown task {task_name!r} of the {domain_name}; choose one of: {', '.join(tasks)}")
    kwargs = dict(task_kwargs or {})
    if domain_name == "quarter_bus":
        return quarter_tasks.load(task_name, kwargs, environment_kwargs)
    return tasks[task_name](**kwargs, environment_kwargs=environment_kwargs, vehicle=domain_name)


def with_vehicle(config: Config, vehicle: str) -> Config:
    """``config`` with ``run.vehicle`` set (no other check: the task factories check their own)."""
    return config.replace(run=dataclasses.replace(config.run, vehicle=vehicle))
