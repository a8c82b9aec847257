"""``python -m sim.train --ctrl nn``: trains the neural controller on line over random roads.

``--ctrl rl`` trains the RL baseline instead: PPO on the batched Gymnasium environment
(``sim.envs.train_cli``, docs/rl.md; ``--envs``, ``--minutes`` are its own options).

The controller drives the quarter bus exactly as in control (Fig. 3, learning
on line every period) through a sequence of training episodes, and the
weights learnt in one episode carry into the next; the network state is reset
between episodes. Each episode lasts ``--episode-s`` (2 s) and meets one random
road, drawn from ``--seed``:

* a step (half the episodes): height uniform in +/-[0.02, 0.12] m (up or
  down), rise time uniform in [0.01, 0.05] s, start uniform in [0, 0.5] s;
* a (1 - cos) bump: height uniform in +/-[0.02, 0.12] m (a hump or a hole),
  length uniform in [1, 5] m, speed uniform in [5, 20] m/s, start in [0, 3] m.

An iteration is one control period (1 ms): ``--iterations`` (default: N of
``controllers.nn.iterations``, Table 2: 50,000) counts on-line weight updates.
The progress bar shows the running error, the RMS of the P controller's force
F_P (the network's training signal) over the last episode. The output file
holds the weights, the full configuration and this training's description.
Training starts from the configured initial weights (``init_seed``) unless
``--weights FILE`` gives a file to go on from.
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


def random_road(random):
    """One training road drawn from ``random`` (a numpy RandomState); see the module text."""
    from sim.roads.base import BumpRoad, StepRoad

    sign = 1.0 if random.uniform() < 0.5 else -1.0
    height = sign * random.uniform(0.02, 0.12)
    if random.uniform() < 0.5:
        return StepRoad(height, random.uniform(0.01, 0.05), random.uniform(0.0, 0.5))
    return BumpRoad(height, random.uniform(1.0, 5.0), random.uniform(5.0, 20.0), random.uniform(0.0, 3.0))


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
    parser.add_argument("--ctrl", default="nn", help="controller to train: nn, or rl (PPO on sim.envs, docs/rl.md)")
    parser.add_argument("--iterations", type=int, metavar="N", help="on-line steps (default: controllers.nn.iterations)")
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
    parser.add_argument("--vehicle", metavar="V", help="rl: quarter_bus (default), half_bus or full_bus")
    return parser


def main(argv: list[str] | None = None) -> int:
    return cli.run_entry_point(PROG, build_parser(), argv, lambda args: _train(args, argv))


def _train(args, argv) -> int:
    import dataclasses

    import numpy as np
    from tqdm import tqdm

    from sim.config import check_enough_periods, check_quarter_bus, load_config
    from sim.suite.episode import build_controller, check_controller_sections
    from sim.suite.fast_episode import run_fast_episode

    if args.ctrl == "rl":  # PPO on the batched Gymnasium env (sim.envs.train_cli, docs/rl.md)
        from sim.envs.train_cli import train_rl

        return train_rl(args, argv, PROG, _check_writable)
    if args.vehicle not in (None, "quarter_bus"):  # not silently ignored: the nn path trains the quarter bus
        raise UserError(f"--vehicle {args.vehicle!r}: --ctrl nn trains the quarter bus; --ctrl rl trains a bus")
    if args.episode_s is None:
        args.episode_s = EPISODE_S
    if args.ctrl != "nn":
        raise UserError(f"--ctrl {args.ctrl!r}: only the nn and rl controllers learn; use --ctrl nn or --ctrl rl")
    if args.iterations is not None and args.iterations < 1:
        raise UserError(f"--iterations {args.iterations}: must be >= 1")
    if not (math.isfinite(args.episode_s) and args.episode_s > 0):
        raise UserError(f"--episode-s {args.episode_s}: must be a number > 0")
    if args.out.suffix != ".pt":
        raise UserError(f"--out {str(args.out)!r}: a weights file ends in .pt")
    overrides = [*args.overrides, f"controllers.nn.weights={json.dumps(args.weights)}", "run.controller=nn"]
    config = load_config(args.config, overrides)
    check_quarter_bus(config, "python -m sim.train")
    check_controller_sections(config)
    check_enough_periods(args.episode_s, config.simulation.control_period_s, "--episode-s")
    from sim import limits

    limits.check(f"--episode-s {args.episode_s:g}", *limits.episode_estimate(
        args.episode_s, config.simulation.timestep_s, config.simulation.control_period_s))  # before any rounding
    config = config.replace(simulation=dataclasses.replace(config.simulation, duration_s=args.episode_s))
    controller = build_controller(config, "nn")
    iterations = args.iterations or controller.params.iterations
    steps_per_episode = round(args.episode_s / config.simulation.control_period_s)
    episodes = max(1, math.ceil(iterations / steps_per_episode))
    from sim import limits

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
    random = np.random.RandomState(args.seed)
    kp = controller.params.kp

    done, running = 0, math.nan
    with tqdm(total=episodes * steps_per_episode, unit="it", disable=args.quiet, file=sys.stderr,
              desc="training nn") as bar:
        for episode in range(episodes):
            road = random_road(random)
            result = run_fast_episode(config, controller, "step", args.seed + episode, road_profile=road)
            if not result.ok:
                print(f"{PROG}: training diverged in episode {episode + 1} ({road}): {result.message}; "
                      f"no weights written", file=sys.stderr)
                return 1
            controller.keep_learnt()
            force_p = kp * result.trace.deflection
            running = float(np.sqrt(np.mean(force_p**2)))
            done += len(result.trace)
            bar.update(len(result.trace))
            bar.set_postfix_str(f"RMS F_P {running:,.0f} N")

    training = {
        "iterations": done,
        "episodes": episodes,
        "episode_s": args.episode_s,
        "seed": args.seed,
        "roads": "random_road() of sim/train.py: steps and bumps, heights +/-[0.02, 0.12] m",
        "last_episode_rms_force_p_n": running,
        "started_from": args.weights or f"init_seed={controller.params.init_seed}, init_scale={controller.params.init_scale}",
        "command": " ".join([PROG, *(argv if argv is not None else sys.argv[1:])]),
    }
    try:
        controller.save(args.out, config.to_dict(), training)
    except OSError as error:
        raise UserError(f"--out {str(args.out)!r}: cannot write: {error.strerror or error}") from None
    print(f"trained {done} iterations ({episodes} episodes of {args.episode_s:g} s); "
          f"RMS F_P in the last episode {running:,.0f} N; wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
