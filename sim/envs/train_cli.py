"""``python -m sim.train --ctrl rl``: the command-line side of ``sim.envs.training.train``.

Options it reads from sim.train's parser: ``--iterations`` (environment steps, default
``DEFAULT_TIMESTEPS``), ``--episode-s`` (default 5 s), ``--envs`` (buses in one model,
default 64), ``--minutes`` (stop after this wall time, after a whole rollout), ``--seed``,
``--out`` (default runs/rl_weights.pt; the shipped policy is controllers/weights/rl_default.pt),
``--config``/``--set`` (the rl.* section: period, history, reward), ``--quiet``, ``--vehicle``
(quarter_bus, the default; half_bus or full_bus: PPO on that bus's ``<vehicle>/Random-v0``, one
policy for the whole bus, written by default to runs/rl_weights_<vehicle>.pt).
"""

from __future__ import annotations

import math
import pathlib
import sys

from sim.errors import UserError
from sim.extras import EXTRAS, require

DEFAULT_TIMESTEPS = 4_000_000
DEFAULT_ENVS = 64
DEFAULT_EPISODE_S = 5.0
DEFAULT_OUT = pathlib.Path("runs") / "rl_weights.pt"


def sim_envs():
    """``sim.envs`` (its ids), imported once the rl extra is known to be there."""
    import sim.envs

    return sim.envs


def train_rl(args, argv, prog: str, check_writable) -> int:
    for module in EXTRAS["rl"]:  # before any work: a missing extra is one line naming it (exit 2)
        require("rl", module, "--ctrl rl")
    from sim.config import load_config
    from sim.envs.setup import Setup
    from sim.envs.training import TRAINING_RANDOMISE, save_policy, train

    vehicle = getattr(args, "vehicle", None) or "quarter_bus"
    if vehicle not in sim_envs().VEHICLE_ENV_IDS:
        raise UserError(f"--vehicle {vehicle!r}: choose one of {', '.join(sim_envs().VEHICLE_ENV_IDS)}")
    if args.weights is not None:
        raise UserError("--weights: rl training starts from a new network; leave --weights out")
    timesteps = DEFAULT_TIMESTEPS if args.iterations is None else args.iterations
    if timesteps < 1:
        raise UserError(f"--iterations {timesteps}: must be >= 1")
    envs = DEFAULT_ENVS if args.envs is None else args.envs
    if not 1 <= envs <= 4096:
        raise UserError(f"--envs {envs}: must be in 1..4096")
    episode_s = DEFAULT_EPISODE_S if args.episode_s is None else args.episode_s
    if not (math.isfinite(episode_s) and episode_s > 0):
        raise UserError(f"--episode-s {episode_s}: must be a number > 0")
    if args.minutes is not None and not (math.isfinite(args.minutes) and args.minutes > 0):
        raise UserError(f"--minutes {args.minutes}: must be a number > 0")
    default_out = DEFAULT_OUT if vehicle == "quarter_bus" else DEFAULT_OUT.with_name(f"rl_weights_{vehicle}.pt")
    out = default_out if args.out == pathlib.Path("runs") / "nn_weights.pt" else args.out
    if out.suffix != ".pt":
        raise UserError(f"--out {str(out)!r}: a weights file ends in .pt")
    config = load_config(args.config, list(args.overrides))
    if vehicle == "quarter_bus":
        setup = Setup("random", config, episode_s=episode_s, randomise=TRAINING_RANDOMISE)  # the options, checked now
    else:
        setup = Setup("random", config, episode_s=episode_s, vehicle=vehicle)
    check_writable(out)
    state, description = train(config, timesteps, envs, args.seed, episode_s, args.minutes, not args.quiet,
                               print, vehicle=vehicle)
    description["command"] = " ".join([prog, *(argv if argv is not None else sys.argv[1:])])
    try:
        save_policy(out, state, setup, description)
    except OSError as error:
        raise UserError(f"--out {str(out)!r}: cannot write: {error.strerror or error}") from None
    print(f"wrote {out}")
    return 0
