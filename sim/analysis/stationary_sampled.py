"""Exact stationary statistics of the bus's 1 kHz sampled loop on the two-track ISO road.

``sim.analysis.stationary`` sums the bus's continuous loop over one run's road lines; the quarter
bus's ``exact_rms`` the 1 kHz loop the simulator runs. This is the bus's 1 kHz loop: the plant
(``sim.analysis.frequency_plant.reference_plant`` of the bus, a seat output per seat) under the
controller's sampled ``VehicleLaw`` (``sim.analysis.frequency.vehicle_law``: each corner's station
law, or the whole-vehicle full_lqr, modal_skyhook, roll_skyhook), the forces held over each period,
the accelerometers one period late, the road integrated exactly within the period
(``sim.analysis.frequency.response``, sampled: exact at the samples t_k).

The wheelbase delay is exact, not a whole number of periods: on a line of angular frequency w the
rear wheel's road is the front one's sinusoid d / v later, e^(-j w d / v) W(t), a continuous-time
sinusoid like the front's, and the sampled loop's response to a sinusoid of any phase is exact. So
each track is one input, the front station's road times 1 and the rear one's times e^(-j w d / v)
(``sim.analysis.frequency.track_response``), giving each output's h_L and h_R; the right track's
line has the left's phase plus delta_k (the coherence: ``sim.analysis.stationary``'s module text):

    generator:  sum_k Gd(n_k) / L (|h_L|^2 + |h_R|^2 + 2 Re(h_L conj(h_R) e^(-j delta_k)))
    expected:   sum_k Gd(n_k) / L (|h_L|^2 + |h_R|^2 + 2 rho(n_k) Re(h_L conj(h_R)))

the cross term of two outputs likewise (``track_cross``). A seat's Wk-weighted value multiplies by
the digital Wk filter at the trace's rate. Each corner's mean actuator power is E|F v| of the jointly
Gaussian force and suspension velocity, v's response jw times the travel's (as the quarter bus's
``sim.design.verify.sampled_power``). A one-station vehicle has one road (h_R = 0): the quarter bus's
``sim.analysis.stationary.exact_rms`` generator values (tests/test_stationary_sampled.py, 1e-12).
"""

from __future__ import annotations

import math

import numpy as np

from sim.analysis import frequency as fr
from sim.analysis.stationary import RoadLines, line_cross, road_lines

CORNER_OUTPUTS = {"rms_suspension_travel_m": "suspension_travel", "rms_tyre_deflection_m": "tyre_deflection",
                  "rms_tyre_load_ratio": "dynamic_tyre_force", "rms_force_n": "force"}
POWER = "mean_actuator_power_w"


def track_responses(plant, law, frequency_hz, speed_m_s: float, ahead=None) -> tuple[dict, dict]:
    """({output: h_L}, {output: h_R}) of the sampled ``law`` on ``plant`` (every output and force of
    ``fr.response``): the response to the left track's road and to the right's, each station at its delay
    (``fr.track_weights``; ``fr.sampled_responses``); a one-station vehicle's one road is the left, and a track the
    vehicle lacks is 0. ``ahead``: a preview's force per m of a corner's own road ahead, a function of the
    frequency (``sampled_law``): each corner's feed-forward on a track is it times that corner's weight; or a
    ``sim.analysis.preview_bus.BusFeedforward`` (a rear wheel reading the front's scans): its ``forces``."""
    found = fr.tracks(plant.vehicle)
    weights = [None] if "road" in found else [fr.track_weights(plant.vehicle, found[track], frequency_hz, speed_m_s)
                                              for track in ("left", "right") if track in found]
    force_ahead = None
    if hasattr(ahead, "forces"):
        force_ahead = [ahead.forces(frequency_hz, w) for w in weights]
    elif ahead is not None:
        own = np.asarray(ahead(np.atleast_1d(frequency_hz)), dtype=complex)
        force_ahead = [own[:, None] * (np.ones((len(own), 1)) if w is None else w) for w in weights]
    responses = fr.sampled_responses(plant, law, frequency_hz, weights, force_ahead)
    if len(responses) == 1:
        responses.append({name: np.zeros_like(h) for name, h in responses[0].items()})
    return responses[0], responses[1]


def track_cross(left_i, right_i, left_k, right_k, lines: RoadLines) -> tuple[float, float]:
    """(generator, expected) E[y_i y_k] of two outputs from their track responses, summed over the lines."""
    generator, expected = line_cross(left_i, right_i, left_k, right_k, lines)
    return float(np.sum(generator)), float(np.sum(expected))


def line_values(plant, law, lines: RoadLines, speed_m_s: float, accelerations: dict,
                static_load_n: dict, ahead=None) -> dict[str, dict]:
    """{"generator": {metric: value}, "expected": {...}} of the sampled loop on ``lines`` (module text), the keys
    a run's metrics: for each {output: (RMS key, Wk RMS key)} of ``accelerations`` (the bus: each seat's
    ``seat_<s>_acc``), those two; for each station c, ``<c>_`` (none on one station) + each of ``CORNER_OUTPUTS``
    and ``POWER`` (``static_load_n[c]``: its static tyre load); ``ahead``: ``track_responses``'."""
    left, right = track_responses(plant, law, lines.frequency_hz, speed_m_s, ahead)
    squares = {"generator": {}, "expected": {}}
    powers = {"generator": {}, "expected": {}}

    def cross(i, k, weight=1.0):  # (generator, expected) E[y_i y_k], y given by (h_L, h_R) pairs
        return track_cross(i[0] * weight, i[1] * weight, k[0] * weight, k[1] * weight, lines)

    pair = lambda name: (left[name], right[name])  # noqa: E731
    for output, keys in accelerations.items():
        acc = pair(output)
        for key, weight in zip(keys, (1.0, np.sqrt(lines.wk))):
            for kind, value in zip(squares, cross(acc, acc, weight)):
                squares[kind][key] = value
    for station in plant.vehicle.stations:
        column = lambda base: plant.vehicle.column(base, station.name)  # noqa: E731
        prefix = f"{station.name}_" if station.name else ""
        for metric, base in CORNER_OUTPUTS.items():
            scale = 1.0 / static_load_n[station.name] if metric == "rms_tyre_load_ratio" else 1.0
            for kind, value in zip(squares, cross(pair(column(base)), pair(column(base)), scale)):
                squares[kind][prefix + metric] = value
        for kind, value in zip(powers, corner_power(cross, pair(column("force")), pair(column("suspension_travel")),
                                                    lines.omega)):
            powers[kind][prefix + POWER] = value
    return {kind: {**{key: math.sqrt(max(value, 0.0)) for key, value in squares[kind].items()}, **powers[kind]}
            for kind in squares}


def corner_power(moment, force, travel, omega):
    """A corner's mean actuator power E|F v| (``sim.design.exact.mean_power``), v's response jw times the travel's:
    ``force``, ``travel`` its responses as (h_L, h_R) pairs, ``moment(i, k)`` E[y_i y_k] of two such outputs (a
    number, or a tuple of them: then a power each). ``line_values``' and ``sim.design.bus_sampled``'s."""
    from sim.design.exact import mean_power

    velocity = tuple(1j * omega * h for h in travel)
    moments = (moment(force, force), moment(velocity, velocity), moment(force, velocity))
    return tuple(map(mean_power, *moments)) if isinstance(moments[0], tuple) else mean_power(*moments)


def bus_plant(config, vehicle: str | None = None):
    """(the bus's ``reference_plant`` with a ``seat_<s>_acc`` output per seat, its parameters): the plant of
    ``vehicle`` (default ``run.vehicle``) of ``config`` at its control period."""
    from models.vehicle import from_bus
    from sim.analysis.seats import seat_positions_m
    from sim.suite.vehicles import bus_parameters

    params = bus_parameters(config, vehicle)
    plant = fr.reference_plant(from_bus(params), config.simulation.control_period_s)
    return plant.with_seats(seat_positions_m(config)), params


def sampled_law(config, controller: str, vehicle):
    """(the 1 kHz ``VehicleLaw`` of ``controller`` of ``config`` on ``vehicle`` (a ``models.vehicle.Vehicle``), its
    feed-forward of the road ahead or None): each corner's station law, or a whole-vehicle one's; a preview LQR's
    feedback is the LQR's form with its discrete gain, its feed-forward each corner's own scan of its own road
    (``preview.rear: own``): ``sim.analysis.preview.ahead_force`` per m of that corner's road; with ``rear``
    wheelbase or both, the rear corners' scans the front's record (``sim.analysis.preview_bus``).

    Raises:
        sim.analysis.frequency.NotLinearError: no linear form; a preview with noise or dropouts (random scans).
    """
    from sim.analysis.frequency_forms import decoupled_law, lqr_form
    from sim.analysis.preview import ahead_force, feedforward_samples
    from sim.suite.episode import build_bus_controller
    from sim.suite.preview import sample_count

    built = build_bus_controller(config, controller)
    corners = getattr(built, "controllers", None)
    if not (corners and getattr(corners[0], "uses_preview", False)):
        return fr.vehicle_law(built, vehicle, sampled=True), None
    corners = corners * (len(vehicle.stations) if built.vectorised else 1)
    law = decoupled_law([lqr_form(c, sampled=True) for c in corners], vehicle)
    samples = sample_count(config, "iso", config.run.vehicle)
    if not samples:
        return law, None
    preview = config.preview
    if preview.noise_std_m > 0 or preview.dropout > 0:
        raise fr.NotLinearError(f"{controller}: a preview with noise or dropouts (preview.noise_std_m, "
                                "preview.dropout) has random scans, no exact sampled loop; allowed: both 0")
    if preview.rear != "own":
        from sim.analysis.preview_bus import BusFeedforward, rear_lag

        period = config.simulation.control_period_s
        lag = rear_lag(config.bus.wheelbase_m, config.roads.iso.speed_m_s, period)
        return law, BusFeedforward(corners[0], vehicle, samples, round(preview.delay_s / period), preview.rear, lag)
    used = feedforward_samples(config)
    return law, (lambda f: ahead_force(corners[0], samples, used, f)) if used else None


def exact_bus_sampled(config, seed: int | None = None, controller: str = "passive") -> dict[str, dict[str, float]]:
    """{"generator": {metric: value}, "expected": {...}} of ``controller`` (a linear one, unlimited force) on the
    bus of ``config`` (``run.vehicle``) and its two-track ISO road with the phases of ``seed`` (module text;
    arguments as ``sim.analysis.stationary.exact_seat_rms``).

    Raises:
        sim.analysis.frequency.NotLinearError: ``controller`` has no linear form.
        sim.analysis.frequency.UnstableLoopError: its 1 kHz loop is unstable.
    """
    from models import bus as mb

    plant, params = bus_plant(config)
    law, ahead = sampled_law(config, controller, plant.vehicle)
    fr.require_stable_sampled_loop(plant, law, controller)
    static = {c: forces[1] for c, forces in mb.static_spring_forces_n(params).items()}
    seats = {name: (f"{name[:-len('_acc')]}_rms_m_s2", f"{name[:-len('_acc')]}_wk_rms_m_s2")
             for name in plant.outputs if name.startswith("seat_")}
    return line_values(plant, law, road_lines(config, seed, params), config.roads.iso.speed_m_s, seats, static, ahead)


# -- python -m sim.analysis.stationary_sampled: the continuous and the sampled loop side by side -----------
PROG = "python -m sim.analysis.stationary_sampled"
DEFAULT_CONTROLLERS = "skyhook,hybrid,pd,pid,lqr,full_lqr,modal_skyhook"


def table(config, controllers, seed: int | None = None) -> str:
    """The worst seat's Wk and the worst corner's travel, tyre load and force of each linear ``controllers`` on the
    config's bus and road with the phases of ``seed``: the continuous loop's generator value
    (``sim.analysis.stationary``; "-" for a preview LQR with a scan, which has none) beside the sampled loop's
    (``exact_bus_sampled``), unlimited force."""
    from sim.analysis.stationary import CORNER_METRICS, exact_corner_rms, exact_seat_rms
    from sim.design.verify import bus_worst

    names = ("wk_rms_body_acc_m_s2", *CORNER_METRICS)
    labels = ("seat Wk m/s^2", "travel m", "tyre load", "force N")
    lines = ["| controller | " + " | ".join(f"{k}: continuous | {k}: 1 kHz | {k}: 1 kHz / continuous - 1" for k in labels)
             + " |", "|---|" + "---|---|---|" * len(names)]
    for name in controllers:
        sampled = bus_worst(exact_bus_sampled(config, seed, name)["generator"], config)
        try:
            seats = exact_seat_rms(config, seed, name)
            continuous = {f"seat_{s}_wk_rms_m_s2": v["wk_rms_m_s2"] for s, v in seats.items()}
            continuous.update({f"{c}_{m}": v[m] for c, v in exact_corner_rms(config, seed, name).items()
                               for m in CORNER_METRICS})
            continuous = bus_worst(continuous, config)
        except fr.NotLinearError:  # the preview LQR with a scan: its feed-forward is on the sampled loop only
            continuous = dict.fromkeys(names)
        cells = [("-" if continuous[n] is None else f"{continuous[n]:.5g}") + f" | {sampled[n]:.5g} | "
                 + (f"{sampled[n] / continuous[n] - 1:+.2%}" if continuous[n] else "-") for n in names]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    import sys

    from sim import cli

    parser = cli.ArgumentParser(prog=PROG, description="The bus's exact stationary values: continuous and 1 kHz loop.")
    parser.add_argument("--vehicle", choices=("half_bus", "full_bus"), default="full_bus")
    parser.add_argument("--ctrl", default=DEFAULT_CONTROLLERS, help=f"comma-separated linear controllers "
                                                                    f"(default {DEFAULT_CONTROLLERS})")
    parser.add_argument("--seed", type=cli.seed, default=0, help="the road's phases (default 0)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a config override")
    return cli.run_entry_point(PROG, parser, sys.argv[1:] if argv is None else argv, _run)


def _run(args) -> int:
    from sim.config import load_config
    from sim.errors import UserError

    config = load_config(None, ["actuator.force_limit_n=null", "simulation.duration_s=60", *args.set,
                                f"run.vehicle={args.vehicle}"])
    plant, _ = bus_plant(config)
    names = [n for n in args.ctrl.split(",") if n] or [""]
    for name in names:  # every controller checked before any work: one line naming it
        try:
            law = sampled_law(config, name, plant.vehicle)[0]
        except fr.NotLinearError as error:
            raise UserError(f"--ctrl {name!r}: {error}") from None
        if not fr.sampled_loop_stable(plant, law):
            raise UserError(f"--ctrl {name!r}: its 1 kHz loop is unstable with these gains; allowed: a stable one")
    road = config.roads.iso
    print(f"The {args.vehicle} on ISO {road.road_class} at {road.speed_m_s:g} m/s, the {config.simulation.duration_s:g}-s "
          f"road of seed {args.seed} (its lines), unlimited force: worst seat, worst corner")
    print()
    print(table(config, names, args.seed))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
