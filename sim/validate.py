"""``python -m sim.validate``: prints the model's error against Appendix A and its poles.

See ``sim.analysis.validation`` for what is measured.
"""

from __future__ import annotations

import sys

from sim import cli

PROG = "python -m sim.validate"
PAPER_CONFIG = "configs/paper.yaml"


def main(argv: list[str] | None = None) -> int:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=PAPER_CONFIG, help=f"config file (default {PAPER_CONFIG})")
    return cli.run_entry_point(PROG, parser, argv, _validate)


def _validate(args) -> int:
    from sim.analysis import appendix_a
    from sim.analysis import validation
    from sim.config import load_config

    config = load_config(args.config)
    print(f"Model error of Y1 - Y2 against Appendix A (scipy DOP853, rtol {appendix_a.RTOL:g}), "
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
