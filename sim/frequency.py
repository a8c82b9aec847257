"""``python -m sim.frequency``: closed-loop frequency response of linear controllers, figures and CSV.

For each controller of ``--ctrl`` (comma-separated; linear ones only: passive, p, pi, pd, pid,
skyhook, groundhook, hybrid, lqr, or a plugin that declares ``linear_form``; on the half and
full bus also full_lqr, modal_skyhook and roll_skyhook), the responses from the road to the
outputs, from the MuJoCo model linearised about rest (``sim.analysis.frequency``). The quarter
bus (``--vehicle quarter_bus``, the default config's): from the road (displacement W and
velocity W') to the body acceleration, the suspension travel, the dynamic tyre force and the
tyre deflection, each controller's continuous loop checked against Appendix A solved with
python-control, and the sampled loop against a simulated sine (``--check-sine``). The half and
full bus: from each track (the half bus's left; the full bus's left and right, the rear wheels
wheelbase / ``--speed`` later) to the heave, pitch and roll, each seat's Wk-weighted
acceleration, each corner's body acceleration, travel, tyre force, tyre deflection and force,
each continuous loop checked against the same law on the reference's state matrices
(``sim.analysis.frequency_reference``). Two loops: ``sampled``, the 1 kHz discrete loop the
simulator runs (exact at the samples), and ``continuous``, the usual approximation. Writes into
``--out DIR`` (default ``runs/frequency``): ``transmissibility.png``, ``bode.png`` and
``frequency_response.csv`` (``sim.analysis.frequency_files``). The force limit is not part of a
linear model: these are the unlimited actuator's responses.
"""

from __future__ import annotations

import math
import pathlib
import sys

from sim import cli, outputs

PROG = "python -m sim.frequency"
DEFAULT_CONTROLLERS = "passive,skyhook,lqr,pd"


MIN_FREQUENCY_HZ = 1e-4  # a period of 2.8 h: below it |Y1/W| = |body_acc| / omega^2 is rounding, not a response


def check_band(fmin_hz: float, fmax_hz: float, control_period_s: float) -> None:
    """Refuses a band outside what the loop can mean (UserError, one line): the sampled loop is periodic
    in frequency above the Nyquist frequency of the control period (what lies there is its alias), and
    the displacement responses divide by omega^2, which overflows or underflows far out."""
    from sim.errors import UserError

    nyquist_hz = 0.5 / control_period_s
    if not fmax_hz <= nyquist_hz:
        raise UserError(f"--fmax {fmax_hz!r}: above the Nyquist frequency of simulation.control_period_s "
                        f"({nyquist_hz:g} Hz at {control_period_s:g} s), where the sampled loop only repeats itself; "
                        f"allowed: fmax <= {nyquist_hz:g} Hz")
    if not fmin_hz >= MIN_FREQUENCY_HZ:
        raise UserError(f"--fmin {fmin_hz!r}: below {MIN_FREQUENCY_HZ:g} Hz the responses are rounding; "
                        f"allowed: fmin >= {MIN_FREQUENCY_HZ:g} Hz")


def build_parser() -> cli.ArgumentParser:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--ctrl", default=DEFAULT_CONTROLLERS, metavar="A,B,...",
                        help=f"linear controllers, comma-separated (default {DEFAULT_CONTROLLERS})")
    parser.add_argument("--out", type=pathlib.Path, metavar="DIR", default=pathlib.Path("runs/frequency"),
                        help="output folder (default runs/frequency)")
    parser.add_argument("--config", type=pathlib.Path, metavar="FILE", help="YAML config laid over configs/default.yaml")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                        help="override one config value (repeatable)")
    parser.add_argument("--plugin", action="append", default=[], metavar="MODULE|FILE.py",
                        help="import a module that registers your own controller (repeatable)")
    parser.add_argument("--fmin", type=float, default=0.1, metavar="HZ", help="lowest frequency (default 0.1 Hz)")
    parser.add_argument("--fmax", type=float, default=100.0, metavar="HZ", help="highest frequency (default 100 Hz)")
    parser.add_argument("--points", type=int, default=400, metavar="N", help="frequencies, log-spaced (default 400)")
    parser.add_argument("--vehicle", help="quarter_bus | half_bus | full_bus (default: run.vehicle of the config)")
    parser.add_argument("--speed", type=float, metavar="M/S",
                        help="the bus's speed, which sets the rear wheels' delay (default roads.iso.speed_m_s)")
    parser.add_argument("--check-sine", action="store_true",
                        help="also simulate sine roads at 1, 6.8 and 20 Hz and compare with the sampled loop")
    return parser


def main(argv: list[str] | None = None) -> int:
    return cli.run_entry_point(PROG, build_parser(), argv, _run)


def _run(args) -> int:
    from sim.analysis import frequency as fr
    from sim.config import load_config
    from sim.errors import UserError
    from sim.suite.episode import build_vehicle_controller

    for plugin in args.plugin:
        cli.load_plugin(plugin)
    names = [name.strip() for name in args.ctrl.split(",") if name.strip()]
    if not names:
        raise UserError("--ctrl: name at least one controller")
    if not (args.fmin > 0 and args.fmax > args.fmin):
        raise UserError(f"--fmin {args.fmin!r} --fmax {args.fmax!r}: need 0 < fmin < fmax")
    if args.points < 2:
        raise UserError(f"--points {args.points!r}: must be >= 2")
    from sim import limits

    limits.check_count(f"--points {args.points}", args.points, 100_000, "frequencies")  # before any work
    overrides = args.overrides + ([f"run.vehicle={args.vehicle}"] if args.vehicle else [])
    config = load_config(args.config, overrides)
    check_band(args.fmin, args.fmax, config.simulation.control_period_s)
    if args.speed is not None and not (math.isfinite(args.speed) and args.speed > 0):
        raise UserError(f"--speed {args.speed!r}: must be a finite number > 0 (m/s)")
    if config.run.vehicle != "quarter_bus" and args.check_sine:
        raise UserError(f"--check-sine: the quarter bus's only; the {config.run.vehicle}'s sampled loop is held to "
                        "simulated sines by tests/test_frequency_vehicles.py")
    plant = fr.linearise_config(config)
    forms = {}
    for name in names:
        controller = build_vehicle_controller(config, name)
        try:
            forms[name] = (controller, fr.vehicle_law(controller, plant.vehicle, sampled=False),
                           fr.vehicle_law(controller, plant.vehicle, sampled=True))
        except fr.NotLinearError as error:
            raise UserError(f"--ctrl {name}: {error}") from None
    outputs.check_output_dir(args.out)
    if config.run.vehicle == "quarter_bus":
        return _quarter_bus(args, config, plant, forms)
    return _vehicle(args, config, plant, forms)


def _quarter_bus(args, config, plant, forms) -> int:
    import numpy as np

    from sim.analysis import frequency as fr
    from sim.analysis import frequency_files as files
    from sim.analysis.frequency_reference import reference_difference

    simulation = config.simulation
    frequency = np.logspace(math.log10(args.fmin), math.log10(args.fmax), args.points)
    rate = 1.0 / simulation.control_period_s
    resonance = fr.resonances_hz(plant)
    print(f"quarter bus linearised from MuJoCo (config {config.source}); control period "
          f"{simulation.control_period_s * 1000:g} ms; the force limit is not part of a linear model")
    print(f"passive modes: body {resonance['body']:.3f} Hz, wheel hop {resonance['wheel_hop']:.3f} Hz")
    print("| controller | closed-loop modes Hz (damping) | vs Appendix A (python-control) | "
          "sampled vs continuous, max below 20 Hz | sampled loop |")
    print("|---|---|---:|---:|---|")
    responses = {}
    for name, (controller, continuous, sampled) in forms.items():
        responses[name] = {
            loop: {kind: fr.response(plant, form, frequency, kind) for kind in ("displacement", "velocity")}
            for loop, form in (("sampled", sampled), ("continuous", continuous))}
        modes = fr.closed_loop_modes(plant, continuous)
        try:
            reference = f"{reference_difference(config.plant, controller, plant, frequency):.1e}"
        except ImportError:
            reference = "not checked: python-control (the dev extra) not installed"
        except fr.NotLinearError:
            reference = "no reference (plugin)"
        low = frequency <= 20.0
        gap = max(float(np.max(np.abs(responses[name]["sampled"]["displacement"][k][low]
                                      / responses[name]["continuous"]["displacement"][k][low] - 1)))
                  for k in fr.OUTPUTS[:3])
        stable = "stable" if fr.sampled_loop_stable(plant, sampled) else "UNSTABLE"
        mode_text = ", ".join(f"{f:.2f} ({z:.2f})" for f, z in modes)
        print(f"| {name} | {mode_text} | {reference} | {gap:.2%} | {stable} |")
    _print_peaks(plant, forms, resonance["body"], args.fmin, args.fmax)
    if args.check_sine:
        _check_sine(config, forms, plant)

    with outputs.staged_output_dir(args.out, PROG) as staging:
        (staging / "frequency_response.csv").write_text(files.quarter_csv(frequency, responses,
                                                                          fr.wk_gain(frequency, rate)))
        files.quarter_figures(staging, frequency, responses, resonance, config.plant, fr.wk_gain(frequency))
    print(f"wrote {args.out}/transmissibility.png, bode.png, frequency_response.csv")
    return 0


def _print_peaks(plant, forms, body_hz: float, fmin: float, fmax: float) -> None:
    """Each controller's body transmissibility peak, located on the response (not read off the grid)."""
    from sim.analysis import frequency as fr

    print(f"\nbody transmissibility |Y1/W|, 1 kHz sampled loop: its peak in [{fmin:g}, {fmax:g}] Hz, located "
          f"by a bounded minimiser on the response (not read off the grid), and its value at the passive "
          f"body mode, {body_hz:.3f} Hz")
    print("| controller | peak | at Hz | at the body mode |")
    print("|---|---:|---:|---:|")
    for name, (_, _, sampled) in forms.items():
        peak_hz, peak = fr.transmissibility_peak(plant, sampled, fmin, fmax)
        print(f"| {name} | {peak:.4g} | {peak_hz:.4f} | {fr.body_transmissibility(plant, sampled, body_hz)[0]:.4g} |")


def _vehicle(args, config, plant, forms) -> int:
    """Half and full bus: each track's responses, the table against the reference's plant, the peaks, the files."""
    import numpy as np

    from models import bus as mb
    from sim.analysis import frequency as fr
    from sim.analysis import frequency_files as files
    from sim.analysis import reference
    from sim.analysis.frequency_plant import BODY_OUTPUTS
    from sim.analysis.frequency_reference import vehicle_reference_difference
    from sim.analysis.seats import seat_positions_m
    from sim.suite.vehicles import bus_parameters

    simulation, vehicle = config.simulation, plant.vehicle
    speed = config.roads.iso.speed_m_s if args.speed is None else args.speed
    seats = seat_positions_m(config)
    plant = plant.with_seats(seats)
    frequency = np.logspace(math.log10(args.fmin), math.log10(args.fmax), args.points)
    rate = 1.0 / simulation.control_period_s
    wk = fr.wk_response(frequency, rate)
    tracks = fr.tracks(vehicle)
    title = vehicle.name.replace("_", " ")
    print(f"{title} linearised from MuJoCo (config {config.source}); control period "
          f"{simulation.control_period_s * 1000:g} ms; tracks: {', '.join(tracks)}, the rear wheels "
          f"{max(s.x_m for s in vehicle.stations) - min(s.x_m for s in vehicle.stations):g} m behind the front ones "
          f"at {speed:g} m/s; the force limit is not part of a linear model")
    modes = reference.modes(vehicle)
    print("passive modes (sim.analysis.reference): " + ", ".join(f"{m.name} {m.frequency_hz:.3f} Hz" for m in modes))
    print("| controller | slowest closed-loop modes Hz (damping) | vs the reference's state matrices | "
          "sampled vs continuous below 20 Hz, of the largest | sampled loop |")
    print("|---|---|---:|---:|---|")
    responses = {}
    body = [BODY_OUTPUTS[d] for d in vehicle.body_dofs]
    compared = [o for o in plant.outputs if not o.startswith(("seat_", "tyre_deflection"))]
    for name, (_, continuous, sampled) in forms.items():
        responses[name] = {loop: {track: _weighted(fr.track_response(plant, form, frequency, stations, speed), wk)
                                  for track, stations in tracks.items()}
                           for loop, form in (("sampled", sampled), ("continuous", continuous))}
        low = frequency <= 20.0
        gap = max(float(np.max(np.abs(responses[name]["sampled"][t][k][low] - responses[name]["continuous"][t][k][low])
                               / np.max(np.abs(responses[name]["continuous"][t][k][low]))))
                  for t in tracks for k in compared)  # over each output's largest: a track's wheels cancel at some f
        mode_text = ", ".join(f"{f:.2f} ({z:.2f})" for f, z in fr.closed_loop_modes(plant, continuous)[:4])
        reference_text = f"{vehicle_reference_difference(plant, continuous, frequency):.1e}"
        stable = "stable" if fr.sampled_loop_stable(plant, sampled) else "UNSTABLE"
        print(f"| {name} | {mode_text} | {reference_text} | {gap:.2%} | {stable} |")
    print(f"\nbody transmissibility to each track, 1 kHz sampled loop: the peak in [{args.fmin:g}, {args.fmax:g}] Hz "
          "of |Z/W| (heave), |theta/W| and |phi/W| (pitch and roll, mrad/m), located by a bounded minimiser on "
          "the response (not read off the grid)")
    header = [f"{dof} peak | at Hz" for dof in vehicle.body_dofs]
    print(f"| controller | track | {' | '.join(header)} |")
    print("|---|---|" + "---:|---:|" * len(body))
    for name, (_, _, sampled) in forms.items():
        for track, stations in tracks.items():
            cells = []
            for output, scale in zip(body, (1.0, 1000.0, 1000.0)):
                def magnitude(f, output=output, stations=stations):
                    f = np.atleast_1d(np.asarray(f, dtype=float))
                    value = fr.track_response(plant, sampled, f, stations, speed)[output]
                    return np.abs(value) / (2 * math.pi * f) ** 2
                peak_hz, peak = fr.peak(magnitude, args.fmin, args.fmax)
                cells += [f"{peak * scale:.4g}", f"{peak_hz:.4f}"]
            print(f"| {name} | {track} | {' | '.join(cells)} |")
    static = {c: forces[1] for c, forces in mb.static_spring_forces_n(bus_parameters(config)).items()}
    marks = [(m.name, m.frequency_hz) for m in modes if m.name in vehicle.body_dofs]
    with outputs.staged_output_dir(args.out, PROG) as staging:
        (staging / "frequency_response.csv").write_text(files.vehicle_csv(frequency, responses, np.abs(wk)))
        files.vehicle_figures(staging, frequency, responses, vehicle, static, marks)
    print(f"wrote {args.out}/transmissibility.png, bode.png, frequency_response.csv")
    return 0


def _weighted(response: dict, wk) -> dict:
    """A track's response with each seat's acceleration through the digital Wk filter (``seat_<s>_wk_acc``)."""
    return {(f"{k.removesuffix('_acc')}_wk_acc" if k.startswith("seat_") else k): (v * wk if k.startswith("seat_")
                                                                                  else v)
            for k, v in response.items()}


def _check_sine(config, forms, plant) -> None:
    """Simulates W = A sin(2 pi f t) and fits the samples after 2 s (module text of sim.analysis.frequency)."""
    import numpy as np

    from sim.analysis import frequency as fr
    from sim.roads.profiles import SineRoad
    from sim.suite.fast_episode import run_fast_episode

    print("\nsine roads (1 mm, unlimited force; run until the slowest closed-loop mode has decayed by e^-8, "
          "fit over the last 2 s): |simulated / predicted - 1|")
    print("| controller | run s | f Hz | output | sampled loop | continuous loop |")
    print("|---|---:|---:|---|---:|---:|")
    for name, (_, continuous, sampled) in forms.items():
        decay = min(-fr.closed_loop_poles(plant, continuous).real)
        duration = float(min(120.0, 2.0 + 8.0 / decay))
        run = config.replace(
            simulation=type(config.simulation)(**{**config.simulation.__dict__, "duration_s": duration}),
            actuator=type(config.actuator)(**{**config.actuator.__dict__, "force_limit_n": None}))
        for f in (1.0, 6.8, 20.0):
            result = run_fast_episode(run, name, "step", 0, road_profile=SineRoad(0.001, f))
            trace = result.trace
            window = trace.t >= duration - 2.0
            series = sine_outputs(trace, config.plant)
            predicted = {loop: fr.response(plant, form, [f]) for loop, form in
                         (("sampled", sampled), ("continuous", continuous))}
            for output in fr.OUTPUTS[:3]:
                simulated = fr.sine_fit(trace.t[window], series[output][window], f) / (-1j * 0.001)
                print(f"| {name} | {duration:.0f} | {f:g} | {output} | "
                      f"{abs(simulated / predicted['sampled'][output][0] - 1):.1e} | "
                      f"{abs(simulated / predicted['continuous'][output][0] - 1):.1e} |")
    del np


def sine_outputs(trace, plant) -> dict:
    """The outputs of ``sim.analysis.frequency.OUTPUTS`` from a trace's columns."""
    return {
        "body_acc": trace.body_acc,
        "suspension_travel": trace.Y1 - trace.Y2,
        "dynamic_tyre_force": plant.k2 * (trace.W - trace.Y2) + plant.c2 * (trace.W_dot - trace.Y2_dot),
        "tyre_deflection": trace.Y2 - trace.W,
    }


if __name__ == "__main__":
    sys.exit(main())
