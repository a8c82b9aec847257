"""``python -m sim.train --ctrl nn|nn_coupled [--vehicle V]``: trains a neural controller on line over random roads.

``--ctrl rl`` trains the RL baseline instead: PPO on the batched Gymnasium environment
(``sim.envs.train_cli``, docs/rl.md; ``--envs``, ``--minutes`` are its own options).

The controller drives the vehicle (``--vehicle``, default ``run.vehicle``: the quarter bus)
exactly as in control (Fig. 3, learning on line every period) through a sequence of training
episodes, and the weights learnt in one episode carry into the next; the network state is reset
between episodes (``sim.suite.training``). Each episode lasts ``--episode-s`` (2 s) and meets one
random road, drawn from ``--seed``:

* a step (half the episodes): height uniform in +/-[0.02, 0.12] m (up or
  down), rise time uniform in [0.01, 0.05] s, start uniform in [0, 0.5] s;
* a (1 - cos) bump: height uniform in +/-[0.02, 0.12] m (a hump or a hole),
  length uniform in [1, 5] m, speed uniform in [5, 20] m/s, start in [0, 3] m;
* on the bus, under its track(s): the full bus's under both, the left or the right one.

``--ctrl nn`` on the bus trains one network for every corner: each corner's copy learns on its
own signals during an episode, and the next starts every corner from their mean. ``--ctrl
nn_coupled`` (half and full bus) trains the one network of the whole bus, its cross-station
weights included, and writes it as a network with one output per station.

An iteration is one control period (1 ms): ``--iterations`` (default: N of
``controllers.nn.iterations``, Table 2: 50,000) counts on-line weight updates.
The progress bar shows the running error, the RMS of the P controller's force
F_P (the network's training signal; the skyhook force with ``controllers.nn.teacher:
skyhook``) over the last episode. The output file holds the weights, the full
configuration and this training's description.
Training starts from the configured initial weights (``init_seed``) unless
``--weights FILE`` gives a file to go on from.

``--objective comfort`` (nn, every vehicle: on a bus the one network at every corner) trains the same
network off line instead, by gradient descent on a comfort cost through a differentiable rollout of the
linear plant (``sim.train_comfort``, ``sim.suite.comfort_training``).
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import sys
import tempfile

from sim import cli
from sim.errors import UserError

PROG = "python -m sim.train"
EPISODE_S = 2.0
DEFAULT_OUT = pathlib.Path("runs") / "nn_weights.pt"
LEARNERS = ("nn", "nn_coupled")  # the networks that learn on line (rl: PPO, sim.envs)


def _check_writable(path: pathlib.Path) -> None:
    if path.is_dir():
        raise UserError(f"--out {str(path)!r}: is a folder; name a .pt file")
    parent = path.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UserError(f"--out {str(path)!r}: cannot write there: {error.strerror or error}") from None
    try:  # a real write, not os.access: root passes os.access for /proc, and /proc refuses new files
        with tempfile.NamedTemporaryFile(dir=parent, prefix=f".{path.name}.", suffix=".probe"):
            pass
    except OSError as error:
        raise UserError(f"--out {str(path)!r}: cannot write there: {error.strerror or error}") from None


def build_parser() -> cli.ArgumentParser:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--ctrl", default="nn",
                        help="controller to train: nn, nn_coupled (half/full bus), or rl (PPO on sim.envs, docs/rl.md)")
    parser.add_argument("--vehicle", help="quarter_bus | half_bus | full_bus (nn, nn_coupled: default run.vehicle "
                        "of the config; rl: default quarter_bus)")
    parser.add_argument("--objective", default="fel", help="nn: fel (feedback-error learning on line, the default) or "
                        "comfort (off line through a differentiable rollout of the linear vehicle, docs/nn.md)")
    parser.add_argument("--no-barrier", action="store_true", help="--objective comfort: leave the travel barrier "
                        "beyond 0.06 m out of the cost (docs/nn.md)")
    parser.add_argument("--iterations", type=int, metavar="N", help="on-line steps (default: controllers.nn.iterations); "
                        "--objective comfort: gradient steps (default 2000)")
    parser.add_argument("--episode-s", type=float, metavar="S", help="length of a training episode, s (nn: 2, rl: 5)")
    parser.add_argument("--seed", type=cli.seed, default=0, metavar="N", help="seed of the random roads")
    parser.add_argument("--out", type=pathlib.Path, default=DEFAULT_OUT, metavar="FILE", help="weights file to write")
    parser.add_argument("--weights", metavar="FILE", help="go on training from these weights")
    parser.add_argument("--config", type=pathlib.Path, metavar="FILE", help="YAML config laid over configs/default.yaml")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                        help="override one config value (repeatable)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--envs", type=int, metavar="N", help="rl: buses in one model (default 64)")
    parser.add_argument("--minutes", type=float, metavar="M", help="rl: stop after M minutes (after a whole rollout)")
    return parser


def main(argv: list[str] | None = None) -> int:
    return cli.run_entry_point(PROG, build_parser(), argv, lambda args: _train(args, argv))


def _train(args, argv) -> int:
    from sim.train_comfort import OBJECTIVES, train_comfort

    if args.objective not in OBJECTIVES:
        raise UserError(f"--objective {args.objective!r}: choose one of {', '.join(OBJECTIVES)}")
    if args.no_barrier and args.objective != "comfort":
        raise UserError("--no-barrier: a term of --objective comfort's cost; add --objective comfort")
    if args.ctrl == "rl":  # PPO on the batched Gymnasium env (sim.envs.train_cli, docs/rl.md)
        if args.objective != "fel":
            raise UserError(f"--objective {args.objective}: for --ctrl nn; --ctrl rl trains on its own reward")
        from sim.envs.train_cli import train_rl

        return train_rl(args, argv, PROG, _check_writable)
    if args.objective == "comfort":
        return train_comfort(args, argv, PROG, _network_config, _check_writable)
    return _train_network(args, argv)


def _network_config(args):
    """The config of an nn or nn_coupled training run, checked; its duration is one episode."""
    import dataclasses

    from sim.config import blame_option, check_enough_periods, load_config
    from sim.errors import ConfigError
    from sim.suite.episode import check_controller_sections

    if args.episode_s is None:
        args.episode_s = EPISODE_S
    if args.ctrl not in LEARNERS:
        raise UserError(f"--ctrl {args.ctrl!r}: only the nn, nn_coupled and rl controllers learn; "
                        "use --ctrl nn, nn_coupled or rl")
    if args.iterations is not None and args.iterations < 1:
        raise UserError(f"--iterations {args.iterations}: must be >= 1")
    if not (math.isfinite(args.episode_s) and args.episode_s > 0):
        raise UserError(f"--episode-s {args.episode_s}: must be a number > 0")
    if args.out.suffix != ".pt":
        raise UserError(f"--out {str(args.out)!r}: a weights file ends in .pt")
    from sim.config import VEHICLE_NAMES

    if args.vehicle is not None and args.vehicle not in VEHICLE_NAMES:
        raise UserError(f"--vehicle {args.vehicle!r}: choose one of {', '.join(VEHICLE_NAMES)}")
    overrides = [*args.overrides, *([f"run.vehicle={args.vehicle}"] if args.vehicle is not None else []),
                 f"controllers.{args.ctrl}.weights={json.dumps(args.weights)}", f"run.controller={args.ctrl}"]
    config = load_config(args.config, overrides)
    if args.ctrl == "nn_coupled" and config.run.vehicle == "quarter_bus":
        error = ConfigError("run.vehicle: 'quarter_bus': --ctrl nn_coupled trains the one network of a bus's "
                            "stations; the quarter bus's one station is --ctrl nn; "
                            "choose --vehicle half_bus or full_bus")
        raise blame_option(error, config.overrides, config.source)
    check_controller_sections(config)
    check_enough_periods(args.episode_s, config.simulation.control_period_s, "--episode-s")
    from sim import limits

    limits.check(f"--episode-s {args.episode_s:g}", *limits.episode_estimate(
        args.episode_s, config.simulation.timestep_s, config.simulation.control_period_s))  # before any rounding
    return config.replace(simulation=dataclasses.replace(config.simulation, duration_s=args.episode_s))


def _train_network(args, argv) -> int:
    from tqdm import tqdm

    from sim import limits
    from sim.suite import training
    from sim.suite.episode import build_vehicle_controller

    config = _network_config(args)
    vehicle = config.run.vehicle
    controller = build_vehicle_controller(config, args.ctrl, vehicle)
    network = training.learning_network(controller)
    iterations = args.iterations or _default_iterations(config)
    episodes, steps_per_episode = training.episodes_for(iterations, args.episode_s, config.simulation.control_period_s)
    memory, episode_time_s = limits.episode_estimate(args.episode_s, config.simulation.timestep_s,
                                                     config.simulation.control_period_s)
    limits.check(f"--iterations {iterations:,}: {episodes:,} episodes of {args.episode_s:g} s", memory,
                 episodes * episode_time_s)
    if args.seed + episodes - 1 > cli.MAX_SEED:
        raise UserError(f"--seed {args.seed}: the episodes take seeds {args.seed}..{args.seed + episodes - 1}, "
                        f"beyond numpy's {cli.MAX_SEED}; choose a smaller seed")
    _check_writable(args.out)  # after the input is known good (it may create folders), before training
    if episodes * steps_per_episode != iterations:
        print(f"{PROG}: {iterations} iterations rounded up to {episodes * steps_per_episode}, "
              f"{episodes} whole episodes of {steps_per_episode} steps", file=sys.stderr)
    # the teacher's force: Fig. 3's F_P, or skyhook's or the LQR's (controllers.nn.teacher, docs/nn.md)
    teacher = getattr(network.params, "teacher", "p")
    signal = "F_P" if teacher == "p" else f"{teacher} teacher's force"
    desc = f"training {args.ctrl}" + ("" if vehicle == "quarter_bus" else f" on the {vehicle}")
    with tqdm(total=episodes * steps_per_episode, unit="it", disable=args.quiet, file=sys.stderr, desc=desc) as bar:
        def progress(steps, rms):
            bar.update(steps)
            bar.set_postfix_str(f"RMS {signal} {rms:,.0f} N")

        log = training.train_online(config, controller, vehicle, episodes, args.seed, progress)
    if log.failed is not None:
        print(f"{PROG}: {log.failed}; no weights written", file=sys.stderr)
        return 1
    running = log.rms_force_p_n[-1]
    try:
        network.save(args.out, config.to_dict(), _description(args, argv, network, log, episodes, vehicle))
    except OSError as error:
        raise UserError(f"--out {str(args.out)!r}: cannot write: {error.strerror or error}") from None
    print(f"trained {log.iterations} iterations ({episodes} episodes of {args.episode_s:g} s); "
          f"RMS {signal} in the last episode {running:,.0f} N; wrote {args.out}")
    return 0


def _default_iterations(config) -> int:
    """N of Table 2 (``controllers.nn.iterations``), for the coupled network too (its own section has none)."""
    return int(config.controllers["nn"]["iterations"])


def _description(args, argv, network, log, episodes: int, vehicle: str) -> dict:
    """The training description the weights file holds (the quarter bus's keys as before, the bus's added)."""
    params = network.params
    training = {
        "iterations": log.iterations,
        "episodes": episodes,
        "episode_s": args.episode_s,
        "seed": args.seed,
        "roads": "random_road() of sim/suite/training.py: steps and bumps, heights +/-[0.02, 0.12] m",
        "last_episode_rms_force_p_n": log.rms_force_p_n[-1],
        "started_from": args.weights or f"init_seed={params.init_seed}, init_scale={params.init_scale}",
        "command": " ".join([PROG, *(argv if argv is not None else sys.argv[1:])]),
    }
    if vehicle != "quarter_bus":
        training.update(vehicle=vehicle, controller=args.ctrl,
                        roads="random_vehicle_road() of sim/suite/training.py: the quarter bus's steps and bumps "
                              "(+/-[0.02, 0.12] m) under the bus's tracks",
                        rms_force_p_n=log.rms_force_p_n)
    return training


if __name__ == "__main__":
    sys.exit(main())
