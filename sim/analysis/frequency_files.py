"""What ``python -m sim.frequency`` writes: ``frequency_response.csv``, ``transmissibility.png`` and ``bode.png``.

The quarter bus's CSV has, per controller, loop and frequency, each output's magnitude and
phase per metre of road and its magnitude per m/s of road rate (``quarter_csv``). A vehicle of
N stations has one magnitude and one phase column per track -> output pair (``vehicle_csv``),
the outputs named by ``models.vehicle.Vehicle.column`` (``suspension_travel_fl``), a seat's
through the digital Wk filter the metrics run (``seat_<s>_wk_acc``). ``responses`` is
{controller: {loop: {track: {output: complex array}}}} (the quarter bus: {loop: {kind: {output}}}).
"""

from __future__ import annotations

import csv
import io
import math

import numpy as np

from sim.analysis.frequency_plant import OUTPUT_UNITS, OUTPUTS, output_unit


def quarter_csv(frequency, responses, wk) -> str:
    """The quarter bus's table (module text)."""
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


def column_names(output: str, track: str) -> tuple[str, str]:
    """The magnitude and phase columns of ``track`` -> ``output`` in ``vehicle_csv``."""
    unit = "N" if output.startswith("force") else "m/s^2" if output.endswith("_wk_acc") else output_unit(output)
    return f"{output}_per_m_{track}_track ({unit}/m)", f"{output}_{track}_track_phase_deg"


def vehicle_csv(frequency, responses, wk) -> str:
    """A vehicle of N stations: one magnitude and one phase column per track -> output pair (module text)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    first = next(iter(next(iter(responses.values())).values()))  # one loop's {track: {output: values}}
    pairs = [(track, output) for track, outputs in first.items() for output in outputs]
    writer.writerow(["controller", "loop", "frequency_hz", "wk_gain",
                     *[name for track, output in pairs for name in column_names(output, track)]])
    for name, loops in responses.items():
        for loop, by_track in loops.items():
            for i, f in enumerate(frequency):
                row = [name, loop, f"{f:.6g}", f"{wk[i]:.6g}"]
                for track, output in pairs:
                    value = by_track[track][output][i]
                    row += [f"{abs(value):.8g}", f"{math.degrees(np.angle(value)):.4f}"]
                writer.writerow(row)
    return buffer.getvalue()


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _mark(ax, marks) -> None:
    for label, f in marks:
        ax.axvline(f, color="0.6", lw=0.8, ls="--")
        ax.text(f, 1.0, f" {label}\n {f:.2f} Hz", transform=ax.get_xaxis_transform(), fontsize=7, va="top",
                color="0.35")


def _bode_trace(axes, column, frequency, value, **style) -> None:
    """One response's gain (dB, top row) and unwrapped phase (degrees, bottom row) in ``column``."""
    label = style.pop("label", None)
    axes[0, column].semilogx(frequency, 20 * np.log10(np.abs(value)), label=label, **style)
    axes[1, column].semilogx(frequency, np.degrees(np.unwrap(np.angle(value))), **style)


def _bode_column(axes, column, label, marks) -> None:
    """A Bode column's titles, axis label, grids and marked frequencies."""
    axes[0, column].set_title(f"{label}: gain, dB", fontsize=10)
    axes[1, column].set_title("phase, degrees", fontsize=10)
    axes[1, column].set_xlabel("frequency, Hz")
    for ax in axes[:, column]:
        ax.grid(True, which="both", alpha=0.3)
        _mark(ax, marks)


def quarter_figures(folder, frequency, responses, resonance, plant, wk) -> None:
    """The quarter bus's ``transmissibility.png`` (four panels) and ``bode.png``."""
    plt = _pyplot()
    omega = 2 * math.pi * frequency
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    marks = (("body", resonance["body"]), ("wheel hop", resonance["wheel_hop"]))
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
        _mark(ax, marks)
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
            _bode_trace(axes, column, frequency, loops["sampled"]["displacement"][output], color=colour, label=name)
        _bode_column(axes, column, label, marks)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Bode: road displacement to each output, 1 kHz sampled loop (unlimited actuator)")
    fig.tight_layout()
    fig.savefig(folder / "bode.png", dpi=120)
    plt.close(fig)


def vehicle_figures(folder, frequency, responses, vehicle, static_tyre_n, marks) -> None:
    """A vehicle of N stations: ``transmissibility.png`` (heave, pitch, roll, the worst seat's Wk-weighted
    acceleration, the largest travel and tyre load over the corners, each track a line style) and
    ``bode.png`` (heave, pitch, roll per track)."""
    plt = _pyplot()
    omega = 2 * math.pi * frequency
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    styles = {"left": "-", "right": "--"}
    stations = vehicle.station_names

    def largest(r, base, scale=None):
        return np.max([np.abs(r[vehicle.column(base, s)]) / (1.0 if scale is None else scale[s])
                       for s in stations], axis=0)

    def seats(r):
        values = [np.abs(v) for k, v in r.items() if k.endswith("_wk_acc")]
        return np.max(values, axis=0) if values else np.full(len(frequency), np.nan)

    panels = [("heave |Z/W|", lambda r: np.abs(r["Z_acc"]) / omega**2),
              ("pitch |theta/W|, rad/m", lambda r: np.abs(r["pitch_acc"]) / omega**2)]
    if "roll" in vehicle.body_dofs:
        panels.append(("roll |phi/W|, rad/m", lambda r: np.abs(r["roll_acc"]) / omega**2))
    panels += [("worst seat, Wk-weighted |a_w/W|, (m/s^2)/m", seats),
               ("largest suspension travel |(Y1-Y2)/W|", lambda r: largest(r, "suspension_travel")),
               ("largest dynamic tyre load |Ft/W| / static load, 1/m",
                lambda r: largest(r, "dynamic_tyre_force", static_tyre_n))]
    fig, axes = plt.subplots(2, 3, figsize=(14, 7.5), sharex=True)
    for ax, (title, value) in zip(axes.flat, panels):
        for colour, (name, loops) in zip(colours, responses.items()):
            for track, outputs in loops["sampled"].items():
                ax.loglog(frequency, value(outputs), color=colour, lw=1.4, ls=styles.get(track, "-"),
                          label=f"{name}, {track} track")
        ax.set_title(title, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        _mark(ax, marks)
    for ax in axes.flat[len(panels):]:
        ax.set_visible(False)
    axes[0, 0].legend(fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel("frequency, Hz")
    title = vehicle.name.replace("_", " ").capitalize()
    fig.suptitle(f"{title}, closed loop from the linearised MuJoCo model, 1 kHz sampled loop (unlimited actuator)")
    fig.tight_layout()
    fig.savefig(folder / "transmissibility.png", dpi=120)
    plt.close(fig)

    body = [("Z_acc", "Z''/W, (m/s^2)/m"), ("pitch_acc", "theta''/W, (rad/s^2)/m")]
    if "roll" in vehicle.body_dofs:
        body.append(("roll_acc", "phi''/W, (rad/s^2)/m"))
    fig, axes = plt.subplots(2, len(body), figsize=(4.5 * len(body), 7), sharex=True, squeeze=False)
    for column, (output, label) in enumerate(body):
        for colour, (name, loops) in zip(colours, responses.items()):
            for track, outputs in loops["sampled"].items():
                _bode_trace(axes, column, frequency, outputs[output], color=colour, ls=styles.get(track, "-"),
                            label=f"{name}, {track}")
        _bode_column(axes, column, label, marks)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"Bode: each track's road displacement to the body, 1 kHz sampled loop (unlimited actuator)")
    fig.tight_layout()
    fig.savefig(folder / "bode.png", dpi=120)
    plt.close(fig)
