"""On-line training of the learning controllers (``nn``, ``nn_coupled``) on any vehicle, episode by episode.

What ``python -m sim.train --ctrl nn|nn_coupled --vehicle V`` runs. The controller drives the
vehicle exactly as in control (Fig. 3, learning on line every period) through a sequence of
episodes, one random road each (``random_road``, drawn from one ``RandomState``), and the weights
learnt in one episode carry into the next (``keep_learnt``); the network state is reset between
episodes. Each episode's record is the RMS of the P controller's force F_P = -Kp (Y1 - Y2) (the
networks' training signal), over the episode and every station.

The bus's roads are the quarter bus's (``random_road``) under its tracks: on the half bus under
its one (left) track; on the full bus under both tracks, the left only or the right only (one more
draw per episode, so that the networks meet roll as well as heave and pitch). The rear wheels meet
the road ``wheelbase / speed`` later: the bump's own speed, the step's ``roads.step.speed_m_s``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from sim.config import Config

TRACK_CHOICES = ("both", "left", "right")  # the full bus's, with probabilities 1/2, 1/4, 1/4


def random_road(random):
    """One quarter-bus training road drawn from ``random`` (a numpy RandomState).

    A step (half the draws): height uniform in +/-[0.02, 0.12] m (up or down), rise time uniform in
    [0.01, 0.05] s, start uniform in [0, 0.5] s; else a (1 - cos) bump: height uniform in
    +/-[0.02, 0.12] m (a hump or a hole), length uniform in [1, 5] m, speed uniform in [5, 20] m/s,
    start in [0, 3] m.
    """
    from sim.roads.base import BumpRoad, StepRoad

    sign = 1.0 if random.uniform() < 0.5 else -1.0
    height = sign * random.uniform(0.02, 0.12)
    if random.uniform() < 0.5:
        return StepRoad(height, random.uniform(0.01, 0.05), random.uniform(0.0, 0.5))
    return BumpRoad(height, random.uniform(1.0, 5.0), random.uniform(5.0, 20.0), random.uniform(0.0, 3.0))


def random_vehicle_road(random, config: Config, vehicle: str):
    """One training road of ``vehicle``: ``random_road`` (the quarter bus's), or it under the bus's tracks."""
    road = random_road(random)
    return road if vehicle == "quarter_bus" else under_tracks(random, config, vehicle, road, "training")


def under_tracks(random, config: Config, vehicle: str, road, label: str):
    """``road`` under the bus's tracks: across the width, or (the full bus, one more draw from ``random``)
    under the left or the right track alone (``TRACK_CHOICES``)."""
    from models import bus as mb
    from sim.roads.tracks import LevelRoad, track_road
    from sim.suite.vehicles import bus_parameters

    tracks = {"left": road, "right": road}
    if vehicle == "full_bus":
        draw = random.uniform()
        side = TRACK_CHOICES[0] if draw < 0.5 else TRACK_CHOICES[1] if draw < 0.75 else TRACK_CHOICES[2]
        if side != "both":
            tracks[TRACK_CHOICES[3 - TRACK_CHOICES.index(side)]] = LevelRoad()  # the other track level
    speed = getattr(road, "speed_m_s", config.roads.step.speed_m_s)  # a bump's own; a step's from the config
    return track_road(mb.CORNERS[vehicle], tracks, bus_parameters(config, vehicle).wheelbase_m, speed, label)


def describe_road(road) -> str:
    """A road of ``random_vehicle_road`` in words, for a message."""
    if hasattr(road, "roads"):  # a VehicleRoad: the front corners' roads say it
        return ", ".join(f"{corner}: {r}" for corner, r in zip(road.corners, road.roads))
    return str(road)


@dataclasses.dataclass
class TrainingLog:
    """What training did: per episode the RMS of F_P, N; ``failed``: the message of a diverged episode."""

    rms_force_p_n: list[float] = dataclasses.field(default_factory=list)
    iterations: int = 0
    failed: str | None = None


def train_online(config: Config, controller, vehicle: str, episodes: int, seed: int,
                 progress: Callable[[int, float], None] | None = None) -> TrainingLog:
    """Runs ``episodes`` training episodes of ``config.simulation.duration_s`` each; episode k has seed ``seed + k``.

    Args:
        config: the run's config (its duration is the episode's length).
        controller: nn or nn_coupled, as ``sim.suite.episode.build_vehicle_controller`` builds it; it keeps
            what it learns (``keep_learnt``) after each episode.
        vehicle: quarter_bus, half_bus or full_bus.
        episodes: how many.
        seed: of the roads' ``RandomState`` and the first episode.
        progress: called after each episode with (steps done in it, its RMS F_P in N).

    Returns:
        The log; training stops at a diverged episode, which ``failed`` names, its weights not kept.
    """
    random = np.random.RandomState(seed)
    log = TrainingLog()
    for episode in range(episodes):
        road = random_vehicle_road(random, config, vehicle)
        result = _episode(config, controller, vehicle, seed + episode, road)
        if not result.ok:
            log.failed = f"training diverged in episode {episode + 1} ({describe_road(road)}): {result.message}"
            return log
        _keep_learnt(controller)
        rms = float(np.sqrt(np.mean(_teacher_force(controller, result.trace, vehicle) ** 2)))
        log.rms_force_p_n.append(rms)
        log.iterations += len(result.trace)
        if progress is not None:
            progress(len(result.trace), rms)
    return log


def _episode(config: Config, controller, vehicle: str, seed: int, road):
    if vehicle == "quarter_bus":
        from sim.suite.fast_episode import run_fast_episode

        return run_fast_episode(config, controller, "step", seed, road_profile=road)
    from sim.suite.fast_episode import run_fast_bus_episode

    return run_fast_bus_episode(config, controller, "step", seed, vehicle=vehicle, road_profile=road)


def _deflections(trace, vehicle: str) -> np.ndarray:
    """Y1 - Y2 of every station, m: one array over time (quarter bus) or stations x time."""
    if vehicle == "quarter_bus":
        return trace.deflection
    return np.array([trace.station(corner).deflection for corner in trace.corners])


def learning_network(controller):
    """The network object that learns: the nn itself, the bus's decoupled nn (one vectorised instance, or the
    first corner's), or the coupled network."""
    inner = getattr(controller, "controllers", None)  # a controllers.decoupled.Decoupled
    return controller if inner is None else inner[0]


def _teacher_force(controller, trace, vehicle: str) -> np.ndarray:
    """The teacher's force over the episode, N (the network's error times its unit): Fig. 3's F_P = -Kp (Y1 - Y2),
    -c_sky Y1' with ``controllers.nn.teacher: skyhook``, or with ``lqr`` -K x on the trace's true state (the
    controller runs on its estimate of the tyre deflection Y2 - W: this figure is close, not its own)."""
    network = learning_network(controller)
    teacher = getattr(network.params, "teacher", "p")
    if teacher == "p":
        return -network.params.kp * _deflections(trace, vehicle)
    stations = [""] if vehicle == "quarter_bus" else list(trace.corners)
    one = [trace.station(s) for s in stations]
    if teacher == "skyhook":
        return -network.params.c_sky * np.array([s.Y1_dot for s in one])
    k = network._lqr.gain
    return -np.array([k[0] * (s.Y1 - s.Y2) + k[1] * s.Y1_dot + k[2] * (s.Y2 - s.W) + k[3] * s.Y2_dot for s in one])


def _keep_learnt(controller) -> None:
    """Makes what the controller learnt the weights of the next episode; on the bus, each corner's nn learnt on
    its own signals, and the next episode starts every corner from their mean (one network for every corner)."""
    inner = getattr(controller, "controllers", None)
    if inner is not None and len(inner) > 1:  # one instance per corner (not vectorised): average by hand
        mean = np.mean([c.kernel.theta for c in inner], axis=0)
        for corner in inner:
            corner.kernel.theta[:] = mean
            corner.keep_learnt()
        return
    learning_network(controller).keep_learnt()


def episodes_for(iterations: int, episode_s: float, control_period_s: float) -> tuple[int, int]:
    """(episodes, steps per episode) that hold at least ``iterations`` on-line steps."""
    steps = round(episode_s / control_period_s)
    return max(1, math.ceil(iterations / steps)), steps
