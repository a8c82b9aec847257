"""One controller on one road of the half or full bus, over several seeds (a design point's verification runs):
the lean loop's results (``sim.suite.fast_episode.run_fast_bus_episode``), at about half its cost.

The bus's compiled batched loop (``sim.batch.batched.BatchedEpisodes``, ``sim.batch.body_copies``) runs the
lean loop's step on arrays, the same IEEE operations in the same order; for the laws it runs bit for bit
(passive, the PID family, the sky/ground dampers, the nn: ``BIT_FOR_BIT``) its results are the lean loop's, every
metric to the last bit (tests/test_seeded_runs.py holds them equal), and the seeds' copies share one model
build and one compiled call; so do configs that differ in their ISO road's class and speed too (each copy
crosses its own road: ``sim.design.nn_roads`` runs nine roads' seeds in one call). Anything else (a linear or
whole-vehicle law, which the compiled loop runs to rounding; a nonlinear plant, realism, another integrator:
``sim.batch.eligibility.batch_reason``; configs that differ in more than their seed and ISO road) runs in the lean
loop, seed by seed, as before.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from sim.config import Config


def _law_code(config: Config, controller: str) -> int | None:
    """The compiled law of a decoupled ``controller`` (one corner's, as ``sim.batch.body_copies`` takes it)."""
    from controllers.coupled import is_coupled
    from sim.batch.compiled_laws import law_of
    from sim.suite.episode import build_controller

    if is_coupled(controller):  # a whole-vehicle law: compiled to rounding only
        return None
    found = law_of(build_controller(config, controller))
    return None if found is None else found[0]


def _seedless(config: Config) -> Config:
    """``config`` with its seed and its ISO road's class and speed set aside (the batched copies' own per copy)."""
    iso = dataclasses.replace(config.roads.iso, road_class="A", speed_m_s=1.0)
    return config.replace(run=dataclasses.replace(config.run, seed=0),
                          roads=dataclasses.replace(config.roads, iso=iso))


def batches_bit_for_bit(configs: Sequence[Config], controller: str) -> bool:
    """Whether ``run_bus_seeds`` runs these in one compiled batch (module text)."""
    from sim.batch.compiled_laws import DAMPERS, NN, PASSIVE, PID
    from sim.batch.eligibility import batch_reason

    if configs[0].run.vehicle == "quarter_bus":  # its batched copies are other models: to rounding only
        return False
    first = _seedless(configs[0])
    if any(_seedless(config) != first for config in configs[1:]):
        return False
    if batch_reason(configs[0], controller) is not None:
        return False
    return _law_code(configs[0], controller) in (PASSIVE, PID, DAMPERS, NN)


def run_bus_seeds(configs: Sequence[Config], controller: str, road: str, seeds: Sequence[int]) -> list:
    """``run_fast_bus_episode(config, controller, road, seed)`` of each (config, seed), the same results (module
    text). ``configs``: one per seed, of one bus (``run.vehicle``), the same but for ``run.seed`` (and the ISO road's
    class and speed)."""
    from sim.suite.fast_episode import run_fast_bus_episode

    configs, seeds = list(configs), [int(seed) for seed in seeds]
    if configs and batches_bit_for_bit(configs, controller):
        from sim.batch.batched import BatchedEpisodes

        return BatchedEpisodes(configs, configs[0], controller, [road] * len(configs), seeds,
                               configs[0].run.vehicle).run()
    return [run_fast_bus_episode(config, controller, road, seed) for config, seed in zip(configs, seeds)]
