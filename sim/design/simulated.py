"""The stationary objectives of a nonlinear family (the semi-active laws), or of any family on a nonlinear plant
(a ``nonlinear.*`` switch of the study's config on: bump stops, tyre lift-off, ...), by simulation alone.

A law that switches (``controllers/semi_active.py``: the ideal skyhook's, groundhook's or hybrid's force where
it dissipates, else none) has no linear form, so no exact stationary statistics: each design is simulated on
each ISO road of the study in the lean loop ``sim.run`` runs (``sim.suite.fast_episode``), for the
verification's ``seeds`` (0, 1, ...) of ``duration_s`` (``verify``), and each objective is the mean over the
seeds of the episode's own metric (the bus: the worst seat's and corner's, the power summed:
``sim.design.verify.bus_worst``), the worst over the roads; the constraints take those values as they take
the exact ones. A 60-s run from rest falls short of the stationary RMS by its start-up transient (a few
per cent on the lightly damped designs: docs/design.md, "MuJoCo verification"); the simulated front points
are not verified again. An episode that fails (diverged) makes the design unstable.
"""

from __future__ import annotations

import numpy as np


def is_simulated(study, family: str) -> bool:
    """Whether ``family`` is searched on simulation in ``study``: a law with no linear form, or any family on a
    nonlinear plant (``study.nonlinear``: the linear exact statistics do not describe it)."""
    from sim.design.families import FAMILIES

    return FAMILIES[family].simulated or bool(study.nonlinear)


def episode_objectives(study, family: str, values: dict[str, float], road, seed: int) -> dict | None:
    """The design's metrics on ISO ``road`` with road seed ``seed``, as the design's objectives; None if it fails."""
    from sim.design.families import FAMILIES
    from sim.design.files import design_config
    from sim.design.verify import bus_worst
    from sim.suite.fast_episode import run_fast_episode

    config = design_config(study, family, values, seed, road=road)
    result = run_fast_episode(config, FAMILIES[family].controller, "iso", seed, vehicle=study.vehicle)
    if not result.ok:
        return None
    return result.metrics if study.vehicle == "quarter_bus" else bus_worst(result.metrics, config)


def evaluate(study, family: str, values: dict[str, float], names) -> dict[str, float] | None:
    """{objective of ``names``: the mean over the seeds, the worst over the ISO roads}, or None when an episode
    fails (module text)."""
    worst = {}
    for road in study.roads:
        runs = []
        for seed in range(int(study.verify["seeds"])):
            metrics = episode_objectives(study, family, values, road, seed)
            if metrics is None:
                return None
            runs.append(metrics)
        for name in names:
            if name in runs[0]:  # (the bus's metrics have no unweighted seat RMS)
                mean = float(np.mean([m[name] for m in runs]))
                worst[name] = max(worst.get(name, mean), mean)
    return worst
