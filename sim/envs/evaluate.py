"""``python -m sim.envs.evaluate``: every controller scored by the RL reward's cost on sim.benchmark's scenarios.

The cost is the Gymnasium environments' reward with its sign turned (``rl.reward``:
the LQR's references, so that the rl policy and LQR optimise the same thing),
averaged over the 1-ms rows of each episode's trace, term by term:

    comfort (Y1''/a)^2 + travel ((Y1-Y2)/s)^2 + tyre ((Y2-W)/t)^2 + force (F/Fr)^2

On the half and full bus (``--vehicle``) each term is the mean over the stations of the station's
term (Y1'' the body point's acceleration above it), as the bus's environments reward it.
The episodes are ``sim.run``'s (``sim.suite.fast_episode``) on the scenarios of
``sim.benchmark`` (the quarter bus: step, bump; the bus: step, hump, pothole; ISO C and D over
``--seeds`` seeds from 0).

    python -m sim.envs.evaluate [--vehicle quarter_bus] [--ctrl passive skyhook lqr hinf h2 mpc nn rl]
                                [--seeds 1] [--config FILE]
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np

from sim import cli
from sim.envs.setup import REWARD_TERMS

PROG = "python -m sim.envs.evaluate"


def episode_cost(trace, reward, stations=("",)) -> dict[str, float]:
    """The mean of each weighted cost term over the trace's rows and the ``stations`` (the trace's column
    suffixes; the quarter bus's one station has none), and their sum (``total``)."""
    def column(base: str, station: str) -> np.ndarray:
        return getattr(trace, base) if not station else trace[f"{base}_{station}"]

    per_station = {name: [] for name in REWARD_TERMS}
    for s in stations:
        y1, y2 = column("Y1", s), column("Y2", s)
        per_station["comfort"].append(np.mean(reward.comfort * (column("body_acc", s) / reward.acc_ref_m_s2) ** 2))
        per_station["travel"].append(np.mean(reward.travel * ((y1 - y2) / reward.travel_ref_m) ** 2))
        per_station["tyre"].append(np.mean(reward.tyre * ((y2 - column("W", s)) / reward.tyre_ref_m) ** 2))
        per_station["force"].append(np.mean(reward.force * (column("F", s) / reward.force_ref_n) ** 2))
    means = {name: float(np.mean(values)) for name, values in per_station.items()}
    means["total"] = sum(means[name] for name in REWARD_TERMS)
    return means


def build_parser() -> cli.ArgumentParser:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--vehicle", metavar="NAME", default="quarter_bus",
                        help="quarter_bus (default), half_bus or full_bus")
    parser.add_argument("--ctrl", nargs="+", metavar="NAME",
                        help="controllers (default: passive skyhook lqr hinf h2 mpc nn rl; on a bus also full_lqr "
                             "and rl_coupled)")
    parser.add_argument("--seeds", type=int, default=1, metavar="N", help="ISO roads: seeds 0 .. N-1 (default 1)")
    parser.add_argument("--config", type=pathlib.Path, metavar="FILE", help="YAML config over configs/default.yaml")
    return parser


def main(argv: list[str] | None = None) -> int:
    return cli.run_entry_point(PROG, build_parser(), argv, _run)


QUARTER_DEFAULT = ("passive", "skyhook", "lqr", "hinf", "h2", "mpc", "nn", "rl")
BUS_DEFAULT = ("passive", "skyhook", "lqr", "hinf", "h2", "mpc", "nn", "rl", "full_lqr", "rl_coupled")


def _run(args) -> int:
    from sim.benchmark import BUS_SCENARIOS, SCENARIOS, VEHICLES
    from sim.config import load_config
    from sim.errors import UserError
    from sim.suite.episode import build_vehicle_controller
    from sim.suite.fast_episode import run_fast_bus_episode, run_fast_episode
    from sim.suite.vehicles import vehicle_of

    if args.vehicle not in VEHICLES:
        raise UserError(f"--vehicle {args.vehicle!r}: choose one of {', '.join(VEHICLES)}")
    if not 1 <= args.seeds <= 100:
        raise UserError(f"--seeds {args.seeds}: must be in 1..100")
    quarter = args.vehicle == "quarter_bus"
    names = args.ctrl or (QUARTER_DEFAULT if quarter else BUS_DEFAULT)
    scenarios = SCENARIOS if quarter else BUS_SCENARIOS
    vehicle = [] if quarter else [f"run.vehicle={args.vehicle}"]
    configs = {s: load_config(args.config, [*vehicle, *s.overrides, f"simulation.duration_s={s.duration_s!r}"])
               for s in scenarios}
    for config in configs.values():  # every name and parameter checked before the first episode
        for name in names:
            build_vehicle_controller(config, name)
    stations = tuple(vehicle_of(next(iter(configs.values()))).station_names)
    print("| scenario | controller | cost per row | comfort | travel | tyre | force |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for scenario, config in configs.items():
        seeds = range(args.seeds) if scenario.road == "iso" else range(1)
        for name in names:
            costs = []
            for seed in seeds:
                result = (run_fast_episode(config, name, scenario.road, seed) if quarter
                          else run_fast_bus_episode(config, name, scenario.road, seed=seed))
                if not result.ok:
                    raise UserError(f"{name} on {scenario.label}: {result.message}")
                costs.append(episode_cost(result.trace, config.rl.reward, stations))
            mean = {key: float(np.mean([c[key] for c in costs])) for key in costs[0]}
            seed_text = "seed 0" if args.seeds == 1 else f"seeds 0-{args.seeds - 1}"
            label = scenario.label + (f" ({seed_text}, {scenario.duration_s:g} s)" if scenario.road == "iso" else "")
            print(f"| {label} | {name} | {mean['total']:.3f} | " + " | ".join(
                f"{mean[t]:.3f}" for t in REWARD_TERMS) + " |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
