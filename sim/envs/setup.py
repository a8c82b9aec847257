"""What the single and the batched Gymnasium environments share: options, roads, plants, reward.

``Setup`` resolves an environment's options once (config, task, period, episode
length, history, reward weights, randomisation) so that ``VehicleEnv`` (one
vehicle, through ``sim.envs.steppers``) and ``BatchedVehicleEnv``
(N copies in one MjModel, ``sim.envs.vector``) draw the same road and plant from
the same seed and compute the same observation and reward. docs/rl.md has the
spaces, units and the reward.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import pathlib
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from models.quarter_bus import write_plant  # noqa: F401  (sim.envs' door to it: steppers, vector)
from sim.config import Config, PlantConfig, RewardConfig, check_quarter_bus, load_config
from sim.errors import ConfigError, UserError
from sim.envs.roads import RANDOM_ISO_SPEEDS_M_S, episode_road, random_iso_length_m
from sim.roads.base import Road
from sim.suite.tasks import DOMAINS, OBSERVATIONS, body_observation_names

# The tasks with an environment id, per vehicle: the suite's roads of that vehicle and "random"
# (training: ``sim.envs.roads``). Gymnasium ids are <vehicle>/<Name>-v0 (``sim.envs.ENV_IDS``).
VEHICLE_TASKS = {vehicle: (*tasks, "random") for vehicle, tasks in DOMAINS.items()}
REWARD_TERMS = ("comfort", "travel", "tyre", "force")
PLANT_PARAMETERS = ("m1", "m2", "k1", "k2", "c1", "c2")
_SPEC_KINDS = ("uniform", "normal", "values")
PLANT_UNITS = dict(m1="kg", m2="kg", k1="N/m", k2="N/m", c1="N s/m", c2="N s/m")
# A normal draw is unbounded: a spec is refused when its mean minus this many standard deviations
# gives a non-physical parameter (one draw in 3.5 million falls below; such a draw is refused at reset).
NORMAL_SIGMAS = 5.0
# MuJoCo refuses a moving body lighter than mjMINVAL (1e-15 kg); a mass must be above it.
_MIN_MASS_KG = 1e-15
# A state beyond this (m, m/s) is a divergence: the episode terminates (as sim.batch's bound).
DIVERGED_LIMIT = 1e6
# Fixed scales of the observations (SI units) for a policy network: value / scale is O(1) on
# the roads of ``random_road``. Stored with a policy's weights (controllers/rl.py).
OBSERVATION_SCALES = dict(suspension_deflection=0.05, suspension_velocity=0.5, body_acceleration=5.0,
                          body_velocity=0.5, wheel_acceleration=50.0, wheel_velocity=1.0)
_OPTION_NAMES = ("task", "config", "overrides", "episode_s", "control_period_s", "history", "reward_weights",
                 "randomise", "plant", "action")


def _finite_number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def reward_config(base: RewardConfig, weights: Mapping[str, Any] | None) -> RewardConfig:
    """``base`` with ``weights`` (a mapping of REWARD_TERMS and reference keys) laid over it.

    Raises:
        ConfigError: an unknown key, a value that is not a finite number, a negative weight or
            a reference that is not > 0 (one line naming the key and the value).
    """
    if weights is None:
        return base
    if not isinstance(weights, Mapping):
        raise ConfigError(f"reward_weights: {weights!r} must be a mapping of term -> weight, e.g. {{'force': 0.1}}")
    allowed = [f.name for f in dataclasses.fields(RewardConfig)]
    values = {}
    for key, value in weights.items():
        if key not in allowed:
            raise ConfigError(f"reward_weights.{key}: unknown key; allowed: {', '.join(allowed)}")
        if not _finite_number(value):
            raise ConfigError(f"reward_weights.{key}: {value!r} must be a finite number")
        if key.endswith(("_ref_m_s2", "_ref_m", "_ref_n")) and not value > 0:
            raise ConfigError(f"reward_weights.{key}: {value!r} must be > 0")
        if not value >= 0:
            raise ConfigError(f"reward_weights.{key}: {value!r} must be >= 0 (a weight rewards nothing "
                              "by being negative)")
        values[key] = float(value)
    return dataclasses.replace(base, **values)


@dataclasses.dataclass(frozen=True)
class ParameterSpec:
    """How one plant parameter is drawn: ``kind`` uniform [a, b], normal (mean, std) or one of ``values``;
    relative: parameter = base x (1 + draw), else the draw itself."""

    name: str
    kind: str
    args: tuple[float, ...]
    relative: bool = True

    def draw(self, base: float, random: np.random.RandomState) -> float:
        if self.kind == "uniform":
            value = random.uniform(*self.args)
        elif self.kind == "normal":
            value = random.normal(*self.args)
        else:
            value = self.args[random.randint(len(self.args))]
        return base * (1.0 + value) if self.relative else float(value)

    def extremes(self, base: float) -> tuple[float, float]:
        """The least and the greatest value it draws from ``base`` (a normal's: mean -/+ NORMAL_SIGMAS std)."""
        if self.kind == "normal":
            low, high = self.args[0] - NORMAL_SIGMAS * self.args[1], self.args[0] + NORMAL_SIGMAS * self.args[1]
        else:
            low, high = min(self.args), max(self.args)
        with np.errstate(over="ignore"):
            return tuple(float(base * (1.0 + np.float64(v))) if self.relative else float(v) for v in (low, high))


def parse_randomise(spec: Mapping[str, Any] | None, where: str = "randomise") -> tuple[ParameterSpec, ...]:
    """Reads a domain-randomisation spec in the words of a sweep file's plant group (docs/batch.md)::

        {"m1": {"uniform": [-0.2, 0.4]}, "c1": {"normal": [0.0, 0.1]}, "k2": {"values": [4e5, 6e5], "relative": False}}

    Relative by default: m1 = base m1 x (1 + draw). Every episode draws every parameter, in
    PLANT_PARAMETERS order, from the episode's random state after its road.

    Raises:
        ConfigError: an unknown parameter or kind, a malformed range (one line naming the key).
    """
    if spec is None:
        return ()
    if not isinstance(spec, Mapping):
        raise ConfigError(f"{where}: {spec!r} must be a mapping of plant parameter -> {{uniform: [a, b]}}")
    out = []
    for name in spec:
        if name not in PLANT_PARAMETERS:
            raise ConfigError(f"{where}.{name}: unknown plant parameter; allowed: {', '.join(PLANT_PARAMETERS)}")
    for name in PLANT_PARAMETERS:
        if name not in spec:
            continue
        entry, key = spec[name], f"{where}.{name}"
        if not isinstance(entry, Mapping):
            raise ConfigError(f"{key}: {entry!r} must be a mapping, e.g. {{uniform: [-0.2, 0.2]}}")
        unknown = [k for k in entry if k not in (*_SPEC_KINDS, "relative")]
        kinds = [k for k in entry if k in _SPEC_KINDS]
        if unknown or len(kinds) != 1:
            raise ConfigError(f"{key}: {dict(entry)!r} must hold exactly one of {', '.join(_SPEC_KINDS)} "
                              "(and optionally relative: true|false)")
        kind, relative = kinds[0], entry.get("relative", True)
        if not isinstance(relative, bool):
            raise ConfigError(f"{key}.relative: {relative!r} must be true or false")
        args = entry[kind]
        if (not isinstance(args, Sequence) or isinstance(args, str)
                or not all(_finite_number(a) for a in args) or not args):
            raise ConfigError(f"{key}.{kind}: {args!r} must be a list of finite numbers")
        args = tuple(float(a) for a in args)
        if kind == "uniform" and not (len(args) == 2 and args[0] <= args[1]):
            raise ConfigError(f"{key}.uniform: {list(args)!r} must be [low, high] with low <= high")
        if kind == "normal" and not (len(args) == 2 and args[1] >= 0):
            raise ConfigError(f"{key}.normal: {list(args)!r} must be [mean, std] with std >= 0")
        lowest = {"uniform": args[0], "values": min(args), "normal": args[0] - NORMAL_SIGMAS * args[-1]}[kind]
        tail = f"; mean - {NORMAL_SIGMAS:g} std = {lowest:g}" if kind == "normal" else ""
        if relative and lowest <= -1:
            raise ConfigError(f"{key}.{kind}: {list(args)!r} would make {name} <= 0 (relative: base x (1 + value)"
                              f"{tail}): a non-physical plant")
        if not relative and lowest <= 0:
            raise ConfigError(f"{key}.{kind}: {list(args)!r} must be > 0 (absolute values{tail}): a non-physical "
                              "plant")
        out.append(ParameterSpec(name, kind, args, relative))
    return tuple(out)


def physical(name: str, value: float) -> bool:
    """Whether ``value`` is a physical plant parameter ``name``: finite and > 0 (a mass above MuJoCo's least)."""
    return math.isfinite(value) and value > (_MIN_MASS_KG if name.startswith("m") else 0.0)


def check_randomised_plant(specs: Sequence[ParameterSpec], base: PlantConfig, where: str = "randomise") -> None:
    """Refuses a spec that can draw a non-physical plant from ``base`` (overflow to inf, a mass below MuJoCo's
    least), before any episode: ``ConfigError`` naming the key, the range and the values it reaches."""
    for spec in specs:
        low, high = spec.extremes(getattr(base, spec.name))
        for value in (low, high):
            if not physical(spec.name, value):
                basis = f"base {getattr(base, spec.name):g} x (1 + value)" if spec.relative else "absolute values"
                raise ConfigError(f"{where}.{spec.name}.{spec.kind}: {list(spec.args)!r} ({basis}) reaches "
                                  f"{spec.name} = {value:g} {PLANT_UNITS[spec.name]}: a non-physical plant; each "
                                  f"value must be a finite number > {_MIN_MASS_KG if spec.name[0] == 'm' else 0:g}")


class Setup:
    """The resolved options of an environment (see ``sim.envs`` for what each means).

    Raises:
        UserError / ConfigError: an unknown task or option, or a value that is not allowed
            (one line naming it).
    """

    def __init__(self, task: str = "step", config: Config | str | pathlib.Path | None = None,
                 overrides: Sequence[str] = (), episode_s: float | None = None,
                 control_period_s: float | None = None, history: int | None = None,
                 reward_weights: Mapping[str, Any] | None = None, randomise: Mapping[str, Any] | None = None,
                 plant: Mapping[str, float] | None = None, vehicle: str = "quarter_bus", action: str = "stations"):
        if vehicle not in VEHICLE_TASKS:
            raise UserError(f"unknown vehicle {vehicle!r}; choose one of: {', '.join(VEHICLE_TASKS)}")
        if task not in VEHICLE_TASKS[vehicle]:
            raise UserError(f"unknown task {task!r}" + ("" if vehicle == "quarter_bus" else f" of the {vehicle}")
                            + f"; choose one of: {', '.join(VEHICLE_TASKS[vehicle])}")
        if isinstance(config, Config):
            if overrides:
                raise UserError("overrides: give --set strings with a config path, not with a Config object")
        else:
            config = load_config(config, list(overrides))
        if vehicle == "quarter_bus":
            check_quarter_bus(config, "sim.envs")
        elif randomise is not None or plant is not None:
            raise UserError(f"{'randomise' if randomise is not None else 'plant'}: the {vehicle}'s environments take "
                            "their plant from the config's bus section (overrides=['bus.mass_kg=...']); randomise "
                            "and plant are the quarter bus's options")
        else:  # its own name in run.vehicle, so that every reader of the config builds this vehicle
            config = config.replace(run=dataclasses.replace(config.run, vehicle=vehicle))
        self.task, self.vehicle = task, vehicle
        rl = config.rl
        simulation = config.simulation
        period = rl.control_period_s if control_period_s is None else control_period_s
        if not (_finite_number(period) and period > 0):
            raise UserError(f"control_period_s: {period!r} must be a finite number > 0")
        substeps = period / simulation.timestep_s
        if round(substeps) < 1 or abs(substeps - round(substeps)) > 1e-9 * substeps:
            raise ConfigError(f"control_period_s: {period!r} s must be a whole multiple of "
                              f"simulation.timestep_s ({simulation.timestep_s!r} s)")
        if episode_s is None:
            episode_s = simulation.duration_s
        if not (_finite_number(episode_s) and episode_s > 0):
            raise UserError(f"episode_s: {episode_s!r} must be a finite number > 0")
        steps = episode_s / period
        if round(steps) < 1 or abs(steps - round(steps)) > 1e-9 * steps:
            raise UserError(f"episode_s: {episode_s!r} s must be a whole multiple of the policy's period ({period!r} s)")
        check_episode_size(task, config, float(episode_s), float(period))
        history = rl.history if history is None else history
        if isinstance(history, bool) or not isinstance(history, int) or not 1 <= history <= 100:
            raise UserError(f"history: {history!r} must be an integer in 1..100")
        if config.actuator.force_limit_n is None:
            raise ConfigError(f"{config.source}: actuator.force_limit_n: null (unlimited); the environments scale "
                              "the action in [-1, 1] to the force limit, so they need one (e.g. 20000)")
        base_plant = config.plant
        if plant is not None:
            if not isinstance(plant, Mapping):
                raise UserError(f"plant: {plant!r} must be a mapping of {', '.join(PLANT_PARAMETERS)} -> value")
            for key, value in plant.items():
                if key not in PLANT_PARAMETERS:
                    raise UserError(f"plant.{key}: unknown plant parameter; allowed: {', '.join(PLANT_PARAMETERS)}")
                if not (_finite_number(value) and physical(key, float(value))):
                    least = f"{_MIN_MASS_KG:g} kg, MuJoCo's least mass" if key.startswith("m") else "0"
                    raise UserError(f"plant.{key}: {value!r} must be a finite number > {least}")
            base_plant = dataclasses.replace(base_plant, **{k: float(v) for k, v in plant.items()})
        self.reward = reward_config(rl.reward, reward_weights)
        self.randomise = parse_randomise(randomise)
        check_randomised_plant(self.randomise, base_plant)
        self.nonlinear = nonlinear_options(config)
        if self.nonlinear and (self.randomise or plant is not None):
            raise ConfigError(f"{config.source}: nonlinear.{self.nonlinear[0]} is on: the environments write only the "
                              "linear plant's values into a compiled model, so randomise and plant need the linear "
                              "plant (nonlinear.* false)")
        self.period_s = float(period)
        self.substeps = int(round(substeps))
        self.episode_s = float(episode_s)
        self.steps = int(round(steps))
        self.history = history
        self.force_scale_n = float(config.actuator.force_limit_n)
        self.base_plant = base_plant
        # The episode's own config: the policy's period is the suite's control period (the lean
        # loop holds the force over its substeps), and the episode length.
        self.config = config.replace(
            plant=base_plant,
            simulation=dataclasses.replace(simulation, control_period_s=self.period_s, duration_s=self.episode_s))
        if task == "iso":  # the generated road must be long enough for the episode (its own error)
            episode_road("iso", self.config, vehicle, np.random.RandomState(0), self.episode_s)
        # The observation's names: each station sensor at every station (``models.vehicle`` names them:
        # unsuffixed on the quarter bus), then the body's degrees of freedom (none on the quarter bus).
        from sim.suite.vehicles import vehicle_of

        stations = vehicle_of(self.config, vehicle)
        self.stations = stations.station_names
        from sim.envs.actions import ActionMap

        self.actions = ActionMap(action, vehicle, self.config, self.force_scale_n, self.stations)
        self.observation_names = (*(name for base in OBSERVATIONS for name in stations.columns(base)),
                                  *body_observation_names(vehicle))

    # -- one episode's draws ---------------------------------------------------------------
    def draw(self, random: np.random.RandomState) -> tuple[Road, PlantConfig]:
        """The episode's road, then its plant, from ``random`` (``sim.run``'s road for the same seed)."""
        road = episode_road(self.task, self.config, self.vehicle, random, self.episode_s)
        plant = self.base_plant
        if self.randomise:
            values = {p.name: p.draw(getattr(plant, p.name), random) for p in self.randomise}
            for spec in self.randomise:  # only a normal's tail, beyond NORMAL_SIGMAS, can fail here
                if not physical(spec.name, values[spec.name]):
                    raise ConfigError(f"randomise.{spec.name}.{spec.kind}: {list(spec.args)!r} drew {spec.name} = "
                                      f"{values[spec.name]:g} {PLANT_UNITS[spec.name]} for this episode: a "
                                      "non-physical plant; narrow the spread")
            plant = dataclasses.replace(plant, **values)
        return road, plant

    # -- spaces ------------------------------------------------------------------------------
    @property
    def observation_size(self) -> int:
        return len(self.observation_names) * self.history

    def reward_terms(self, body_acc, deflection, tyre_deflection, force):
        """Each weighted term (<= 0) of the reward, for scalars or arrays of the step's end."""
        r = self.reward
        return {
            "comfort": -r.comfort * (body_acc / r.acc_ref_m_s2) ** 2,
            "travel": -r.travel * (deflection / r.travel_ref_m) ** 2,
            "tyre": -r.tyre * (tyre_deflection / r.tyre_ref_m) ** 2,
            "force": -r.force * (force / r.force_ref_n) ** 2,
        }


def nonlinear_options(config: Config) -> list[str]:
    """The ``nonlinear.*`` switches of the config that are on (``sim.config.nonlinear_switches``)."""
    from sim.config import nonlinear_switches

    return nonlinear_switches(config)


def check_episode_size(task: str, config: Config, episode_s: float, period_s: float) -> None:
    """Refuses an episode whose time or road would pass ``sim.limits``' bounds (``LimitError``, a ConfigError
    naming ``episode_s`` with the estimate and the limit), before anything is built."""
    from sim import limits
    from sim.roads.iso8608 import DEFAULT_GRID_M, road_length_m

    simulation = config.simulation
    steps = episode_s / period_s
    physics_steps = episode_s / simulation.timestep_s
    what = f"episode_s: {episode_s!r} s ({steps:,.0f} policy steps of {period_s:g} s)"
    limits.check(what, 0.0, physics_steps * limits.STEP_COST_S)
    iso = config.roads.iso
    if task == "iso":
        length_m = road_length_m(iso.speed_m_s, episode_s, iso.fade_in_m, iso.n_min_cycles_m, iso.length_m)
    elif task == "random":
        length_m = random_iso_length_m(RANDOM_ISO_SPEEDS_M_S[1], config, episode_s)
    else:
        return
    limits.check_count(f"{what}: its ISO road of {length_m:,.0f} m", length_m / DEFAULT_GRID_M,
                       limits.MAX_ROAD_POINTS, "profile points", limits.ROAD_POINT_BYTES)


def check_options(kwargs: Mapping[str, Any]) -> None:
    """Unknown keyword options are one clear error (Gymnasium would raise a bare TypeError)."""
    for key in kwargs:
        if key not in _OPTION_NAMES:
            raise UserError(f"unknown environment option {key!r}; allowed: {', '.join(_OPTION_NAMES)}")
