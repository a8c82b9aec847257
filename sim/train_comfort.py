"""``python -m sim.train [--vehicle V] --ctrl nn --objective comfort``: the paper's network trained off line on
the comfort cost through a differentiable rollout of the linear vehicle (``sim.suite.comfort_training``,
docs/nn.md): the quarter bus, or the half or full bus with the one network at every corner (as ``nn`` runs
there, ``controllers.decoupled``), on the worst seat's Wk-weighted acceleration.

``--iterations`` counts gradient steps here (default ``comfort_training.DEFAULT_STEPS``), each over every
training road; ``--seed`` draws the training roads; ``controllers.nn.init_seed`` (or ``--weights``) the
starting weights; ``controllers.nn.kp`` the P term beside the network (0: none). The file is read by
``controllers.nn`` with ``controllers.nn.learn_online: false`` and the same ``kp``
(configs/nn_comfort.yaml, a file per vehicle): it refuses other settings. ``--no-barrier`` leaves the travel
barrier out of the cost.
"""

from __future__ import annotations

import sys

from sim.errors import UserError

# The backward pass keeps every step of the 16 roads: ~25 numbers a step on the quarter bus (60 s: ~200 MB), ~44 on
# the half bus and ~86 on the full bus (the states, forces and every corner's network record): the same memory.
MAX_EPISODE_S = {"quarter_bus": 60.0, "half_bus": 30.0, "full_bus": 15.0}
OBJECTIVES = ("fel", "comfort")  # feedback-error learning on line (the paper's scheme) | off line on comfort


def check_linear(config) -> None:
    """The rollout is the linear vehicle with ideal sensors and actuator: anything else is refused."""
    from sim.errors import ConfigError
    from sim.suite.comfort_rollout import OBSERVABLE

    on = [name for name, value in vars(config.nonlinear).items() if value is True]
    if on:
        raise ConfigError(f"nonlinear.{on[0]}: true; --objective comfort rolls out the linear plant: "
                          "set every nonlinear switch false")
    for key in ("bandwidth_hz", "rate_limit_n_s"):
        if getattr(config.actuator, key) is not None:
            raise ConfigError(f"actuator.{key}: {getattr(config.actuator, key)!r}; --objective comfort models an "
                              "ideal actuator (null), clipped at actuator.force_limit_n")
    noisy = [name for name, value in vars(config.sensors).items() if value]
    if noisy:
        raise ConfigError(f"sensors.{noisy[0]}: {getattr(config.sensors, noisy[0])!r}; --objective comfort "
                          "models perfect sensors (0)")
    params = config.controllers["nn"]
    for name, scale in params["inputs"].items():
        if scale is not None and name not in OBSERVABLE:
            raise ConfigError(f"controllers.nn.inputs.{name}: {scale!r}; --objective comfort models the inputs "
                              f"{', '.join(OBSERVABLE)} (set the others null)")


def train_comfort(args, argv, prog: str, network_config, check_writable) -> int:
    """Trains and writes the weights file; 1 (nothing written) if the descent fails."""
    import torch
    from tqdm import tqdm

    from sim.suite import comfort_training
    from sim.suite.episode import build_vehicle_controller

    if args.ctrl != "nn":
        raise UserError(f"--ctrl {args.ctrl!r}: --objective comfort trains the decoupled nn (the same network at "
                        "every corner on a bus); use --ctrl nn")
    config = network_config(args)
    check_linear(config)
    vehicle = config.run.vehicle
    longest = MAX_EPISODE_S[vehicle]
    if args.episode_s > longest:
        on = "" if vehicle == "quarter_bus" else f" on the {vehicle}"
        raise UserError(f"--episode-s {args.episode_s:g}: at most {longest:g} s with --objective comfort{on} (the "
                        f"rollout keeps every step of its {comfort_training.ROADS} roads for the backward pass)")
    steps = args.iterations or comfort_training.DEFAULT_STEPS
    controller = build_vehicle_controller(config, "nn", "quarter_bus")  # the network alone: one station's
    check_writable(args.out)
    network = controller.learnt_network()
    torch.set_num_threads(1)  # tiny tensors: threads only add overhead (and the machine is shared)
    desc = "training nn on comfort" + ("" if vehicle == "quarter_bus" else f" on the {vehicle}")
    with tqdm(total=steps, unit="step", disable=args.quiet, file=sys.stderr, desc=desc) as bar:
        def progress(done, cost):
            bar.update(done)
            bar.set_postfix_str(f"cost {cost:.4g}")

        weights = comfort_training.cc.CostWeights(barrier=not args.no_barrier)
        log = comfort_training.train(network, config, args.episode_s, args.seed, steps, weights, progress,
                                     vehicle=vehicle)
    if log.failed is not None:
        print(f"{prog}: {log.failed}; no weights written", file=sys.stderr)
        return 1
    params = controller.params
    training = {
        "objective": "comfort",
        "method": f"off line: Adam through the differentiable rollout of the linear {vehicle.replace('_', ' ')} "
                  "(sim/suite/comfort_rollout.py), full batch"
                  + ("" if vehicle == "quarter_bus" else "; one network, its weights shared by every corner, "
                     "the comfort term the worst seat's Wk-weighted acceleration"),
        "vehicle": vehicle,
        "iterations": steps,
        "gradient_steps": steps,
        "learning_rate": comfort_training.LEARNING_RATE,
        "roads": f"training_roads() of sim/suite/comfort_training.py: {comfort_training.ROADS} roads, half ISO C "
                 "at 10-25 m/s, half (1 - cos) bumps or holes +/-[0.02, 0.12] m"
                 + ("" if vehicle == "quarter_bus" else " (the bus's: ISO C on two coherent tracks, the bumps "
                    "across the width or, on the full bus, under one track; the rear wheels wheelbase / speed later)"),
        "episode_s": args.episode_s,
        "seed": args.seed,
        "cost_weights": vars(weights).copy(),
        "cost_first": log.costs[0],
        "cost_last": log.costs[-1],
        "final_terms": log.final_terms,
        "kp": params.kp,
        "learn_online": False,
        "started_from": args.weights or f"init_seed={params.init_seed}, init_scale={params.init_scale}",
        "command": " ".join([prog, *(argv if argv is not None else sys.argv[1:])]),
    }
    from controllers import recurrent_hybrid as rh

    try:
        rh.save_weights(args.out, network, controller.input_names, config.to_dict(), training)
    except OSError as error:
        raise UserError(f"--out {str(args.out)!r}: cannot write: {error.strerror or error}") from None
    print(f"trained {steps} gradient steps on the comfort cost; cost {log.costs[0]:.4g} -> {log.costs[-1]:.4g} "
          f"(kp {params.kp:g}); wrote {args.out}; run it frozen beside its P term: --set controllers.nn.weights="
          f"{args.out} --set controllers.nn.learn_online=false --set controllers.nn.kp={params.kp!r}")
    return 0
