"""``python -m sim.envs.evaluate``: every controller scored by the RL reward's cost on sim.benchmark's scenarios.

The cost is the Gymnasium environments' reward with its sign turned (``rl.reward``:
the LQR's references, so that the rl policy and LQR optimise the same thing),
averaged over the 1-ms rows of each episode's trace, term by term:

    comfort (Y1''/a)^2 + travel ((Y1-Y2)/s)^2 + tyre ((Y2-W)/t)^2 + force (F/Fr)^2

The episodes are ``sim.run``'s (``sim.suite.fast_episode``) on the scenarios of
``sim.benchmark`` (step, bump; ISO C and D over ``--seeds`` seeds from 0).

    python -m sim.envs.evaluate [--ctrl passive skyhook lqr hinf h2 mpc nn rl] [--seeds 1] [--config FILE]
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np

from sim import cli
from sim.envs.setup import REWARD_TERMS

PROG = "python -m sim.envs.evaluate"


def episode_cost(trace, reward) -> dict[str, float]:
    """The mean of each weighted cost term over the trace's rows, and their sum (``total``)."""
    terms = {
        "comfort": reward.comfort * (trace.body_acc / reward.acc_ref_m_s2) ** 2,
        "travel": reward.travel * ((trace.Y1 - trace.Y2) / reward.travel_ref_m) ** 2,
        "tyre": reward.tyre * ((trace.Y2 - trace.W) / reward.tyre_ref_m) ** 2,
        "force": reward.force * (trace.F / reward.force_ref_n) ** 2,
    }
    means = {name: float(np.mean(values)) for name, values in terms.items()}
    means["total"] = sum(means[name] for name in REWARD_TERMS)
    return means


def build_parser() -> cli.ArgumentParser:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--ctrl", nargs="+", metavar="NAME", default=["passive", "skyhook", "lqr", "hinf", "h2", "mpc", "nn", "rl"])
    parser.add_argument("--seeds", type=int, default=1, metavar="N", help="ISO roads: seeds 0 .. N-1 (default 1)")
    parser.add_argument("--config", type=pathlib.Path, metavar="FILE", help="YAML config over configs/default.yaml")
    return parser


def main(argv: list[str] | None = None) -> int:
    return cli.run_entry_point(PROG, build_parser(), argv, _run)


def _run(args) -> int:
    import controllers
    from sim.benchmark import SCENARIOS
    from sim.config import load_config
    from sim.errors import UserError
    from sim.suite.episode import build_controller
    from sim.suite.fast_episode import run_fast_episode

    if not 1 <= args.seeds <= 100:
        raise UserError(f"--seeds {args.seeds}: must be in 1..100")
    for name in args.ctrl:
        controllers.controller_class(name)
    configs = {s: load_config(args.config, [*s.overrides, f"simulation.duration_s={s.duration_s!r}"]) for s in SCENARIOS}
    for config in configs.values():
        for name in args.ctrl:
            build_controller(config, name)
    print("| scenario | controller | cost per row | comfort | travel | tyre | force |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for scenario, config in configs.items():
        seeds = range(args.seeds) if scenario.road == "iso" else range(1)
        for name in args.ctrl:
            costs = []
            for seed in seeds:
                result = run_fast_episode(config, name, scenario.road, seed)
                if not result.ok:
                    raise UserError(f"{name} on {scenario.label}: {result.message}")
                costs.append(episode_cost(result.trace, config.rl.reward))
            mean = {key: float(np.mean([c[key] for c in costs])) for key in costs[0]}
            seed_text = "seed 0" if args.seeds == 1 else f"seeds 0-{args.seeds - 1}"
            label = scenario.label + (f" ({seed_text}, {scenario.duration_s:g} s)" if scenario.road == "iso" else "")
            print(f"| {label} | {name} | {mean['total']:.3f} | " + " | ".join(
                f"{mean[t]:.3f}" for t in REWARD_TERMS) + " |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
