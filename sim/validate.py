"""``python -m sim.validate``: prints each vehicle's error against its independent reference, and its poles.

The quarter bus against Appendix A (``sim.analysis.validation``) and its nonlinear plant against
the event-located reference (``sim.analysis.nonlinear_validation``); the half and the full bus
against their linear 4-DOF and 7-DOF equations (``sim.analysis.validation``).

By default every model and every table, on shorter runs (``DEFAULT_DURATION_S``), with the
convergence study (the run again at a ten times smaller time step) on the linear models' open-loop
rows only, and the nonlinear plant's rows one per nonlinearity and one with all of them, at the
config's time step; ``--full`` runs the whole study: the config's duration, every linear row at
both time steps, every nonlinear combination, and the nonlinear plant's convergence rows.
"""

from __future__ import annotations

import sys
from dataclasses import replace

from sim import cli

PROG = "python -m sim.validate"
PAPER_CONFIG = "configs/paper.yaml"
VEHICLES = ("quarter_bus", "half_bus", "full_bus")
# The default's runs, s: every road's event falls before it (configs/paper.yaml: the last, the
# bus's rear wheels leaving the pothole, at 0.9 s), and every linear row's largest error (at 0.02-0.62 s).
DEFAULT_DURATION_S = 1.0
# The default's convergence study: the open-loop rows (closed loop: --full).
_REFINED = {(road, "passive") for road in ("step", "bump", "pothole")}
# The default's nonlinear rows: each nonlinearity alone, then all of them (the rest: --full).
_DEFAULT_NONLINEAR_ROWS = (("tyre lift-off", "passive", False), ("bump stops", "passive", False),
                           ("spring + damper", "passive", False), ("quadratic damper", "passive", False),
                           ("semi-active damper", "sa_skyhook", False), ("all five + semi-active", "pd", False))


def main(argv: list[str] | None = None) -> int:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=PAPER_CONFIG, help=f"config file (default {PAPER_CONFIG})")
    parser.add_argument("--vehicle", choices=("all", *VEHICLES), default="all",
                        help="the vehicle to validate (default all)")
    parser.add_argument("--full", action="store_true",
                        help=f"the whole study: the config's duration (default: at most {DEFAULT_DURATION_S:g} s), "
                             "the convergence study on every row (default: the linear open-loop rows), every "
                             "nonlinear combination (default: each nonlinearity alone and all together)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar (it is off anyway when stderr is "
                                                             "not a terminal)")
    return cli.run_entry_point(PROG, parser, argv, _validate)


def _validate(args) -> int:
    from tqdm import tqdm

    from sim.config import load_config, nonlinear_switches
    from sim.errors import UserError
    from sim.suite.episode import check_controller_sections

    config = load_config(args.config, vehicle_keys=False)  # one config for every vehicle: each reads its keys
    check_controller_sections(config)  # a mistyped key is an error here too, not only in sim.run
    switches = nonlinear_switches(config)
    if switches:  # the linear tables would report the plant's nonlinearity as model error
        raise UserError(f"--config {args.config}: {', '.join('nonlinear.' + s for s in switches)} on: the tables "
                        "hold the model to the linear equations (Appendix A, the bus's), and the nonlinear table "
                        f"switches each nonlinearity on by itself; give a config with them off (default {PAPER_CONFIG})")
    if not args.full and config.simulation.duration_s > DEFAULT_DURATION_S:
        config = config.replace(simulation=replace(config.simulation, duration_s=DEFAULT_DURATION_S))
    vehicles = VEHICLES if args.vehicle == "all" else (args.vehicle,)
    study = "--full" if args.full else "default (--full: the whole study)"
    total = sum(_runs(vehicle, args.full) for vehicle in vehicles)
    with tqdm(total=total, unit="run", file=sys.stderr, disable=True if args.quiet else None,
              desc="validating") as bar:
        def tick(_case=None) -> None:
            bar.update(1)

        for i, vehicle in enumerate(vehicles):
            bar.set_description(vehicle)
            try:
                if vehicle == "quarter_bus":
                    lines = _quarter(config, args.full, study, tick)
                else:
                    lines = _bus(config, vehicle, args.full, study, tick)
            except RuntimeError as error:  # the validation raises on a run that diverged: a failed run
                if "diverged" not in str(error):
                    raise
                bar.close()
                print(f"{PROG}: {vehicle}: {' '.join(str(error).split())}", file=sys.stderr)
                return cli.FAILED_EXIT
            with bar.external_write_mode():  # the tables on stdout, the bar kept out of them
                print("\n".join(([""] if i else []) + lines), flush=True)
    return 0


def _runs(vehicle: str, full: bool) -> int:
    """How many runs (each a MuJoCo episode with its reference) ``vehicle``'s tables take: the bar's length."""
    from sim.analysis import nonlinear_validation, validation

    if vehicle == "quarter_bus":
        linear = len(validation.CASES) + sum(full or case in _REFINED for case in validation.CASES)
        rows = nonlinear_validation.ROWS if full else _DEFAULT_NONLINEAR_ROWS
        return linear + 1 + sum(1 + refine for _, _, refine in rows)  # + 1: the road plate's drives
    pairs = [(road, controller) for road in validation.ROADS for controller in validation.CONTROLLERS]
    runs = len(pairs) + sum(full or pair in _REFINED for pair in pairs) + 1  # + 1: the recorded road's run
    if vehicle == "full_bus":
        runs += 2 * (len(validation.CONTROLLERS) if full else 1)
    return runs


def _quarter(config, full: bool, study: str, tick) -> list[str]:
    from models.vehicle import from_plant
    from sim.analysis import reference, validation

    lines = [f"Quarter bus: model error of Y1 - Y2 against Appendix A (scipy DOP853 and the matrix exponential), "
             f"{config.simulation.duration_s:g} s, control period {config.simulation.control_period_s:g} s; "
             f"{study}: 0.1x time step on {'every row' if full else 'the open-loop rows'}",
             "| road | controller | timestep s | peak abs(Y1-Y2) m | max error / max(peak, road height) |",
             "|------|------------|-----------:|------------------:|-----------------------------------:|"]
    for case in validation.error_table(config, refined=None if full else _REFINED, on_case=tick):
        lines.append(f"| {case.road} | {case.controller} | {case.timestep_s:g} | {case.peak_deflection_m:.5f} "
                     f"| {case.relative_error:.2e} |")
    lines.append(f"Open-loop poles, MuJoCo model linearised: "
                 f"{validation.format_poles(validation.quarter_poles(config))}")
    lines.append(f"Open-loop poles, Appendix A state matrix: "
                 f"{validation.format_poles(reference.poles(from_plant(config.plant)))}")
    drive = validation.road_drive_errors(config)
    tick()
    lines.append(f"Road plate, step, open loop, {config.simulation.timestep_s:g} s: held at W(t), W'(t) "
                 f"{drive['hold']:.2e}; secant velocity {drive['secant']:.2e}; the simulator's drive "
                 f"{drive['drive']:.2e}")
    return lines + [""] + _quarter_nonlinear(config, full, study, tick)


def _quarter_nonlinear(config, full: bool, study: str, tick) -> list[str]:
    from sim.analysis import nonlinear_validation

    rows = nonlinear_validation.ROWS if full else _DEFAULT_NONLINEAR_ROWS
    lines = ["Quarter bus, nonlinear plant (configs' nonlinear section; bump stops as default.yaml sets them): model "
             "error of Y1 - Y2 against the nonlinear reference (sim/analysis/nonlinear.py: scipy DOP853, lift-off, "
             f"landing and each stop stage's contact located by events), road step, "
             f"{config.simulation.duration_s:g} s; {study}: "
             + ("every combination, and the 0.1x time step on some" if full
                else "each nonlinearity alone and all together, at the config's time step"),
             "| plant | controller | timestep s | peak abs(Y1-Y2) m | max error / peak | flights: reference (s) "
             "| flights: model metric (s) | stop hits | peak stop force N |",
             "|-------|------------|-----------:|------------------:|-----------------:|-----------------------:"
             "|--------------------------:|----------:|------------------:|"]
    for case in nonlinear_validation.error_table(config, rows=rows, on_case=tick):
        lines.append(f"| {case.plant} | {case.controller} | {case.timestep_s:g} | {case.peak_deflection_m:.5f} "
                     f"| {case.relative_error:.2e} | {case.reference_flights} ({case.reference_airborne_s:.5f}) "
                     f"| {case.model_flights} ({case.model_airborne_s:.3f}) | {case.stop_hits} "
                     f"| {case.peak_stop_force_n:.0f} |")
    return lines


def _bus(config, vehicle: str, full: bool, study: str, tick) -> list[str]:
    from models import bus
    from models.vehicle import from_bus
    from sim.analysis import validation
    from sim.suite.vehicles import bus_parameters

    params = bus_parameters(config, vehicle)
    dof = "7-DOF" if vehicle == "full_bus" else "4-DOF"
    title = vehicle.replace("_", " ").capitalize()
    lines = [f"{title}: model error of Y1_c - Y2_c against the linear {dof} equations (sim/analysis/reference.py, "
             f"scipy DOP853 and the matrix exponential) on each run's own forces, {config.simulation.duration_s:g} s, "
             f"control period {config.simulation.control_period_s:g} s; decoupled pd: one PD per corner; {study}: "
             f"0.1x time step on {'every row' if full else 'the open-loop rows'}",
             "| road | controller | timestep s | peak max_c abs(Y1_c-Y2_c) m | max_c error / max(peak, road height) "
             "| order |",
             "|------|------------|-----------:|----------------------------:|-------------------------------------:"
             "|------:|"]
    cases = validation.error_table(config, vehicle, refined=None if full else _REFINED, on_case=tick)
    if vehicle == "full_bus":
        cases += validation.equal_inertia_cases(
            config, controllers=validation.CONTROLLERS if full else ("passive",), on_case=tick)
    for i, case in enumerate(cases):
        coarse = cases[i - 1] if i else None
        shown = ""
        if coarse is not None and (coarse.road, coarse.controller) == (case.road, case.controller):
            refinement = round(coarse.timestep_s / case.timestep_s)
            shown = f"{validation.convergence_order(coarse.relative_error, case.relative_error, refinement):.2f}"
        lines.append(f"| {case.road} | {case.controller} | {case.timestep_s:g} | {case.peak_deflection_m:.5f} "
                     f"| {case.relative_error:.2e} | {shown} |")
    if vehicle == "full_bus":
        lines.append("Full bus: the pothole rolls and pitches the body at once; the model's rigid body then has the "
                     "terms (Izz - Iyy) x (angles)^2 that the linear equations leave out, which end the convergence "
                     "at 0.1 ms; with Izz = Iyy (last rows) they vanish and the order is the integrator's")
    difference = validation.trace_road_difference(config, vehicle, "step")
    tick()
    lines.append(f"Reference on the run's recorded W_c, W_c' (cubic Hermite between samples) instead of the exact "
                 f"road, step, open loop: differs by {difference:.2e}")
    lines.append(f"Open-loop modes, {title.lower()}: reference state matrix A against the MuJoCo model linearised "
                 "(road plates held)")
    lines.append("| mode | pole of A, rad/s | MuJoCo pole, rad/s | f Hz | damping ratio | abs difference / abs pole |")
    lines.append("|------|-----------------:|-------------------:|-----:|--------------:|--------------------------:|")
    for name, pole, simulated, frequency, damping, difference in validation.pole_table(
            bus.compile_model(params, config.simulation.timestep_s), from_bus(params)):
        lines.append(f"| {name} | {pole.real:.5f}{pole.imag:+.5f}j | {simulated.real:.5f}{simulated.imag:+.5f}j "
                     f"| {frequency:.4f} | {damping:.4f} | {difference:.1e} |")
    return lines


if __name__ == "__main__":
    sys.exit(main())
