"""How much of a bus run's ISO figures is its start: ``python bench/start_transient.py`` (issue 22).

The design verification holds a run's RMS figures to the 1 kHz sampled loop's exact value on that seed's road
(``sim.design.verify.seed_exact``: the mean square over one whole road period, the loop in its stationary state).
A run starts at rest, on the road's 5-m fade-in, its rear wheels on level road for wheelbase / v. This sets the
run beside the loop's stationary state on the same road and over the same window, so that what is left is the
start alone: each output's steady state at the samples is the inverse FFT of its exact line responses
(``sim.analysis.stationary_sampled.track_responses`` times each line's amplitude and the seed's left and right
phases; the lines are harmonics of v / L, so one road period is a whole number of samples), the seats' through the
metrics' own digital Wk filter run from 20 s before the window; the run is ``sim.suite.fast_episode``'s lean loop
(``python -m sim.run --vehicle V --ctrl C --road iso --seed k``). Printed: for each window [T, end) the worst seat's
Wk RMS and the worst corner's RMS travel, run / steady state - 1 in %, one column per seed, and a check that the
front-left road is its lines (after the fade-in) to the spline's accuracy.

    python bench/start_transient.py [--vehicle half_bus|full_bus] [--ctrl NAME] [--seeds N] [--duration S]
                                    [--set KEY=VALUE ...]
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

PROG = "bench/start_transient.py"
STARTS_S = (0.0, 1.0, 2.0, 5.0, 10.0, 20.0, 30.0)  # the windows' starts (those inside the run)
FILTER_LEAD_S = 20.0  # the steady state's Wk filter starts this long before the window (its own start dies out)


def steady_state(spectrum_lines: np.ndarray, k: np.ndarray, period: int, samples: np.ndarray) -> np.ndarray:
    """An output's stationary response at the sample indices ``samples`` (any integers: it is periodic): line k's
    complex amplitude ``spectrum_lines`` on harmonic k of the ``period``-sample road period."""
    spectrum = np.zeros(period, dtype=complex)
    spectrum[k] = spectrum_lines
    return (np.fft.ifft(spectrum).real * period)[samples % period]


def seed_gaps(config, unlimited, controller: str, seed: int) -> tuple[dict[float, tuple[float, float]], float]:
    """({window start: (worst seat Wk, worst corner travel) run / steady state - 1, %}, the front-left road's largest
    gap to its lines after 1 s over their RMS) of one seed (module text)."""
    from sim.analysis import comfort
    from sim.analysis.seats import seat_acceleration, seat_positions_m
    from sim.analysis.stationary import road_lines
    from sim.analysis.stationary_sampled import bus_plant, sampled_law, track_responses
    from sim.roads.two_track import line_phases
    from sim.suite.fast_episode import run_fast_bus_episode
    from sim.suite.roads import vehicle_road

    plant, params = bus_plant(unlimited)
    law, ahead = sampled_law(unlimited, controller, plant.vehicle)  # a preview's feed-forward too
    speed, rate = config.roads.iso.speed_m_s, 1.0 / config.simulation.control_period_s
    lines = road_lines(unlimited, seed, params)
    period = road_period_samples(config)
    k = np.rint(lines.frequency_hz * period / rate).astype(int)  # line k: k cycles a road period
    left_phase, right_phase = line_phases(np.random.RandomState(seed), lines.rho)
    h_left, h_right = track_responses(plant, law, lines.frequency_hz, speed, ahead)
    amplitude = np.sqrt(2.0 * lines.weight)
    lead = int(FILTER_LEAD_S * rate)

    result = run_fast_bus_episode(config, controller, "iso", seed)
    if not result.ok:
        raise RuntimeError(f"{controller} seed {seed}: {result.message}")
    trace = result.trace
    count = len(trace.t)

    def steady(name: str, lead_samples: int = 0) -> np.ndarray:
        lines_out = amplitude * (h_left[name] * np.exp(1j * left_phase) + h_right[name] * np.exp(1j * right_phase))
        return steady_state(lines_out, k, period, np.arange(-lead_samples, count))

    road = np.asarray(vehicle_road(config, "iso", config.run.vehicle, seed).roads[0].height(np.asarray(trace.t)))
    lines_road = steady_state(amplitude * np.exp(1j * left_phase), k, period, np.arange(count))
    start = int(rate)
    road_gap = float(np.max(np.abs(road[start:] - lines_road[start:])) / np.std(lines_road))
    wk = {s: (comfort.weighted_acceleration(seat_acceleration(trace, x, y), rate, "Wk"),
              comfort.weighted_acceleration(steady(f"seat_{s}_acc", lead), rate, "Wk")[lead:])
          for s, (x, y) in seat_positions_m(config).items()}
    travel = {c.name: (np.asarray(trace[f"Y1_{c.name}"] - trace[f"Y2_{c.name}"]),
                       steady(plant.vehicle.column("suspension_travel", c.name))) for c in plant.vehicle.stations}
    gaps = {}
    for start_s in (s for s in STARTS_S if s < config.simulation.duration_s - 1.0):
        first = int(round(start_s * rate))
        rms = lambda v: float(np.sqrt(np.mean(v[first:] ** 2)))  # noqa: E731
        seat = max(wk, key=lambda s: rms(wk[s][1]))
        corner = max(travel, key=lambda c: rms(travel[c][1]))
        gaps[start_s] = (100.0 * (rms(wk[seat][0]) / rms(wk[seat][1]) - 1.0),
                         100.0 * (rms(travel[corner][0]) / rms(travel[corner][1]) - 1.0))
    return gaps, road_gap


def road_period_samples(config) -> int:
    """Samples in one period of the config's ISO road (UserError where it is not a whole number)."""
    from sim.errors import UserError
    from sim.roads.iso8608 import road_length_m

    road, period_s = config.roads.iso, config.simulation.control_period_s
    length = road_length_m(road.speed_m_s, config.simulation.duration_s, road.fade_in_m, road.n_min_cycles_m,
                           road.length_m)
    samples = length / road.speed_m_s / period_s
    if abs(samples - round(samples)) > 1e-6:
        raise UserError(f"the ISO road's period, {length:g} m at {road.speed_m_s:g} m/s, is {samples:.3f} control "
                        "periods: allowed: a whole number (choose the speed, duration or roads.iso.length_m so)")
    return int(round(samples))


def main(argv=None) -> int:
    from sim import cli

    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--vehicle", choices=("half_bus", "full_bus"), default="full_bus")
    parser.add_argument("--ctrl", default="skyhook", help="a controller with a 1 kHz sampled form (default skyhook)")
    parser.add_argument("--seeds", type=int, default=3, help="road seeds 0 .. N - 1 (default 3)")
    parser.add_argument("--duration", type=float, default=60.0, help="s (default 60, the verification's)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a config override")
    return cli.run_entry_point(PROG, parser, sys.argv[1:] if argv is None else argv, _run)


def _run(args) -> int:
    from sim.analysis.frequency import NotLinearError, sampled_loop_stable
    from sim.analysis.stationary_sampled import bus_plant, sampled_law
    from sim.config import load_config
    from sim.errors import UserError

    if not 1 <= args.seeds <= 100 or not 2.0 <= args.duration <= 3600.0:
        raise UserError(f"--seeds {args.seeds} / --duration {args.duration:g}: allowed 1..100 seeds, 2 to 3600 s")
    common = [f"run.vehicle={args.vehicle}", f"simulation.duration_s={args.duration!r}", *args.set]
    config = load_config(None, common)
    unlimited = load_config(None, [*common, "actuator.force_limit_n=null"])
    road_period_samples(config)
    plant, _ = bus_plant(unlimited)
    try:
        law, _ = sampled_law(unlimited, args.ctrl, plant.vehicle)
    except NotLinearError as error:
        raise UserError(f"--ctrl {args.ctrl!r}: {error}") from None
    if not sampled_loop_stable(plant, law):
        raise UserError(f"--ctrl {args.ctrl!r}: its 1 kHz loop is unstable; allowed: a stable one")
    per_seed = [seed_gaps(config, unlimited, args.ctrl, seed) for seed in range(args.seeds)]
    road = config.roads.iso
    print(f"The {args.vehicle}, {args.ctrl} ({', '.join(args.set) or 'the config'}), ISO {road.road_class} at "
          f"{road.speed_m_s:g} m/s, {args.duration:g}-s runs: run / the 1 kHz loop's steady state on the same road "
          "and window - 1, %: worst seat Wk / worst corner RMS travel")
    print()
    print("| window | " + " | ".join(f"seed {s}" for s in range(args.seeds)) + " |")
    print("|---|" + "---:|" * args.seeds)
    for start_s in per_seed[0][0]:
        print(f"| from {start_s:g} s | " + " | ".join(f"{g[start_s][0]:+.3f} / {g[start_s][1]:+.3f}" for g, _ in per_seed)
              + " |")
    print()
    print(f"The front-left road against its lines after 1 s: largest gap / RMS {max(r for _, r in per_seed):.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
