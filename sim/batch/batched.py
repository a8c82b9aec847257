"""The batched episode of every vehicle: N copies in one MjModel, stepped together, in one door.

``BatchedEpisodes(configs, design, controller, roads, seeds, vehicle).run_batched()`` runs one
controller configuration (built from ``design``) on N copies of one vehicle, copy i the vehicle of
``configs[i]`` on its road and seed, and gives each copy's result as its run alone through the lean
loop (``sim.suite.fast_episode``) gives it. What every vehicle shares is here:

- which runs may batch (``sim.batch.eligibility.can_batch``) and that the copies share their
  timing and force limit;
- the result of record: a copy whose batched result is None (it diverged and was frozen, its
  trace or figures are not finite) is run again alone, that copy only, and the run alone's
  result (status, message, trace) is the one of record; a ``Fallback`` of the whole batch (a
  MuJoCo warning, which belongs to the whole model, a controller that fails on the batch) is
  the caller's to run alone (``run`` does, ``sim.batch.execute`` does it chunk by chunk);
- what each copy took (``sim.batch.eligibility.TAKEN``), and its share of the wall time.

The step around MuJoCo is the vehicle's, as in ``sim.batch.compiled_loop`` (``run_heave``,
``run_body``): ``sim.batch.heave_copies`` for the quarter bus (one station in heave, sensors off,
per-copy divergence freezing, any integrator, the trace to 1e-9 of the lean loop's; its linear
laws designed per copy) and ``sim.batch.body_copies`` for the half and full bus (the lean loop's
step on arrays, bit for bit; per-copy roads). The quarter bus's form with one road, one seed and a
list of plants is ``run_batched_episodes``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from sim.batch.eligibility import ALONE, TAKEN, Fallback, batch_reason
from sim.config import Config, PlantConfig


def _timing(config: Config) -> tuple:
    simulation = config.simulation
    return (simulation.timestep_s, simulation.control_period_s, simulation.duration_s,
            config.actuator.force_limit_n)


class BatchedEpisodes:
    """N episodes of one vehicle and one controller configuration, run at once (module text).

    Args:
        configs: each copy's config (its plant or bus), as its run alone's ``config``.
        design: the config the controller is built from (one for all copies; the quarter bus's copies
            are ``design``'s episode with their plants).
        controller: a registered vectorised controller's name (on the bus a decoupled one), or one of the
            whole-vehicle controllers with a linear law (compiled only, ``sim.batch.eligibility``).
        roads, seeds: each copy's road task and seed (one road and seed for all quarter-bus copies).
        vehicle: quarter_bus, half_bus or full_bus.

    Raises:
        ValueError: the copies do not share their timing and force limit, cannot batch, or (the quarter
            bus) differ in their road or seed.
    """

    def __init__(self, configs: Sequence[Config], design: Config, controller: str, roads: Sequence[str],
                 seeds: Sequence[int], vehicle: str = "quarter_bus"):
        self.configs, self.design, self.controller = list(configs), design, controller
        self.roads, self.seeds, self.vehicle = list(roads), list(seeds), vehicle
        if not self.configs or not len(self.configs) == len(self.roads) == len(self.seeds):
            raise ValueError("a batch needs one config, road and seed per copy, at least one copy")
        for config in self.configs:
            if _timing(config) != _timing(self.configs[0]):
                raise ValueError("the copies of a batch must share timestep, control period, duration and force limit")
            reason = batch_reason(config, controller)
            if reason is not None:
                raise ValueError(f"controller {controller!r} on this config cannot run batched: {reason} "
                                 "(sim.batch.eligibility.batch_reason)")
        if vehicle == "quarter_bus":
            if len(set(self.roads)) > 1 or len(set(self.seeds)) > 1:
                raise ValueError("the quarter bus's copies of one batch share one road and seed")
            self.copies = None  # built and run in one call (heave_copies.run_heave_copies)
        else:
            from sim.batch.body_copies import BodyCopies

            self.copies = BodyCopies(self.configs, design, controller, self.roads, self.seeds, vehicle)
        self.fell_back = False
        # nn_coupled's network of each copy after the last run in the compiled batched loop (every vehicle): a list,
        # in copy order, None in the place of a copy run alone (its run alone's controller is not kept); None after
        # any other run (another controller, a Fallback, the Python loop, which nn_coupled does not take).
        self.learnt_networks = None

    def _run_copies(self, compiled: bool) -> tuple[list, str, float]:
        if self.copies is not None:
            ran = self.copies.run(compiled)
            networks = self.copies.learnt_networks
            self.learnt_networks = None if networks is None else list(networks)
            return ran
        from sim.batch.heave_copies import run_heave_copies

        networks = []
        ran = run_heave_copies(self.design, [config.plant for config in self.configs], self.controller,
                               self.roads[0], self.seeds[0], compiled, networks)
        self.learnt_networks = networks or None
        return ran

    def run_batched(self, compiled: bool = True) -> list:
        """Every copy's result of record: the batched model's, a copy it cannot give run alone
        (module text). ``compiled``: the loop compiled whole where the controller's law is one of
        ``sim.batch.compiled_loop``'s (the same results), False: the Python loop.

        Raises:
            Fallback: only the runs alone can give the batch's results.
        """
        self.learnt_networks = None  # this run's, or none (a Fallback below leaves none)
        results, loop, wall_each = self._run_copies(compiled)
        for i, result in enumerate(results):
            if result is None:
                if self.learnt_networks is not None:  # the batch's frozen network is not this copy's of record
                    self.learnt_networks[i] = None
                results[i] = self.run_alone(i)
                results[i].wall_time_s += wall_each
                TAKEN[(self.controller, ALONE)] += 1
            else:
                TAKEN[(self.controller, loop)] += 1
        return results

    def run(self, compiled: bool = True) -> list:
        """``run_batched``, or every copy run alone on its ``Fallback`` (then ``fell_back`` is True)."""
        self.fell_back = False
        try:
            return self.run_batched(compiled)
        except Fallback:
            self.fell_back = True  # said by the attribute, so that a test can tell the two paths apart
            return [self.run_alone(i) for i in range(len(self.configs))]

    def run_alone(self, i: int):
        """Copy i's result through its vehicle's lean loop (bit for bit ``run_episode``): the quarter
        bus's controller built on its own config, the bus's on ``design``, as a sweep's runs alone."""
        from sim.suite.fast_episode import run_fast_bus_episode, run_fast_episode

        config, road, seed = self.configs[i], self.roads[i], self.seeds[i]
        if self.vehicle == "quarter_bus":
            return run_fast_episode(config, self.controller, road, seed)
        from sim.suite.episode import build_bus_controller

        controller = build_bus_controller(self.design, self.controller, self.vehicle)
        return run_fast_bus_episode(config, controller, road, seed, self.vehicle)


def run_batched_episodes(config: Config, plants: Sequence, controller: str, road: str, seed: int,
                         compiled: bool = True) -> list:
    """The quarter bus's batched episode: ``controller`` (built from ``config``) on ``road`` once per
    plant (``PlantParameters``), all in one model (``BatchedEpisodes.run_batched``).

    Returns:
        One result per plant, in order, with the trace and metrics ``run_episode`` gives
        (to rounding: the copies are different models, see docs/batch.md).
    """
    configs = [config.replace(plant=PlantConfig(**dataclasses.asdict(plant))) for plant in plants]
    return BatchedEpisodes(configs, config, controller, [road] * len(configs), [seed] * len(configs)).run_batched(
        compiled)
