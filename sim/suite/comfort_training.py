"""Off-line training of the paper's network on the comfort objective (issue 24): what
``python -m sim.train [--vehicle V] --ctrl nn --objective comfort`` runs.

The network of Fig. 3 (Eqs. 3-5, ``controllers.nn``'s sizes, inputs and scales, alpha = beta = 0.8), beside
the P term F_P = -kp (Y1 - Y2) of the config (``controllers.nn.kp``; 0: no P term), is trained by gradient
descent (Adam) through ``sim.suite.comfort_rollout``'s differentiable rollout of the linear vehicle, the
1 kHz loop exactly discretised, on a fixed set of training roads drawn from ``seed``:

- ``ROADS`` // 2 ISO 8608 class C roads (``sim.roads.iso8608.iso_road``, its 5 m fade-in) at a speed
  uniform in [10, 25] m/s;
- the rest (1 - cos) bumps or holes of ``sim.suite.training.random_road``'s bump draw: height +/-[0.02,
  0.12] m, length [1, 5] m, speed [5, 20] m/s, start [0, 3] m.

On the half and full bus (``vehicle``) the same draws stand under the bus's tracks: the ISO roads as the coherent
two-track road of the ``iso`` task (``sim.roads.two_track``, the config's coherence model, the bus's track as
the separation), the bumps across the width or, on the full bus, under one track (one more draw, the odds of
``sim.suite.training.under_tracks``); the rear wheels meet the road wheelbase / speed later. The one
network (one set of weights) runs at every corner, as ``nn`` runs decoupled on the bus.

Every road is one episode of ``episode_s`` (2 s), all of them in each gradient step (full batch). The cost
(``comfort_cost.CostWeights``) is the Wk-weighted body acceleration's mean square over every road and
time, plus the LQR's Bryson penalties on travel (0.05 m), tyre deflection (5 mm: the dynamic tyre load over
k2) and force (5 kN) (``controllers.lqr``'s references, so the network and the LQR weigh the same trade-off,
the LQR on unweighted Y1''), plus a barrier on travel beyond 0.06 m (of the 0.08 m rattle space of
``nonlinear``'s bump stops): the network cannot win by riding on the stops (``--no-barrier``: left out). On a
bus the comfort term is the worst seat's (the largest of the seats' mean squares: sim.design's
``wk_rms_body_acc_m_s2``), the other terms the mean over every corner.
After each step the output weights are scaled back into the recurrence bound
(``controllers.nn.recurrence_bound``), as the on-line rule does, so that ``controllers.nn`` accepts the file. The weights are then run frozen
(``controllers.nn.learn_online: false``, configs/nn_comfort.yaml): the on-line rule would teach them the P
term's objective.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import torch

from sim.suite import comfort_adjoint as adjoint
from sim.suite import comfort_cost as cc
from sim.suite import comfort_rollout as cr

ROADS = 16
ISO_SPEEDS_M_S = (10.0, 25.0)
LEARNING_RATE = 0.03
DEFAULT_STEPS = 2000  # gradient steps when --iterations is not given (about 40 s here)
WEIGHTS = ("WI1", "WI2", "WH1", "WH2")


def training_roads(seed: int, episode_s: float, count: int = ROADS, config=None, vehicle: str = "quarter_bus") -> list:
    """``count`` roads (module text) from ``np.random.RandomState(seed)``; on a bus (``config``'s ``vehicle``)
    each one under its tracks (``sim.suite.training.under_tracks``)."""
    from sim.roads.iso8608 import ISO_BAND_CYCLES_M, iso_road, road_length_m
    from sim.suite.training import random_road, under_tracks

    random = np.random.RandomState(seed)
    roads = []
    for i in range(count):
        if i < count // 2:
            speed = random.uniform(*ISO_SPEEDS_M_S)
            length = road_length_m(speed, episode_s, 5.0, ISO_BAND_CYCLES_M[0])
            if vehicle != "quarter_bus":
                roads.append(_two_track_iso(config, vehicle, speed, random, length))
                continue
            roads.append(iso_road("C", speed, random, length, 2.0, ISO_BAND_CYCLES_M, 5.0))
        else:
            while not hasattr(road := random_road(random), "length_m"):  # a bump: steps are not drawn here
                pass
            roads.append(road if vehicle == "quarter_bus" else under_tracks(random, config, vehicle, road,
                                                                            "training bump"))
    return roads


def _two_track_iso(config, vehicle: str, speed: float, random, length: float):
    """The bus's ISO C training road: the coherent two-track road (the config's coherence model, the bus's
    track as the separation), the rear wheels wheelbase / speed later, as the ``iso`` task builds it."""
    from models import bus as mb
    from sim.roads.iso8608 import ISO_BAND_CYCLES_M
    from sim.roads.tracks import track_road
    from sim.roads.two_track import two_track_roads
    from sim.suite.vehicles import bus_parameters

    params, iso = bus_parameters(config, vehicle), config.roads.iso
    separation = iso.coherence_separation_m if iso.coherence_separation_m is not None else params.track_m
    corners = mb.CORNERS[vehicle]
    tracks = two_track_roads("C", speed, random, length, 2.0, ISO_BAND_CYCLES_M, 5.0, iso.coherence_model,
                             separation, right="fr" in corners)
    return track_road(corners, tracks, params.wheelbase_m, speed, "training iso")


@dataclasses.dataclass
class ComfortLog:
    """The cost before training and after every step (its terms at the end), and what stopped it."""

    costs: list[float] = dataclasses.field(default_factory=list)
    final_terms: dict[str, float] = dataclasses.field(default_factory=dict)
    failed: str | None = None


def plant_of(config, vehicle: str):
    """What ``comfort_rollout.loop_matrices`` discretises: Table 1's plant, or the bus's ``Vehicle`` and seats."""
    if vehicle == "quarter_bus":
        return config.plant, None
    from sim.analysis.seats import seat_positions_m
    from sim.suite.vehicles import vehicle_of

    return vehicle_of(config, vehicle), seat_positions_m(config)


def setup(config, episode_s: float, seed: int, roads: int = ROADS, vehicle: str = "quarter_bus"):
    """(scheme, matrices, rows, batch, h) of the config's ``vehicle`` on the training roads of ``seed``."""
    params = config.controllers["nn"]
    simulation = config.simulation
    plant, seats = plant_of(config, vehicle)
    matrices = cr.loop_matrices(plant, simulation.timestep_s, simulation.control_period_s, seats)
    steps = round(episode_s / simulation.control_period_s)
    inputs = {name: float(scale) for name, scale in params["inputs"].items() if scale is not None}
    rows = cr.observation_rows(matrices, inputs)
    scheme = cr.Scheme(float(params["kp"]), float(params["force_scale_n"]), config.actuator.force_limit_n,
                       float(params["alpha"]), float(params["beta"]))
    batch = cr.free_response(matrices, training_roads(seed, episode_s, roads, config, vehicle), steps)
    h = torch.as_tensor(cc.impulse_response(cc.wk_state_space(1.0 / simulation.control_period_s), steps))
    return scheme, matrices, rows, batch, h


def cost_and_gradient(weights: dict[str, np.ndarray], scheme, matrices, rows, batch, h, inputs,
                      cost_weights: cc.CostWeights = cc.CostWeights()):
    """(the cost's terms (floats), dJ/dweights by name): the compiled rollout and its adjoint
    (``sim.suite.comfort_adjoint``), the cost's own derivatives by torch."""
    free_u, rows_x, rows_f = inputs
    limit = np.inf if scheme.force_limit_n is None else float(scheme.force_limit_n)
    wi1, wi2, wh1, wh2 = (np.ascontiguousarray(weights[k], dtype=float) for k in WEIGHTS)
    travel, gamma = np.ascontiguousarray(matrices.deflection_rows()), np.ascontiguousarray(matrices.gamma_matrix)
    states, forces, us, x1s, x2s, mask = adjoint.forward(
        batch.free, free_u, rows_x, rows_f, travel, matrices.phi, gamma, wi1, wi2, wh1, wh2, scheme.alpha,
        scheme.beta, scheme.force_scale_n, scheme.kp, limit)
    x = torch.tensor(states, requires_grad=True)
    f = torch.tensor(forces, requires_grad=True)
    terms = cc.cost_terms(cr.outputs(x, f, batch.heights, matrices), h, cost_weights)
    terms["total"].backward()
    grads = adjoint.backward(x.grad.numpy(), f.grad.numpy(), us, x1s, x2s, mask, rows_x, rows_f, travel,
                             matrices.phi, gamma, wi1, wi2, wh1, wh2, scheme.alpha, scheme.beta,
                             scheme.force_scale_n, scheme.kp)
    return {k: float(v.detach()) for k, v in terms.items()}, dict(zip(WEIGHTS, grads))


def train(network, config, episode_s: float, seed: int, steps: int, weights: cc.CostWeights = cc.CostWeights(),
          progress: Callable[[int, float], None] | None = None, roads: int = ROADS,
          vehicle: str = "quarter_bus") -> ComfortLog:
    """Descends the cost from ``network``'s weights (a ``RecurrentHybrid``, changed in place) for ``steps``.

    Training stops at a non-finite cost or gradient (``failed``), the last finite weights kept.
    """
    scheme, matrices, rows, batch, h = setup(config, episode_s, seed, roads, vehicle)
    inputs = adjoint.inputs_of(batch, rows)
    bound = config.controllers["nn"]["recurrence_bound"]
    parameters = [getattr(network, name) for name in WEIGHTS]
    optimiser = torch.optim.Adam(parameters, lr=LEARNING_RATE)
    log = ComfortLog()
    for step in range(steps + 1):
        terms, grads = cost_and_gradient({k: p.detach().numpy() for k, p in zip(WEIGHTS, parameters)}, scheme,
                                         matrices, rows, batch, h, inputs, weights)
        if not np.isfinite(terms["total"]):
            log.failed = f"the cost became non-finite at gradient step {step}"
            break
        log.costs.append(terms["total"])
        log.final_terms = terms
        if step == steps:
            break
        if not all(np.isfinite(g).all() for g in grads.values()):
            log.failed = f"the gradient became non-finite at gradient step {step}"
            break
        kept = [p.detach().clone() for p in parameters]
        for p in parameters:
            p.grad = None
        for name, p in zip(WEIGHTS, parameters):
            p.grad = torch.as_tensor(grads[name], dtype=p.dtype)
        optimiser.step()
        _bound(network, bound)
        if not all(torch.isfinite(p).all() for p in parameters):
            with torch.no_grad():
                for p, old in zip(parameters, kept):
                    p.copy_(old)
            log.failed = f"the weights became non-finite at gradient step {step}"
            break
        if progress is not None:
            progress(1, log.costs[-1])
    return log


def _bound(network, bound: float | None) -> None:
    """Scales WH so that beta + alpha (||WH1||_1 + ||WH2||_1) <= bound (the on-line rule's projection)."""
    if bound is None:
        return
    with torch.no_grad():
        norm = float(network.WH1.abs().sum() + network.WH2.abs().sum())
        room = (bound - network.beta) / network.alpha * (1.0 - 1e-9)  # a margin for rounding: the load check is strict
        if norm > room:
            network.WH1.mul_(room / norm)
            network.WH2.mul_(room / norm)
