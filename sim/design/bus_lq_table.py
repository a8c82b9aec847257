"""``python -m sim.design.bus_lq_table``: the half bus's LQ limit and the laws beside it (docs/design.md).

On the white-velocity ISO road (class ``--road-class``, held over each 1 ms period) at ``--speed`` (the
wheelbase / (v T) a whole number of periods), with full_lqr's default references (acc_ref 1 m/s^2, travel 50 mm,
tyre 5 mm, force 5 kN; the same cost as the sum of the corners' lqr costs): J* of ``sim.design.bus_lq`` and the
cost of each law over it. The compared laws take their states ideally measured (``sim.design.bus_lq``'s text).
"""

from __future__ import annotations

import sys

from sim import cli
from sim.errors import UserError

PROG = "python -m sim.design.bus_lq_table"
SCANS = (10, 50, 140, 160, 200)  # preview_lqr's samples of a scan: 0.2, 1, 2.8, 3.2 and 4 m at 20 m/s
# the optimum's (a DARE, ~5 s each); N = 1 is what a law learns more than the state history where a measurement has
# the road rate's feedthrough (the wheel accelerometer's c2 W' / m2) sampled at the period's start
OPTIMUM_SCANS = (1, 10, 50, 200)


def rows(config, speed_m_s: float, road_class: str) -> list[tuple[str, float]]:
    """[(law, J per second)] of the module text, J* first."""
    from controllers.full_lqr import FullLQRParams, lqr_gain
    from controllers.lqr import lqr_gain as corner_lqr_gain
    from controllers.preview_lqr import feedback_gain, preview_gains
    from models.vehicle import from_bus
    from sim.design import bus_lq as bl
    from sim.suite.episode import build_bus_controller
    from sim.suite.vehicles import bus_parameters

    vehicle = from_bus(bus_parameters(config, "half_bus"))
    period = config.simulation.control_period_s
    params = FullLQRParams()
    try:
        model = bl.line_model(vehicle, params, speed_m_s, period, road_class)
    except ValueError as error:
        raise UserError(f"--speed {speed_m_s:g}: {error}") from None
    corner = build_bus_controller(config, "lqr", "half_bus").controllers[0].params  # its own design model
    c_sky = build_bus_controller(config, "skyhook", "half_bus").controllers[0].params.c_sky
    best, _ = bl.optimum(model)
    out = [("J*: the LQ limit (the front's last m rates in the model)", best),
           ("discrete LQR of the bus alone", bl.vehicle_law_cost(model, bl.vehicle_optimum(model))),
           ("full_lqr (its continuous gain, held)", bl.vehicle_law_cost(model, lqr_gain(vehicle, params))),
           ("lqr at each corner", bl.vehicle_law_cost(model, bl.corner_law(model, vehicle, params,
                                                                           corner_lqr_gain(corner))[:, :model.states])),
           (f"skyhook, c_sky {c_sky:g} N s/m", bl.vehicle_law_cost(model, bl.corner_law(
               model, vehicle, params, [0.0, c_sky, 0.0, 0.0])[:, :model.states])),
           ("passive", bl.vehicle_law_cost(model, 0.0 * lqr_gain(vehicle, params)))]
    for samples in sorted({*SCANS, *OPTIMUM_SCANS}):
        scanned = bl.line_model(vehicle, params, speed_m_s, period, road_class, preview=samples)
        if samples in OPTIMUM_SCANS:
            out.append((f"optimum with the front's scan, N = {samples}", bl.optimum(scanned)[0]))
        if samples in SCANS:
            own = bl.corner_law(scanned, vehicle, params, feedback_gain(corner, period),
                                preview_gains(corner, period, samples))
            out.append((f"preview_lqr, each corner its own scan, N = {samples}", bl.law_cost(scanned, own)))
    return out


def full_rows(config, speed_m_s: float, road_class: str) -> list[tuple[str, float]]:
    """[(law, J per second)] on the full bus (``sim.design.bus_lq_full``), J* of independent tracks first."""
    from controllers.full_lqr import FullLQRParams, lqr_gain
    from models.vehicle import from_bus
    from sim.design import bus_lq as bl
    from sim.design import bus_lq_full as bf
    from sim.suite.episode import build_bus_controller
    from sim.suite.vehicles import bus_parameters

    vehicle = from_bus(bus_parameters(config, "full_bus"))
    period = config.simulation.control_period_s
    params = FullLQRParams()
    c_sky = build_bus_controller(config, "skyhook", "full_bus").controllers[0].params.c_sky
    out = []
    for coherent, road in ((False, "independent tracks"), (True, "coherent tracks")):
        try:
            model = bf.full_line_model(vehicle, params, speed_m_s, period, road_class, coherent)
        except ValueError as error:
            raise UserError(f"--speed {speed_m_s:g}: {error}") from None
        out += [(f"J*, {road}", bl.optimum(model)[0]),
                (f"full_lqr, {road}", bl.law_cost(model, bl.padded(model, lqr_gain(vehicle, params))))]
        if not coherent:
            out += [(f"skyhook, c_sky {c_sky:g} N s/m, {road}",
                     bl.law_cost(model, bl.padded(model, bf.skyhook_gain(vehicle, c_sky)))),
                    (f"passive, {road}", bl.law_cost(model, 0.0 * bl.padded(model, lqr_gain(vehicle, params))))]
    return out


def table(config, speed_m_s: float = 20.0, road_class: str = "C", vehicle: str = "half_bus") -> str:
    found = (full_rows if vehicle == "full_bus" else rows)(config, speed_m_s, road_class)
    best = found[0][1]
    lines = ["| law | J, 1/s | J / J* |", "|---|---|---|"]
    lines += [f"| {name} | {value:.6g} | {value / best:.5f} |" for name, value in found]
    return "\n".join(lines)


def build_parser() -> cli.ArgumentParser:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--speed", type=float, default=20.0, help="m/s (wheelbase / (v T) whole; default 20)")
    parser.add_argument("--vehicle", default="half_bus", choices=["half_bus", "full_bus"],
                        help="half_bus (default) or full_bus (J / J* against the independent tracks' J*)")
    parser.add_argument("--road-class", default="C", choices=list("ABCDEFGH"), help="ISO 8608 class (default C)")
    return parser


def _run(args) -> int:
    from sim.config import load_config

    if not args.speed > 0:
        raise UserError(f"--speed {args.speed:g}: must be > 0 m/s")
    print(table(load_config(), args.speed, args.road_class, args.vehicle))
    return 0


def main(argv=None) -> int:
    return cli.run_entry_point(PROG, build_parser(), sys.argv[1:] if argv is None else argv, _run)


if __name__ == "__main__":
    sys.exit(main())
