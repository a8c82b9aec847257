"""Robust stability over a sweep's plants (issue 23): ``python -m sim.analysis.robust_stability``.

A model-based controller is designed once, on its own design model (the quarter bus's lqr, hinf and
h2 carry Table 1's m1 ... c2 in their parameters; a bus sweep designs every controller on its nominal
bus, ``Run.design``), and then runs on every perturbed plant of a robustness sweep. This checks each
such pairing exactly: the discrete loop the simulator runs (the plant linearised from its MuJoCo model
at the control period, the controller's sampled linear form, the actuator's one-period hold:
``sim.analysis.frequency.sampled_loop_radius``) is stable on that plant when its spectral radius is
below 1. Printed per controller: how many of the sweep's plants hold it, the largest radius and the
plant that gives it, and that radius as the slowest decay rate, -ln(radius) / control period (1/s;
the passive bus's slowest mode, the body's heave, decays at about 0.1 /s). Printed to the digits that hold
across machines: h2's synthesis moves in the 8th digit of the radius with OpenBLAS's kernels (its core
type), the decay rate in the 4th.

The sweep's linear controllers are checked (those with a linear form: passive, P to PID, the damper
family, lqr) and hinf and h2 in each of their three presets and their three robust ones (k1 and
c1 pulled out as an uncertainty, ``controllers.robust_design``); a controller without one (the nn) is
left out and named. ``--sweep`` takes another sweep file (configs/sweeps/bus-robustness.yaml: the half
or full bus, every corner's law and the whole-vehicle linear ones). The simulated side is
``python -m sim.batch``: every run of the sweep must finish (tests/test_robust_stability.py runs hinf
and h2 over the sweep's plants through it).
"""

from __future__ import annotations

import math
import os
import sys

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):  # small matrices: one thread
    os.environ.setdefault(_name, "1")

from sim import cli  # noqa: E402

PROG = "python -m sim.analysis.robust_stability"
DEFAULT_SWEEP = "configs/sweeps/robustness.yaml"
PRESETS = ("comfort", "balanced", "road_holding")  # controllers.robust_design.PRESETS, the nominal designs
ROBUST_PRESETS = ("robust_comfort", "robust_balanced", "robust_road_holding")  # k1 and c1 as Delta
ROBUST = ("hinf", "h2")


def plants(sweep) -> list:
    """One run per distinct plant of ``sweep`` (its first controller and road), in the sweep's order."""
    seen, chosen = set(), []
    for run in sweep.runs:
        key = (run.plant_group, run.draw)
        if key not in seen:
            seen.add(key)
            chosen.append(run)
    return chosen


def _with_preset(config, controller: str, preset: str | None):
    """``config`` with ``controllers.<controller>.preset`` set (the robust controllers' three designs)."""
    if preset is None:
        return config
    params = {**config.controllers.get(controller, {}), "preset": preset}
    return config.replace(controllers={**config.controllers, controller: params})


def _form(run, controller: str, preset: str | None = None):
    """The sampled linear form of ``controller`` as the sweep builds it for ``run`` (NotLinearError if none)."""
    from sim.analysis import frequency_forms as fr
    from sim.suite.episode import build_bus_controller, build_controller
    from sim.suite.vehicles import vehicle_of

    if run.design is None:  # the quarter bus: the controller carries its own design model
        return fr.linear_form(build_controller(_with_preset(run.config, controller, preset), controller), sampled=True)
    design, vehicle = _with_preset(run.design, controller, preset), run.config.run.vehicle
    return fr.vehicle_law(build_bus_controller(design, controller, vehicle), vehicle_of(design, vehicle),
                          sampled=True)


def check(sweep, controller: str, preset: str | None = None) -> dict:
    """{"stable": plants whose loop is stable, "plants": how many, "radius": the largest, "worst": its plant's
    name, "nominal": the nominal plant's radius} of ``controller`` over ``sweep``'s plants."""
    from sim.analysis.frequency import sampled_loop_radius
    from sim.analysis.frequency_plant import linearise_config

    rows = []
    for run in plants(sweep):
        plant = linearise_config(run.config, run.config.run.vehicle)
        rows.append((sampled_loop_radius(plant, _form(run, controller, preset)), run))
    radius, worst = max(rows, key=lambda r: r[0])
    nominal = [r for r, run in rows if run.plant_group == "nominal"]
    return {"stable": sum(r < 1.0 for r, _ in rows), "plants": len(rows), "radius": radius,
            "worst": f"{worst.plant_group} #{worst.draw}", "nominal": nominal[0] if nominal else math.nan,
            "period_s": worst.config.simulation.control_period_s}


def controllers_of(sweep) -> tuple[list[tuple[str, str, tuple]], list[str]]:
    """([(label, controller, preset)] to check, [the sweep's controllers without a linear form])."""
    from sim.analysis.frequency_forms import NotLinearError

    first = plants(sweep)[0]
    names = list(dict.fromkeys(run.config.run.controller for run in sweep.runs))
    checked, skipped = [], []
    for name in names:
        try:
            _form(first, name)
        except NotLinearError:
            skipped.append(name)
            continue
        if name not in ROBUST:
            checked.append((name, name, None))
    for name in ROBUST:
        checked += [(f"{name} {preset}", name, preset) for preset in (*PRESETS, *ROBUST_PRESETS)]
    return checked, skipped


def decay_rate(radius: float, period_s: float) -> float:
    """-ln(radius) / period: the slowest mode's decay rate, 1/s (negative: it grows)."""
    return -math.log(radius) / period_s


def table(sweep) -> str:
    checked, skipped = controllers_of(sweep)
    lines = ["| controller | stable plants | largest spectral radius | on plant | slowest decay, 1/s | nominal plant's, 1/s |",
             "|---|---:|---:|---|---:|---:|"]
    for label, name, preset in checked:
        r = check(sweep, name, preset)
        lines.append(f"| {label} | {r['stable']} of {r['plants']} | {r['radius']:.6f} | {r['worst']} | "
                     f"{decay_rate(r['radius'], r['period_s']):#.3g} | {decay_rate(r['nominal'], r['period_s']):#.3g} |")
    note = f"\n\nNo linear form, not checked here: {', '.join(skipped)}." if skipped else ""
    return f"**{sweep.source}**\n\n" + "\n".join(lines) + note


def main(argv=None) -> int:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--sweep", default=DEFAULT_SWEEP, help=f"a sweep file (default {DEFAULT_SWEEP})")
    return cli.run_entry_point(PROG, parser, argv, _run)


def _run(args) -> int:
    from sim.batch.sweep import load_sweep

    print(table(load_sweep(args.sweep)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
