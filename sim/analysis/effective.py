"""The spring and damper a controller adds (issue 24): ``python -m sim.analysis.effective``.

A controller's force on a run, fitted by least squares as a spring and a damper across the strut
of each wheel station s:

    F_s(t) ~ -k_eff_s d_s(t) - c_eff_s d_s'(t) + f0_s,    d_s = Y1_s - Y2_s (the deflection)

with the fit's R^2 and its relative RMS residual rms(F - fit) / rms(F). The passive vehicle with
those springs and dampers added (k1 + k_eff, c1 + c_eff at every station: ``plant.k1`` /
``plant.c1`` on the quarter bus, ``bus.corners.<s>.k1`` / ``.c1`` on the bus) then runs the same
road beside the controller: where its comfort equals the controller's, the added spring and damper
explain the controller's comfort loss against the passive vehicle. The share explained is
(equivalent - passive) / (controller - passive) of the Wk-weighted RMS body acceleration (the worst
seat on the bus); the spring alone (k1 + k_eff, c1 kept) runs too: the share the stiffness explains.
A fitted k1 + k_eff <= 0 or c1 + c_eff <= 0 is no passive spring or damper (the config refuses it):
that run is not made, and the table says "not run".

Each episode is ``sim.suite.fast_episode`` (bit for bit ``python -m sim.run``'s), on
``configs/default.yaml`` (the 20 kN actuator, 1 kHz control, RK4 at 1 ms).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from sim import cli
from sim.analysis.report import pipe_table, road_tables

PROG = "python -m sim.analysis.effective"
# (label, controller, overrides): "nn untrained" is the network with its random initial weights
# (``controllers.nn.weights: null``, the seed of ``controllers.nn``), learning on line as shipped.
CONTROLLERS = (("p", "p", ()), ("pd", "pd", ()), ("pid", "pid", ()), ("nn (shipped)", "nn", ()),
               ("nn (untrained)", "nn", ("controllers.nn.weights=null",)))
# (label, road, overrides): the 0.1 m step, the 0.08 m x 3 m bump at 10 m/s, ISO 8608 class C at 20 m/s.
VEHICLES = ("quarter_bus", "full_bus")
DURATION_S = 5.0


@dataclass(frozen=True)
class SpringDamperFit:
    """F ~ -stiffness_n_m d - damping_n_s_m d' + offset_n, fitted over a run."""

    stiffness_n_m: float
    damping_n_s_m: float
    offset_n: float
    r_squared: float  # 1 - SS_res / SS_tot (about the mean force)
    relative_rms_residual: float  # rms(F - fit) / rms(F)


def fit_spring_damper(deflection_m, rate_m_s, force_n, offset: bool = True) -> SpringDamperFit:
    """Least squares of ``force_n`` on (-d, -d', 1) (the 1 only with ``offset``); arrays of one length.

    Raises:
        ValueError: the arrays differ in length, hold fewer than 3 samples or non-finite values,
            or the force is zero throughout (nothing to fit).
    """
    d, v, f = (np.asarray(x, dtype=float) for x in (deflection_m, rate_m_s, force_n))
    if not d.shape == v.shape == f.shape or d.ndim != 1 or len(d) < 3:
        raise ValueError(f"fit_spring_damper: deflection, rate and force must be 1-d arrays of one length >= 3, "
                         f"got shapes {d.shape}, {v.shape}, {f.shape}")
    if not (np.isfinite(d).all() and np.isfinite(v).all() and np.isfinite(f).all()):
        raise ValueError("fit_spring_damper: the arrays hold non-finite values")
    if not f.any():
        raise ValueError("fit_spring_damper: the force is zero throughout: no spring or damper to fit")
    columns = [-d, -v] + ([np.ones_like(d)] if offset else [])
    design = np.column_stack(columns)
    # Scale the columns to unit RMS so the solve is well conditioned (d ~ mm, d' ~ cm/s, 1).
    scale = np.sqrt(np.mean(design ** 2, axis=0))
    scale[scale == 0.0] = 1.0
    solution, *_ = np.linalg.lstsq(design / scale, f, rcond=None)
    solution = solution / scale
    residual = f - design @ solution
    total = float(np.sum((f - f.mean()) ** 2))
    r_squared = 1.0 - float(np.sum(residual ** 2)) / total if total > 0 else float("nan")
    relative = math.sqrt(float(np.mean(residual ** 2)) / float(np.mean(f ** 2)))
    return SpringDamperFit(float(solution[0]), float(solution[1]), float(solution[2]) if offset else 0.0,
                           r_squared, relative)


def deflection(trace, station: str = "") -> tuple[np.ndarray, np.ndarray]:
    """(d, d') of one station of a trace: Y1 - Y2 and Y1' - Y2' (the quarter bus: station "")."""
    one = trace.station(station)
    return one.Y1 - one.Y2, one.Y1_dot - one.Y2_dot


def fit_trace(trace, stations: tuple[str, ...]) -> dict[str, SpringDamperFit]:
    """Each station's fit of its applied force F on its deflection and rate over the whole trace."""
    fits = {}
    for s in stations:
        d, rate = deflection(trace, s)
        fits[s] = fit_spring_damper(d, rate, trace.station(s).F)
    return fits


def equivalent_overrides(config, fits: dict[str, SpringDamperFit], damper: bool = True) -> list[str] | None:
    """``--set`` overrides of the passive vehicle with each station's k1 + k_eff and c1 + c_eff (c1 alone
    without ``damper``); None when a station's k1 + k_eff or c1 + c_eff is not positive (no passive
    spring or damper: the config refuses it)."""
    overrides = []
    for s, fit in fits.items():
        corner = getattr(config.bus.corners, s) if s else None
        k1 = (corner.k1 if corner and corner.k1 is not None else config.plant.k1) + fit.stiffness_n_m
        c1 = corner.c1 if corner and corner.c1 is not None else config.plant.c1
        c1 += fit.damping_n_s_m if damper else 0.0
        if k1 <= 0.0 or c1 <= 0.0:
            return None
        prefix = f"bus.corners.{s}." if s else "plant."
        overrides += [f"{prefix}k1={k1!r}", f"{prefix}c1={c1!r}"]
    return overrides


def comfort(metrics: dict, stations: tuple[str, ...]) -> dict[str, float]:
    """The compared figures: Wk RMS and VDV of the body (the worst seat on the bus), the worst station's
    peak and RMS travel and RMS dynamic tyre load / static load, and the largest station RMS force."""
    if stations == ("",):
        wk, vdv = metrics["wk_rms_body_acc_m_s2"], metrics["vdv_m_s1_75"]
    else:
        wk = max(v for k, v in metrics.items() if k.startswith("seat_") and k.endswith("_wk_rms_m_s2"))
        vdv = max(v for k, v in metrics.items() if k.startswith("seat_") and k.endswith("_vdv_m_s1_75"))

    def worst(name):
        return max(metrics[f"{s}_{name}" if s else name] for s in stations)

    return {"wk": wk, "vdv": vdv, "peak_travel": worst("peak_deflection_m"),
            "rms_travel": worst("rms_suspension_travel_m"), "tyre": worst("rms_tyre_load_ratio"),
            "rms_force": worst("rms_force_n")}


@dataclass(frozen=True)
class Row:
    """One controller on one road: its fits, its figures, the passive vehicle's, the equivalent's (k_eff and
    c_eff added) and the spring alone's (k_eff added); None: not run (a spring or damper <= 0)."""

    label: str
    fits: dict
    controller: dict
    passive: dict
    equivalent: dict | None
    spring_only: dict | None

    def explained(self, figures: dict | None) -> float | None:
        """(figures - passive) / (controller - passive) of the Wk RMS; None when not run."""
        if figures is None or self.controller["wk"] == self.passive["wk"]:
            return None
        return (figures["wk"] - self.passive["wk"]) / (self.controller["wk"] - self.passive["wk"])


def _run(vehicle: str, road: str, overrides, controller: str):
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_episode

    config = load_config(None, [f"run.vehicle={vehicle}", f"run.road={road}",
                                f"simulation.duration_s={DURATION_S!r}", *overrides])
    with np.errstate(all="ignore"):
        result = run_fast_episode(config, controller, road, None, vehicle=vehicle)
    if not result.ok:
        raise RuntimeError(f"{vehicle} {controller} on {road} ({' '.join(overrides)}): {result.message}")
    return config, result


def rows(vehicle: str, road: str, road_overrides=(), controllers=CONTROLLERS) -> list[Row]:
    """Every controller of ``controllers`` on one road of one vehicle, with the passive runs beside it."""
    from sim.suite.vehicles import vehicle_of

    config, passive = _run(vehicle, road, road_overrides, "passive")
    stations = vehicle_of(config).station_names
    base = comfort(passive.metrics, stations)
    out = []
    for label, name, overrides in controllers:
        config, result = _run(vehicle, road, (*road_overrides, *overrides), name)
        fits = fit_trace(result.trace, stations)
        passives = []
        for damper in (True, False):
            overrides = equivalent_overrides(config, fits, damper)
            passives.append(None if overrides is None else comfort(
                _run(vehicle, road, (*road_overrides, *overrides), "passive")[1].metrics, stations))
        out.append(Row(label, fits, comfort(result.metrics, stations), base, *passives))
    return out


HEADER = ["controller", "k_eff kN/m", "c_eff kN s/m", "R^2", "rel. RMS resid.", "Wk m/s2", "Wk equiv.",
          "Wk spring only", "Wk passive", "explained", "spring explains", "VDV m/s1.75 / equiv.",
          "peak travel mm / equiv.", "RMS travel mm / equiv.", "RMS tyre load / equiv."]


def _span(values, digits: str) -> str:
    low, high = min(values), max(values)
    return f"{low:{digits}}" if f"{low:{digits}}" == f"{high:{digits}}" else f"{low:{digits}} to {high:{digits}}"


def _share(value: float | None) -> str:
    return "not run" if value is None else f"{100 * value:.0f} %"


def format_row(row: Row) -> list[str]:
    """A table row; on the bus each fit's figure is the range over the corners."""
    fits = list(row.fits.values())
    c, e, k = row.controller, row.equivalent, row.spring_only
    cells = [row.label, _span([f.stiffness_n_m / 1e3 for f in fits], ".1f"),
             _span([f.damping_n_s_m / 1e3 for f in fits], ".2f"), _span([f.r_squared for f in fits], ".3f"),
             _span([f.relative_rms_residual for f in fits], ".3f"), f"{c['wk']:.3f}",
             "not run" if e is None else f"{e['wk']:.3f}", "not run" if k is None else f"{k['wk']:.3f}",
             f"{row.passive['wk']:.3f}", _share(row.explained(e)), _share(row.explained(k))]
    if e is None:
        return cells + [f"{c['vdv']:.3f} / -", f"{1e3 * c['peak_travel']:.1f} / -",
                        f"{1e3 * c['rms_travel']:.2f} / -", f"{c['tyre']:.3f} / -"]
    return cells + [f"{c['vdv']:.3f} / {e['vdv']:.3f}", f"{1e3 * c['peak_travel']:.1f} / {1e3 * e['peak_travel']:.1f}",
                    f"{1e3 * c['rms_travel']:.2f} / {1e3 * e['rms_travel']:.2f}", f"{c['tyre']:.3f} / {e['tyre']:.3f}"]


def table(vehicle: str, label: str, road: str, overrides) -> str:
    lines = pipe_table(HEADER, [format_row(r) for r in rows(vehicle, road, overrides)])
    return f"**{vehicle}, {label}, {DURATION_S:g} s**\n\n" + "\n".join(lines)


def main(argv=None) -> int:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--vehicle", choices=(*VEHICLES, "all"), default="all", help="which vehicle (default all)")
    return road_tables(parser, argv, lambda args: VEHICLES if args.vehicle == "all" else (args.vehicle,), table)


if __name__ == "__main__":
    sys.exit(main())
