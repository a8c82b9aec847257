"""``python -m sim.validate``: prints each vehicle's error against its independent reference, and its poles.

The quarter bus against Appendix A (``sim.analysis.validation``); the half and the
full bus against their linear 4-DOF and 7-DOF equations (``sim.analysis.bus_validation``).
"""

from __future__ import annotations

import sys

from sim import cli

PROG = "python -m sim.validate"
PAPER_CONFIG = "configs/paper.yaml"
VEHICLES = ("quarter_bus", "half_bus", "full_bus")


def main(argv: list[str] | None = None) -> int:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=PAPER_CONFIG, help=f"config file (default {PAPER_CONFIG})")
    parser.add_argument("--vehicle", choices=("all", *VEHICLES), default="all",
                        help="the vehicle to validate (default all)")
    return cli.run_entry_point(PROG, parser, argv, _validate)


def _validate(args) -> int:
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
    vehicles = VEHICLES if args.vehicle == "all" else (args.vehicle,)
    for i, vehicle in enumerate(vehicles):
        if i:
            print()
        try:
            if vehicle == "quarter_bus":
                _quarter(config)
            else:
                _bus(config, vehicle)
        except RuntimeError as error:  # the validation raises on a run that diverged: a failed run
            if "diverged" not in str(error):
                raise
            print(f"{PROG}: {vehicle}: {' '.join(str(error).split())}", file=sys.stderr)
            return cli.FAILED_EXIT
    return 0


def _quarter(config) -> None:
    from sim.analysis import appendix_a
    from sim.analysis import validation

    print(f"Quarter bus: model error of Y1 - Y2 against Appendix A (scipy DOP853, rtol {appendix_a.RTOL:g}), "
          f"{config.simulation.duration_s:g} s, control period {config.simulation.control_period_s:g} s")
    print("| road | controller | timestep s | peak abs(Y1-Y2) m | max error / max(peak, road height) |")
    print("|------|------------|-----------:|------------------:|-----------------------------------:|")
    for case in validation.error_table(config):
        print(f"| {case.road} | {case.controller} | {case.timestep_s:g} | {case.peak_deflection_m:.5f} "
              f"| {case.relative_error:.2e} |")
    print(f"Open-loop poles, MuJoCo model linearised: {validation.format_poles(validation.linearised_poles(config))}")
    print(f"Open-loop poles, Appendix A state matrix: {validation.format_poles(appendix_a.open_loop_poles(config.plant))}")
    drive = validation.road_drive_errors(config)
    print(f"Road plate, step, open loop, {config.simulation.timestep_s:g} s: held at W(t), W'(t) "
          f"{drive['hold']:.2e}; secant velocity {drive['secant']:.2e}; the simulator's drive {drive['drive']:.2e}")
    _quarter_nonlinear(config)


def _quarter_nonlinear(config) -> None:
    from sim.analysis import nonlinear_validation

    print()
    print("Quarter bus, nonlinear plant (configs' nonlinear section; bump stops as default.yaml sets them): model "
          "error of Y1 - Y2 against the nonlinear reference (sim/analysis/nonlinear.py: scipy DOP853, lift-off, "
          "landing and each stop stage's contact located by events), road step")
    print("| plant | controller | timestep s | peak abs(Y1-Y2) m | max error / peak | flights: reference (s) "
          "| flights: model metric (s) | stop hits | peak stop force N |")
    print("|-------|------------|-----------:|------------------:|-----------------:|-----------------------:"
          "|--------------------------:|----------:|------------------:|")
    for case in nonlinear_validation.error_table(config):
        print(f"| {case.plant} | {case.controller} | {case.timestep_s:g} | {case.peak_deflection_m:.5f} "
              f"| {case.relative_error:.2e} | {case.reference_flights} ({case.reference_airborne_s:.5f}) "
              f"| {case.model_flights} ({case.model_airborne_s:.3f}) | {case.stop_hits} | {case.peak_stop_force_n:.0f} |")

def _bus(config, vehicle: str) -> None:
    from sim.analysis import appendix_a
    from sim.analysis import bus_validation
    from sim.suite.bus_tasks import bus_parameters

    params = bus_parameters(config, vehicle)
    dof = "7-DOF" if vehicle == "full_bus" else "4-DOF"
    title = vehicle.replace("_", " ").capitalize()
    print(f"{title}: model error of Y1_c - Y2_c against the linear {dof} equations (sim/analysis/bus_reference.py, "
          f"scipy DOP853, rtol {appendix_a.RTOL:g}) on each run's own forces, {config.simulation.duration_s:g} s, "
          f"control period {config.simulation.control_period_s:g} s; decoupled pd: one PD per corner")
    print("| road | controller | timestep s | peak max_c abs(Y1_c-Y2_c) m | max_c error / max(peak, road height) "
          "| order |")
    print("|------|------------|-----------:|----------------------------:|-------------------------------------:"
          "|------:|")
    cases = bus_validation.error_table(config, vehicle)
    if vehicle == "full_bus":
        cases += bus_validation.equal_inertia_cases(config)
    for coarse, fine in zip(cases[::2], cases[1::2]):
        order = bus_validation.convergence_order(coarse.relative_error, fine.relative_error,
                                                 round(coarse.timestep_s / fine.timestep_s))
        for case, shown in ((coarse, ""), (fine, f"{order:.2f}")):
            print(f"| {case.road} | {case.controller} | {case.timestep_s:g} | {case.peak_deflection_m:.5f} "
                  f"| {case.relative_error:.2e} | {shown} |")
    if vehicle == "full_bus":
        print("Full bus: the pothole rolls and pitches the body at once; the model's rigid body then has the terms "
              "(Izz - Iyy) x (angles)^2 that the linear equations leave out, which end the convergence at 0.1 ms; "
              "with Izz = Iyy (last rows) they vanish and the order is the integrator's")
    difference = bus_validation.trace_road_difference(config, vehicle, "step")
    print(f"Reference on the run's recorded W_c, W_c' (cubic Hermite between samples) instead of the exact road, "
          f"step, open loop: differs by {difference:.2e}")
    print(f"Open-loop modes, {title.lower()}: reference state matrix A against the MuJoCo model linearised "
          "(road plates held)")
    print("| mode | pole of A, rad/s | MuJoCo pole, rad/s | f Hz | damping ratio | abs difference / abs pole |")
    print("|------|-----------------:|-------------------:|-----:|--------------:|--------------------------:|")
    for name, pole, simulated, frequency, damping, difference in bus_validation.pole_table(
            params, config.simulation.timestep_s):
        print(f"| {name} | {pole.real:.5f}{pole.imag:+.5f}j | {simulated.real:.5f}{simulated.imag:+.5f}j "
              f"| {frequency:.4f} | {damping:.4f} | {difference:.1e} |")


if __name__ == "__main__":
    sys.exit(main())
