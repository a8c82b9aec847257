"""dm_control tasks of the quarter bus: the task owns the road, the observations and the reward.

Task variants are small factories with one signature, registered by name in
``TASKS``; ``load`` builds a viewer-free ``control.Environment`` as
``dm_control.suite.load`` does.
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
from sim.config import Config, load_config, resolve_path
from sim.errors import ConfigError, DivergenceError, UserError
from sim.suite.layout import OBSERVATIONS
from sim.suite.physics import Physics
from sim.suite.realism import Realism
from sim.roads.base import BumpRoad, Road, StepRoad, check_reached, check_rise
from sim.suite.trace import TraceRecorder

# The reward is 1 while |Y1 - Y2| is inside the +/-2 % settling band of the road
# height and falls off as a Gaussian, reaching 0.1 at one road height.
_SETTLING_BAND = 0.02


class QuarterBusTask(control.Task):
    """Keep the suspension deflection Y1 - Y2 near R = 0 while the road moves the wheel.

    Args:
        road: the road profile under the tyre.
        force_limit_n: bound on |F|, N, or None for unlimited (the paper's runs).
        random: seed or ``np.random.RandomState``; the episode is the same for the same seed.
        record: keep a ``TraceRecorder`` of every control step in ``self.recorder``.
        realism: actuator dynamics and sensor noise (``sim.suite.realism``), or None for an ideal
            actuator (bounded by ``force_limit_n``) and perfect sensors.
        semi_active: the model's actuator is this semi-active damper (``nonlinear.semi_active``): each
            requested force becomes the nearest coefficient at the current s', and the trace records the
            damper's force -c s'.
    """

    def __init__(self, road: Road, force_limit_n: float | None = None, random=None, record: bool = False,
                 realism: Realism | None = None, preview=None, semi_active: qb.SemiActiveDamper | None = None):
        if not isinstance(random, np.random.RandomState):
            random = np.random.RandomState(random)
        self._random = random
        self.road = road
        self.force_limit_n = force_limit_n
        self.realism = realism
        self.preview = preview  # the road-preview sensor (sim.suite.preview), None when off
        self.semi_active = semi_active
        self.recorder = TraceRecorder(capacity=1) if record else None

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
        if self.realism is not None:
            self.realism.reset()
        if self.preview is not None:
            self.preview.reset()
        if self.recorder is not None:
            self.recorder.clear()

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        limit = math.inf if self.force_limit_n is None else self.force_limit_n
        return specs.BoundedArray(shape=(1,), dtype=np.float64, minimum=np.full(1, -limit),
                                  maximum=np.full(1, limit),
                                  name=qb.ACTIVE_FORCE)

    def before_step(self, action, physics: Physics) -> None:
        force = float(np.asarray(action, dtype=float).reshape(-1)[0])
        if not math.isfinite(force):
            raise DivergenceError(f"controller returned a non-finite force {force!r} at t={physics.data.time:.4f} s")
        if self.realism is not None:
            force = self.realism.actuate(force)
        elif self.force_limit_n is not None:
            force = min(max(force, -self.force_limit_n), self.force_limit_n)
        if self.semi_active is not None:
            force = self.semi_active.coefficient(force, physics.suspension_velocity())
        physics.set_active_force(force)
        if self.recorder is not None:
            physics.drive_road()
            physics.forward()  # so that body_acc is Y1'' with this force applied
            if self.semi_active is not None:  # the damper's force now, -c s'
                force = float(physics.data.actuator_force[physics.model.actuator(qb.ACTIVE_FORCE).id])
            self.recorder.record(physics, force)

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        observation = collections.OrderedDict(
            (name, np.array(getattr(physics, name)(), dtype=np.float64)) for name in OBSERVATIONS
        )
        if self.realism is not None:
            self.realism.observe(observation, self._random)
        if self.preview is not None:
            self.preview.observe(observation, physics.data.time, self._random)
        return observation

    def get_reward(self, physics: Physics) -> float:
        height = max(self.road.height_m, 1e-6)
        band = _SETTLING_BAND * height
        return float(rewards.tolerance(physics.suspension_deflection(), bounds=(-band, band),
                                       margin=height, sigmoid="gaussian", value_at_margin=0.1))


def _environment(config: Config, road: Road, random, record: bool, environment_kwargs,
                 preview=None) -> control.Environment:
    simulation = config.simulation
    try:
        model = qb.compile_model(config.plant, simulation.timestep_s, simulation.integrator,
                                 tyre_liftoff=config.nonlinear.tyre_liftoff,
                                 bump_stops=nonlinear.bump_stops(config.nonlinear),
                                 suspension=nonlinear.suspension_nonlinearity(config.nonlinear),
                                 semi_active=nonlinear.semi_active_damper(config.nonlinear))
    except ValueError as error:  # MuJoCo refuses the values, e.g. a mass below its minimum
        raise ConfigError(f"{config.source}: plant: MuJoCo cannot compile the model with these "
                          f"values: {' '.join(str(error).split())}") from None
    physics = Physics.from_mujoco_model(model)
    task = QuarterBusTask(road, config.actuator.force_limit_n, random=random, record=record,
                          realism=Realism.from_config(config), preview=preview,
                          semi_active=nonlinear.semi_active_damper(config.nonlinear))
    steps = round(simulation.duration_s / simulation.control_period_s)
    if record:
        task.recorder = TraceRecorder(capacity=steps)
    kwargs = dict(environment_kwargs or {})
    # Half a period short of the end, so the episode has exactly `steps` steps
    # whatever the rounding of duration / period.
    kwargs.setdefault("time_limit", (steps - 0.5) * simulation.control_period_s)
    kwargs.setdefault("control_timestep", simulation.control_period_s)
    return control.Environment(physics, task, **kwargs)


def _random_state(random) -> np.random.RandomState:
    return random if isinstance(random, np.random.RandomState) else np.random.RandomState(random)


# Road builders: (config, random state) -> the Road of that task. The quarter bus's tasks
# and the bus's four-post rig (sim.suite.bus_tasks) build their roads here.
def step_road(config: Config, random: np.random.RandomState) -> Road:
    road = config.roads.step
    check_rise(road.rise_time_s, config.simulation.timestep_s, "roads.step.rise_time_s", config.source,
               config.overrides, ("roads.step.rise_time_s",))
    check_reached(road.start_s, config.simulation.duration_s, "roads.step.start_s", "the step", config.source,
                  config.overrides, ("roads.step.start_s",))
    return StepRoad(road.height_m, road.rise_time_s, road.start_s)


def bump_road(config: Config, random: np.random.RandomState) -> Road:
    road = config.roads.bump
    check_rise(road.length_m / road.speed_m_s / 2, config.simulation.timestep_s,
               "roads.bump.length_m / speed_m_s / 2", config.source,  # a (1 - cos) bump rises over half its length
               config.overrides, ("roads.bump.length_m", "roads.bump.speed_m_s"))
    check_reached(road.start_m / road.speed_m_s, config.simulation.duration_s, "roads.bump.start_m / speed_m_s",
                  "the bump", config.source, config.overrides, ("roads.bump.start_m", "roads.bump.speed_m_s"))
    return BumpRoad(road.height_m, road.length_m, road.speed_m_s, road.start_m)


def iso_road(config: Config, random: np.random.RandomState) -> Road:
    from sim.roads.iso8608 import iso_road as generate, road_length_m

    road = config.roads.iso
    driven_m = road.speed_m_s * config.simulation.duration_s
    if road.length_m is not None and driven_m > road.length_m:
        # A given length must hold the drive: past its end the profile would start again, with
        # its fade-in and a jump. Unset (null), the length follows the run (road_length_m).
        raise ConfigError(f"{config.source}: roads.iso.length_m: {road.length_m!r} m is shorter than the "
                          f"distance driven, speed x duration = {driven_m:g} m; make it at least that long, "
                          "or null to follow the run")
    length_m = road_length_m(road.speed_m_s, config.simulation.duration_s, road.fade_in_m, road.n_min_cycles_m,
                             road.length_m)
    return generate(road.road_class, road.speed_m_s, random, length_m, road.waviness,
                    (road.n_min_cycles_m, road.n_max_cycles_m), road.fade_in_m)


def sine_road(config: Config, random: np.random.RandomState) -> Road:
    from sim.roads.profiles import SineRoad

    road = config.roads.sine
    return SineRoad(road.amplitude_m, road.frequency_hz)


def chirp_road(config: Config, random: np.random.RandomState) -> Road:
    from sim.roads.profiles import ChirpRoad

    road = config.roads.chirp
    return ChirpRoad(road.amplitude_m, road.start_hz, road.end_hz, road.sweep_s)


def bumps_road(config: Config, random: np.random.RandomState) -> Road:
    from sim.roads.profiles import BumpsRoad

    road = config.roads.bumps
    check_rise(road.length_m / road.speed_m_s / 2, config.simulation.timestep_s,
               "roads.bumps.length_m / speed_m_s / 2", config.source, config.overrides,
               ("roads.bumps.length_m", "roads.bumps.speed_m_s"))
    starts = tuple(road.start_m + i * road.spacing_m for i in range(road.count))
    # The first bump: a run that meets some of the bumps measures those (a short run of a long
    # sequence is a common, meaningful choice); one that meets none measures level road.
    check_reached(road.start_m / road.speed_m_s, config.simulation.duration_s, "roads.bumps.start_m / speed_m_s",
                  "the first bump", config.source, config.overrides, ("roads.bumps.start_m", "roads.bumps.speed_m_s"))
    return BumpsRoad(starts, (road.height_m,) * road.count, (road.length_m,) * road.count, road.speed_m_s)


def csv_road(config: Config, random: np.random.RandomState) -> Road:
    from sim.roads.profiles import csv_road as read

    road = config.roads.csv
    return read(resolve_path(road.path), road.speed_m_s, road.start_m, config.simulation.duration_s)


ROADS = collections.OrderedDict(step=step_road, bump=bump_road, iso=iso_road, sine=sine_road, chirp=chirp_road,
                                bumps=bumps_road, csv=csv_road)


def _task(name: str, config: Config | None, random, record: bool, environment_kwargs) -> control.Environment:
    config = config or load_config()
    random = _random_state(random)  # the road draws first (iso), then the episode: one stream
    road = ROADS[name](config, random)
    from sim.suite import preview

    return _environment(config, road, random, record, environment_kwargs, preview.for_quarter_bus(config, name, road))


def step(config: Config | None = None, random=None, record: bool = False, environment_kwargs=None):
    """The paper's road step (``roads.step`` of the config)."""
    return _task("step", config, random, record, environment_kwargs)


def bump(config: Config | None = None, random=None, record: bool = False, environment_kwargs=None):
    """A (1 - cos) bump crossed at constant speed (``roads.bump`` of the config)."""
    return _task("bump", config, random, record, environment_kwargs)


def iso(config: Config | None = None, random=None, record: bool = False, environment_kwargs=None):
    """An ISO 8608 random road (``roads.iso``); its phases are drawn from ``random`` first."""
    return _task("iso", config, random, record, environment_kwargs)


def sine(config: Config | None = None, random=None, record: bool = False, environment_kwargs=None):
    """A sinusoidal road W = A sin(2 pi f t) (``roads.sine``)."""
    return _task("sine", config, random, record, environment_kwargs)


def chirp(config: Config | None = None, random=None, record: bool = False, environment_kwargs=None):
    """A linear frequency sweep (``roads.chirp``)."""
    return _task("chirp", config, random, record, environment_kwargs)


def bumps(config: Config | None = None, random=None, record: bool = False, environment_kwargs=None):
    """A sequence of equal (1 - cos) bumps (``roads.bumps``)."""
    return _task("bumps", config, random, record, environment_kwargs)


def csv(config: Config | None = None, random=None, record: bool = False, environment_kwargs=None):
    """A measured profile read from a CSV file (``roads.csv``)."""
    return _task("csv", config, random, record, environment_kwargs)


TASKS = collections.OrderedDict(step=step, bump=bump, iso=iso, sine=sine, chirp=chirp, bumps=bumps, csv=csv)


def load(task_name: str, task_kwargs=None, environment_kwargs=None) -> control.Environment:
    """Returns the environment of task ``task_name``, as ``dm_control.suite.load`` does.

    Args:
        task_name: one of ``TASKS`` (step, bump).
        task_kwargs: keyword arguments of the task factory (config, random, record).
        environment_kwargs: keyword arguments of ``control.Environment``.

    Raises:
        UserError: unknown task name (the message lists the choices).
    """
    if task_name not in TASKS:
        raise UserError(f"unknown task {task_name!r}; choose one of: {', '.join(TASKS)}")
    return TASKS[task_name](**dict(task_kwargs or {}), environment_kwargs=environment_kwargs)
