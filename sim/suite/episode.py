"""One episode of any vehicle: a controller drives a task's environment, the trace is recorded.

``run_episode`` steps the dm_control ``Environment`` of ``sim.suite.tasks.load`` for the quarter,
half and full bus; the lean loop that gives the same episode bit for bit is
``sim.suite.fast_episode``'s, for every vehicle. The bus
runs each registered controller per station (``controllers.decoupled``) or a whole-vehicle one
(``controllers.coupled``); its result is a ``BusEpisodeResult`` with metrics by station and body.
The quarter bus runs the whole-vehicle ones too, built for its one station
(``build_controller``, ``controllers.one_station``): its loop is unchanged.
"""

from __future__ import annotations

import functools
import time

import numpy as np
from dataclasses import dataclass, field

from dm_control.rl.control import PhysicsError

import controllers
from controllers import coupled
from controllers.base import Controller
from controllers.decoupled import Decoupled, check_per_corner
from models import bus as mb
from models.vehicle import from_bus, from_plant
from sim.analysis import metrics as metrics_module
from sim.config import Config, blame_option
from sim.errors import ConfigError, DivergenceError, UserError
from sim.suite.tasks import load
from sim.suite.vehicles import bus_parameters
from sim.suite.trace import Trace


@dataclass
class EpisodeResult:
    """What an episode produced.

    Attributes:
        controller: the controller's registered name.
        road: the task name (step, bump).
        trace: rows recorded up to the end, or up to the divergence.
        metrics: every metric of ``sim.analysis.metrics.METRICS`` (empty when failed).
        status: "ok", or "failed" when the run diverged.
        message: why it failed (empty when ok).
        wall_time_s: seconds spent in the control loop.
        loop: which loop ran it, and why not the compiled one (``sim.suite.fast_episode``); empty: not said.
    """

    controller: str
    road: str
    trace: Trace
    metrics: dict = field(default_factory=dict)
    status: str = "ok"
    message: str = ""
    wall_time_s: float = 0.0
    loop: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "ok"


class ControllerError(RuntimeError):
    """A controller raised, or returned something that is not one force."""


def call_controller(controller: Controller, observation):
    """Calls ``controller``; an exception of its own or a malformed force fails the episode.

    A user's controller that raises must not take the other runs down with it
    (``--ctrl all``, sweeps): the episode is recorded as failed, with the reason.
    """
    try:
        force = controller(observation)
    except Exception as error:
        text = " ".join(str(error).split())  # a message of several lines stays one line
        raise ControllerError(f"controller raised {type(error).__name__}: {text}") from error
    except SystemExit as stop:  # ending the program is not a controller's call: the run fails
        raise ControllerError(f"controller called sys.exit({stop.code!r})") from None
    if type(force) is not float and not _one_real_number(force):  # the common case costs nothing more
        shown = repr(force) if len(repr(force)) <= 60 else f"{repr(force)[:60]}..."
        raise ControllerError(f"controller returned {shown}; the force in N must be one real number")
    return force


def _one_real_number(force) -> bool:
    """An int, a float, a numpy real scalar or a one-element real array: not a bool, text, a dict,
    an object, a complex number or an integer beyond float64."""
    if isinstance(force, (bool, str, bytes)):
        return False
    try:
        array = np.asarray(force)
    except Exception:  # an object whose __array__ raises
        return False
    return array.size == 1 and array.dtype.kind in "iuf"


def check_controller_sections(config: Config) -> None:
    """Every ``controllers.<name>`` of the config names a registered controller (plugins loaded
    first) and holds only parameters it accepts, whether or not that controller runs this time:
    a mistyped key is never written into a run's config.yaml unnoticed.

    Raises:
        ConfigError: naming the --set option or file, the key, and what is allowed.
    """
    from controllers.coupled import COUPLED  # the bus's whole-vehicle controllers, beside the registry's

    known = (*controllers.names(), *COUPLED)
    shipped = _shipped_sections()
    for name, section in config.controllers.items():
        if name not in known:
            error = ConfigError(f"controllers.{name}: unknown controller; choose one of: {', '.join(known)}")
            raise blame_option(error, config.overrides, config.source)
        if section in shipped.get(name, ()):
            continue  # a shipped config's own section (all tested valid): nn's check imports torch
        try:
            cls = COUPLED[name] if name in COUPLED else controllers.controller_class(name)
            cls.params_from_mapping(section, f"controllers.{name}")
        except ConfigError as error:
            raise blame_option(error, config.overrides, config.source) from None


@functools.lru_cache(maxsize=1)
def _shipped_sections() -> dict[str, list]:
    """Each controller's sections in the configs the project ships (configs/*.yaml, resolved)."""
    from sim.config import CONFIG_DIR, load_config

    sections: dict[str, list] = {}
    for path in sorted(CONFIG_DIR.glob("*.yaml")):
        for name, section in load_config(path, []).controllers.items():
            sections.setdefault(name, []).append(section)
    return sections


def check_quarter_bus_controller(name: str) -> None:
    """Refuses (UserError, one line) a name that is neither registered nor whole-vehicle, listing the
    quarter bus's controllers."""
    if name not in controllers.names() and not coupled.is_coupled(name):
        raise UserError(f"unknown controller {name!r}; choose one of: "
                        f"{', '.join(coupled.vehicle_controller_names('quarter_bus'))}")


def build_controller(config: Config, name: str) -> Controller:
    """Builds the quarter bus's controller ``name`` from ``config`` (its parameters, period and force
    limit): a registered one, or a whole-vehicle one of ``controllers.coupled`` built for the one-station
    vehicle of ``config.plant`` (``controllers.one_station``)."""
    check_quarter_bus_controller(name)
    period, limit = config.simulation.control_period_s, config.actuator.force_limit_n
    try:
        if coupled.is_coupled(name):
            from controllers.one_station import OneStation

            return OneStation(coupled.make_coupled(name, from_plant(config.plant), period,
                                                   _params(config, name, coupled.COUPLED[name]), limit))
        cls = controllers.controller_class(name)  # a lazily registered one is imported here
        return controllers.make(name, period, _params(config, name, cls), limit, where=f"controllers.{name}")
    except ConfigError as error:
        raise blame_option(error, config.overrides, config.source) from None


def _params(config: Config, name: str, cls: type):
    """``controllers.<name>`` of the config, with the keys whose null means the config's own value filled in
    (``cls.defaults_from_config``: mpc's and full_mpc's travels and rate limit)."""
    params = config.controllers.get(name)
    from_config = getattr(cls, "defaults_from_config", None)
    if not callable(from_config):
        return params
    params = dict(params or {})
    params.update({key: value for key, value in from_config(config).items() if params.get(key) is None})
    return params


def run_episode(config: Config, controller=None, road: str | None = None, seed: int | None = None,
                vehicle: str | None = None) -> EpisodeResult:
    """Runs ``controller`` on ``road`` for ``config.simulation.duration_s`` through the dm_control Environment.

    Args:
        config: the resolved configuration.
        controller: a Controller (the bus: a ``Decoupled`` or whole-vehicle controller), a registered
            name, or None for ``config.run.controller``.
        road: a task name, or None for ``config.run.road``.
        seed: episode seed, or None for ``config.run.seed``.
        vehicle: quarter_bus, half_bus or full_bus, or None for ``config.run.vehicle``.

    Returns:
        The result (a ``BusEpisodeResult`` on the bus); a diverging run has status "failed" and is
        never given metrics.
    """
    vehicle = vehicle or config.run.vehicle
    road = road or config.run.road
    seed = config.run.seed if seed is None else seed
    if vehicle == "quarter_bus":
        name, controller = resolve_controller(config, controller)
        call = call_controller
    else:
        controller = resolve_bus_controller(config, controller, vehicle)
        name, call = controller.name, call_bus_controller
    env = load(vehicle, road, {"config": config, "random": seed, "record": True})
    controller.reset()
    status, message = "ok", ""
    started, cpu_started = time.perf_counter(), time.process_time()
    try:
        # A diverging controller overflows on its way to inf: that is reported below, once.
        with np.errstate(over="ignore", invalid="ignore"):
            timestep = env.reset()
            while not timestep.last():
                timestep = env.step(call(controller, timestep.observation))
    except (PhysicsError, DivergenceError, FloatingPointError, ControllerError) as error:
        status = "failed"
        message = f"diverged at t={env.physics.data.time:.4f} s: {error}"
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu_started
    trace = env.task.recorder.trace()
    if vehicle != "quarter_bus":
        result = BusEpisodeResult(name, road, trace, status=status, message=message, wall_time_s=wall,
                                  vehicle=vehicle, cpu_time_s=cpu)
        if result.ok:
            attach_bus_metrics(result, config, env.task.road.height_m)
        attach_controller_metrics(result, controller)
        return result
    result = EpisodeResult(name, road, trace, status=status, message=message, wall_time_s=wall)
    if result.ok:
        attach_metrics(result, config.plant, env.task.road.height_m, config.nonlinear.tyre_liftoff)
        attach_stop_metrics(result, config)
    attach_controller_metrics(result, controller)
    return result


def controller_names(config: Config) -> list[str]:
    """``run.controller``, or for 'all' every controller ``run.vehicle`` runs
    (``controllers.coupled.vehicle_controller_names``)."""
    if config.run.controller != "all":
        return [config.run.controller]
    return list(coupled.vehicle_controller_names(config.run.vehicle))


def build_vehicle_controller(config: Config, name: str, vehicle: str | None = None):
    """Controller ``name`` of ``config`` for ``vehicle`` (default ``run.vehicle``): the quarter bus's, or the
    bus's (``build_bus_controller``)."""
    vehicle = vehicle or config.run.vehicle
    return build_controller(config, name) if vehicle == "quarter_bus" else build_bus_controller(config, name, vehicle)


def resolve_controller(config: Config, controller: Controller | str | None) -> tuple[str, Controller]:
    """(name, controller) for a Controller, a registered name, or None (``config.run.controller``)."""
    if controller is None or isinstance(controller, str):
        name = controller or config.run.controller
        return name, build_controller(config, name)
    return getattr(controller, "name", type(controller).__name__), controller


def attach_stop_metrics(result, config: Config) -> None:
    """With ``nonlinear.bump_stops`` on, adds ``stop_hits`` and ``peak_stop_force_n`` (the bus: per corner)."""
    from sim.analysis import nonlinear

    stops = nonlinear.bump_stops(config.nonlinear)
    if stops is None or not result.ok:
        return
    corners = getattr(result, "corners", None)
    if corners is None:
        result.metrics.update(nonlinear.stop_metrics(result.trace.t, result.trace.deflection, stops))
        return
    for corner in corners:
        deflection = result.trace[f"Y1_{corner}"] - result.trace[f"Y2_{corner}"]
        for name, value in nonlinear.stop_metrics(result.trace.t, deflection, stops).items():
            result.metrics[f"{corner}_{name}"] = value


def attach_controller_metrics(result, controller, metrics: bool = True) -> None:
    """Adds a controller's own episode figures (``episode_metrics()``: counts, summed over a bus's corners;
    ``mpc_max_*`` the largest) to the metrics of a finished episode, and its ``episode_message()`` (the mpc's
    failed solves) to the result's message, so that a run with failures never reads as a clean success.
    ``metrics`` False: the message alone (a loop run without its record has no metrics)."""
    controller = getattr(controller, "coupled", controller)  # a whole-vehicle one on the quarter bus (OneStation)
    parts = getattr(controller, "controllers", None) or [controller]  # a Decoupled bus: one per corner
    corners = getattr(controller, "corners", ()) if len(parts) > 1 else ()
    figures, messages = {}, []
    for i, part in enumerate(parts):
        figures_of = getattr(part, "episode_metrics", None)
        if not callable(figures_of):
            continue
        for key, value in figures_of().items():
            figures[key] = max(figures.get(key, value), value) if "_max_" in key else figures.get(key, 0) + value
        text = getattr(part, "episode_message", lambda: "")()
        if text:
            messages.append(f"{corners[i]}: {text}" if corners else text)
    if result.ok and metrics:
        result.metrics.update(figures)
    if messages:
        result.message = "; ".join(filter(None, [result.message, *messages]))


def attach_metrics(result: EpisodeResult, plant, road_height_m: float, tyre_liftoff: bool = False) -> None:
    """Gives a finished episode its metrics, or marks it failed if its trace is not finite."""
    _keep_finite(result, metrics_module.compute(result.trace, road_height_m, plant.k2, plant.c2,
                                                metrics_module.static_tyre_load_n(plant), tyre_liftoff))


def _keep_finite(result: EpisodeResult, values: dict) -> bool:
    """``values`` become the result's metrics, or the result fails if they or its trace are not finite."""
    if not (metrics_module.all_finite(values) and result.trace.all_finite()):
        result.status, result.message = "failed", "diverged: the trace holds non-finite values"
        return False
    result.metrics = values
    return True


@dataclass
class BusEpisodeResult(EpisodeResult):
    """``sim.suite.episode.EpisodeResult`` of a bus: ``trace`` has the bus's columns; metrics of ``sim.analysis.metrics.vehicle_metrics``."""

    vehicle: str = "full_bus"
    cpu_time_s: float = 0.0  # the process's CPU time in the control loop (bench/bench_bus.py)

    @property
    def corners(self) -> tuple[str, ...]:
        return mb.CORNERS[self.vehicle]


def bus_controller_names() -> tuple[str, ...]:
    """The controllers a bus runs: each registered one that runs per corner, then the whole-vehicle ones."""
    return coupled.vehicle_controller_names("full_bus")


def check_bus_controller(name: str) -> None:
    """Refuses (UserError, one line) a controller that is unknown or cannot run per corner."""
    if coupled.is_coupled(name):  # a whole-vehicle controller (controllers/coupled.py)
        return
    if name not in controllers.names():  # the bus's own list, not the quarter bus's
        raise UserError(f"unknown controller {name!r} of the bus; choose one of: {', '.join(bus_controller_names())}")
    check_per_corner(name, controllers.controller_class(name))


def build_bus_controller(config: Config, name: str, vehicle: str | None = None,
                         vectorise: bool | None = None) -> Decoupled | coupled.WholeVehicleController:
    """Controller ``name`` of ``config`` at every corner of ``vehicle`` (``controllers.decoupled``),
    or the whole-vehicle controller ``name`` of ``controllers.coupled`` built for that bus.

    Raises:
        UserError: unknown controller, one that cannot run per corner, or a parameter not allowed.
    """
    vehicle = vehicle or config.run.vehicle
    check_bus_controller(name)
    if coupled.is_coupled(name):
        try:
            return coupled.make_coupled(name, bus_parameters(config, vehicle), config.simulation.control_period_s,
                                        _params(config, name, coupled.COUPLED[name]), config.actuator.force_limit_n)
        except ConfigError as error:
            raise blame_option(error, config.overrides, config.source) from None
    return Decoupled(lambda: build_controller(config, name), mb.CORNERS[vehicle], vectorise, name)


def resolve_bus_controller(config: Config, controller, vehicle: str) -> Decoupled:
    """The ``Decoupled`` or whole-vehicle controller for a Controller of the bus, a registered name, or None."""
    if controller is None or isinstance(controller, str):
        return build_bus_controller(config, controller or config.run.controller, vehicle)
    if not isinstance(controller, (Decoupled, coupled.WholeVehicleController)):
        raise TypeError(f"a bus runs a controllers.decoupled.Decoupled (or a name), got {type(controller).__name__}")
    if controller.corners != mb.CORNERS[vehicle]:
        raise ValueError(f"controller for corners {controller.corners}, the {vehicle} has {mb.CORNERS[vehicle]}")
    return controller


def call_bus_controller(controller: Decoupled, observation) -> np.ndarray:
    """Calls ``controller``; its own exception or a malformed force fails the episode (ControllerError)."""
    try:
        return controller(observation)
    except Exception as error:
        raise ControllerError(f"controller raised {type(error).__name__}: {error}") from error


def attach_bus_metrics(result: BusEpisodeResult, config: Config, road_height_m: float, values=None) -> None:
    """Gives a finished bus episode its metrics, or marks it failed if its trace is not finite.
    ``values``: its figures already computed (``sim.batch.metrics.bus_rows``), else computed here."""
    if values is None:
        params = bus_parameters(config, result.vehicle)
        static = {corner: forces[1] for corner, forces in mb.static_spring_forces_n(params).items()}
        values = metrics_module.vehicle_metrics(result.trace, road_height_m, from_bus(params), static,
                                                tyre_liftoff=config.nonlinear.tyre_liftoff)
        from sim.analysis import seats  # the passengers' ISO 2631-1 figures (docs/ride.md)

        values.update(seats.compute(result.trace, config))
    if _keep_finite(result, values):
        attach_stop_metrics(result, config)
