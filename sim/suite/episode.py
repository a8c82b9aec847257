"""Runs one episode: a controller drives a task's environment, the trace is recorded."""

from __future__ import annotations

import functools
import time

import numpy as np
from dataclasses import dataclass, field

from dm_control.rl.control import PhysicsError

import controllers
from controllers.base import Controller
from sim.analysis import metrics as metrics_module
from sim.config import Config, blame_option
from sim.errors import ConfigError, DivergenceError
from sim.suite.tasks import load_task as load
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
    """

    controller: str
    road: str
    trace: Trace
    metrics: dict = field(default_factory=dict)
    status: str = "ok"
    message: str = ""
    wall_time_s: float = 0.0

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


def build_controller(config: Config, name: str) -> Controller:
    """Builds controller ``name`` from ``config`` (its parameters, period and force limit)."""
    controllers.controller_class(name)  # unknown names fail here with the list of choices
    try:
        return controllers.make(name, config.simulation.control_period_s, config.controllers.get(name),
                                config.actuator.force_limit_n, where=f"controllers.{name}")
    except ConfigError as error:
        raise blame_option(error, config.overrides, config.source) from None


def run_episode(config: Config, controller: Controller | str | None = None, road: str | None = None,
                seed: int | None = None) -> EpisodeResult:
    """Runs ``controller`` on ``road`` for ``config.simulation.duration_s``.

    Args:
        config: the resolved configuration.
        controller: a Controller, a registered name, or None for ``config.run.controller``.
        road: a task name, or None for ``config.run.road``.
        seed: episode seed, or None for ``config.run.seed``.

    Returns:
        The result; a diverging run has status "failed" and is never given metrics.
    """
    road = road or config.run.road
    seed = config.run.seed if seed is None else seed
    name, controller = resolve_controller(config, controller)
    env = load(road, {"config": config, "random": seed, "record": True})
    controller.reset()
    status, message = "ok", ""
    started = time.perf_counter()
    try:
        # A diverging controller overflows on its way to inf: that is reported below, once.
        with np.errstate(over="ignore", invalid="ignore"):
            timestep = env.reset()
            while not timestep.last():
                timestep = env.step(call_controller(controller, timestep.observation))
    except (PhysicsError, DivergenceError, FloatingPointError, ControllerError) as error:
        status = "failed"
        message = f"diverged at t={env.physics.data.time:.4f} s: {error}"
    wall = time.perf_counter() - started
    trace = env.task.recorder.trace()
    result = EpisodeResult(name, road, trace, status=status, message=message, wall_time_s=wall)
    if result.ok:
        attach_metrics(result, config.plant, env.task.road.height_m, config.nonlinear.tyre_liftoff)
        attach_stop_metrics(result, config)
    return result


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


def attach_metrics(result: EpisodeResult, plant, road_height_m: float, tyre_liftoff: bool = False) -> None:
    """Gives a finished episode its metrics, or marks it failed if its trace is not finite."""
    trace = result.trace
    values = metrics_module.compute(trace, road_height_m, plant.k2, plant.c2,
                                    metrics_module.static_tyre_load_n(plant), tyre_liftoff)
    if not (metrics_module.all_finite(values) and bool(np.all(np.isfinite(trace.to_array())))):
        result.status, result.message = "failed", "diverged: the trace holds non-finite values"
    else:
        result.metrics = values
