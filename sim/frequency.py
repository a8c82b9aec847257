"""``python -m sim.frequency``: closed-loop frequency response of linear controllers, figures and CSV.

For each controller of ``--ctrl`` (comma-separated; linear ones only: passive, p, pi, pd, pid,
skyhook, groundhook, hybrid, lqr, or a plugin that declares ``linear_form``), the responses from
the road (displacement W and velocity W') to the body acceleration, the suspension travel, the
dynamic tyre force and the tyre deflection, from the MuJoCo model linearised about rest
(``sim.analysis.frequency``). Two loops: ``sampled``, the 1 kHz discrete loop the simulator
runs (exact at the samples), and ``continuous``, the usual approximation. Each controller's
continuous loop is checked against Appendix A solved with python-control, and the sampled
loop against a simulated sine (``--check-sine``). Writes into ``--out DIR``
(default ``runs/frequency``): ``transmissibility.png``, ``bode.png`` and ``frequency_response.csv``.
The force limit is not part of a linear model: these are the unlimited actuator's responses.
"""

from __future__ import annotations

import csv
import io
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
    parser.add_argument("--check-sine", action="store_true",
                        help="also simulate sine roads at 1, 6.8 and 20 Hz and compare with the sampled loop")
    return parser


def main(argv: list[str] | None = None) -> int:
    return cli.run_entry_point(PROG, build_parser(), argv, _run)


def _run(args) -> int:
    import numpy as np

    from sim.analysis import frequency as fr
    from sim.config import check_quarter_bus, load_config
    from sim.errors import UserError
    from sim.suite.episode import build_controller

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
    config = load_config(args.config, args.overrides)
    check_quarter_bus(config, "python -m sim.frequency")
    simulation = config.simulation
    check_band(args.fmin, args.fmax, simulation.control_period_s)
    plant = fr.linearise(config.plant, simulation.control_period_s, simulation.timestep_s, simulation.integrator)
    forms = {}
    for name in names:
        controller = build_controller(config, name)
        try:
            forms[name] = (controller, fr.linear_form(controller, sampled=False), fr.linear_form(controller, sampled=True))
        except fr.NotLinearError as error:
            raise UserError(f"--ctrl {name}: {error}") from None
    outputs.check_output_dir(args.out)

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
        modes = fr.modes_of(fr._continuous_loop(plant, continuous)[0])  # noqa: SLF001
        try:
            reference = f"{fr.reference_difference(config.plant, controller, plant, frequency):.1e}"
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
        (staging / "frequency_response.csv").write_text(_csv(frequency, responses, fr.wk_gain(frequency, rate)))
        _figures(staging, frequency, responses, resonance, config.plant, fr.wk_gain(frequency))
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


def _csv(frequency, responses, wk) -> str:
    import numpy as np

    from sim.analysis.frequency import OUTPUT_UNITS, OUTPUTS

    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    header = ["controller", "loop", "frequency_hz", "wk_gain"]
    for output in OUTPUTS:
        unit = OUTPUT_UNITS[output]
        header += [f"{output}_per_m_road ({unit}/m)", f"{output}_phase_deg",
                   f"{output}_per_m_s_road_rate ({unit}/(m/s))"]
    writer.writerow(header)
    for name, loops in responses.items():
        for loop, kinds in loops.items():
            for i, f in enumerate(frequency):
                row = [name, loop, f"{f:.6g}", f"{wk[i]:.6g}"]
                for output in OUTPUTS:
                    value = kinds["displacement"][output][i]
                    row += [f"{abs(value):.8g}", f"{math.degrees(np.angle(value)):.4f}",
                            f"{abs(kinds['velocity'][output][i]):.8g}"]
                writer.writerow(row)
    return buffer.getvalue()


def _figures(folder, frequency, responses, resonance, plant, wk) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    omega = 2 * math.pi * frequency
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]

    def mark(ax):
        for label, f in (("body", resonance["body"]), ("wheel hop", resonance["wheel_hop"])):
            ax.axvline(f, color="0.6", lw=0.8, ls="--")
            ax.text(f, 1.0, f" {label}\n {f:.2f} Hz", transform=ax.get_xaxis_transform(), fontsize=7,
                    va="top", color="0.35")

    panels = (
        ("body acceleration per road rate |Y1''/W'|, 1/s", lambda r: np.abs(r["velocity"]["body_acc"])),
        ("body transmissibility |Y1/W|", lambda r: np.abs(r["displacement"]["body_acc"]) / omega**2),
        ("suspension travel |(Y1-Y2)/W|", lambda r: np.abs(r["displacement"]["suspension_travel"])),
        ("dynamic tyre force |Ft/(k2 W)|", lambda r: np.abs(r["displacement"]["dynamic_tyre_force"]) / plant.k2),
    )
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharex=True)
    for ax, (title, value) in zip(axes.flat, panels):
        for colour, (name, loops) in zip(colours, responses.items()):
            ax.loglog(frequency, value(loops["sampled"]), color=colour, lw=1.6, label=f"{name}")
            ax.loglog(frequency, value(loops["continuous"]), color=colour, lw=0.8, ls=":")
        ax.set_title(title, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        mark(ax)
    weighting = axes[0, 0].twinx()
    weighting.semilogx(frequency, wk, color="k", lw=1.0, ls="-.", label="ISO 2631-1 Wk (right axis)")
    weighting.set_ylabel("|Wk|")
    weighting.set_ylim(0, 1.2)
    weighting.legend(loc="lower left", fontsize=8)
    axes[0, 1].legend(fontsize=8, title="solid: 1 kHz sampled loop; dotted: continuous", title_fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel("frequency, Hz")
    fig.suptitle("Quarter bus, closed loop from the linearised MuJoCo model (unlimited actuator)")
    fig.tight_layout()
    fig.savefig(folder / "transmissibility.png", dpi=120)
    plt.close(fig)

    fig, axes = plt.subplots(2, 3, figsize=(13, 7), sharex=True)
    outputs = (("body_acc", "Y1''/W, (m/s^2)/m"), ("suspension_travel", "(Y1-Y2)/W"),
               ("dynamic_tyre_force", "Ft/W, N/m"))
    for column, (output, label) in enumerate(outputs):
        for colour, (name, loops) in zip(colours, responses.items()):
            value = loops["sampled"]["displacement"][output]
            axes[0, column].semilogx(frequency, 20 * np.log10(np.abs(value)), color=colour, label=name)
            axes[1, column].semilogx(frequency, np.degrees(np.unwrap(np.angle(value))), color=colour)
        axes[0, column].set_title(f"{label}: gain, dB", fontsize=10)
        axes[1, column].set_title("phase, degrees", fontsize=10)
        axes[1, column].set_xlabel("frequency, Hz")
        for ax in axes[:, column]:
            ax.grid(True, which="both", alpha=0.3)
            mark(ax)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Bode: road displacement to each output, 1 kHz sampled loop (unlimited actuator)")
    fig.tight_layout()
    fig.savefig(folder / "bode.png", dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
