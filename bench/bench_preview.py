"""What road preview buys the LQR, and how the sensor's delay, noise and dropouts erode it (docs/preview.md).

    python bench/bench_preview.py [--part check|gain|erosion|comfort|bus|all] [--iso-duration 20]

Every row is one quarter-bus (or bus) episode of ``sim.suite.fast_episode`` with the default
config (20 kN actuator, 1 kHz control) and the ``--set`` options printed beside it; J is the
LQR's own cost (``sim.analysis.preview.lqr_cost``), the quantity both controllers minimise.
Not a speed benchmark: it prints figures, no timings.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))

ROADS = (  # (label, road, overrides)
    ("step 0.1 m at 0.5 s, 10 m/s", "step", ("roads.step.start_s=0.5",)),
    ("bump 0.08 m x 3 m, 10 m/s", "bump", ()),
    ("ISO C, 20 m/s", "iso", ("roads.iso.road_class=C", "roads.iso.speed_m_s=20")),
    ("ISO D, 10 m/s", "iso", ("roads.iso.road_class=D", "roads.iso.speed_m_s=10")),
)
RANGES_M = (0.5, 1.0, 2.0, 4.0)
SENSORS = (  # the erosion table: the sensor's imperfections at 2 m of range
    ("perfect", ()),
    ("delay 10 ms", ("preview.delay_s=0.01",)),
    ("delay 50 ms", ("preview.delay_s=0.05",)),
    ("delay 150 ms", ("preview.delay_s=0.15",)),
    ("noise 1 mm", ("preview.noise_std_m=0.001",)),
    ("noise 5 mm", ("preview.noise_std_m=0.005",)),
    ("dropout 0.5", ("preview.dropout=0.5",)),
    ("dropout 0.9", ("preview.dropout=0.9",)),
    ("dropout 0.99", ("preview.dropout=0.99",)),
)


def _header():
    return ("| controller | --set | J | Wk RMS acc m/s2 | RMS travel mm | peak travel mm | RMS Ft/static | "
            "RMS F N | J vs lqr |\n|---|---|---:|---:|---:|---:|---:|---:|---:|")


def _line(name, options, row, plain):
    from sim.analysis.preview import gain_pct

    m = row.metrics
    return (f"| {name} | {' '.join(options) or '-'} | {row.cost:.4f} | {m['wk_rms_body_acc_m_s2']:.4f} | "
            f"{1000 * m['rms_suspension_travel_m']:.2f} | {1000 * m['peak_deflection_m']:.2f} | "
            f"{m['rms_tyre_load_ratio']:.4f} | {m['rms_force_n']:,.0f} | {0.0 - gain_pct(plain, row.cost):+.1f} % |")


def gain_table(iso_duration_s: float) -> None:
    from sim.analysis.preview import run
    from sim.config import load_config

    for label, road, overrides in ROADS:
        duration = iso_duration_s if road == "iso" else 5.0
        base = (*overrides, f"simulation.duration_s={duration:g}")
        print(f"\n{label}, {duration:g} s, seed 0\n\n{_header()}")
        plain = run(load_config(None, list(base)), "lqr", road)
        print(_line("lqr", (), plain, plain.cost))
        print(_line("preview_lqr", (), run(load_config(None, list(base)), "preview_lqr", road), plain.cost))
        for range_m in RANGES_M:
            options = (f"preview.range_m={range_m:g}",)
            print(_line("preview_lqr", options, run(load_config(None, [*base, *options]), "preview_lqr", road),
                        plain.cost))


def erosion_table(iso_duration_s: float) -> None:
    from sim.analysis.preview import run
    from sim.config import load_config

    for label, road, overrides in (ROADS[1], ROADS[3]):
        duration = iso_duration_s if road == "iso" else 5.0
        base = (*overrides, f"simulation.duration_s={duration:g}")
        print(f"\n{label}, {duration:g} s, seed 0, preview.range_m=2\n\n{_header()}")
        plain = run(load_config(None, list(base)), "lqr", road)
        print(_line("lqr", (), plain, plain.cost))
        for _, options in SENSORS:
            print(_line("preview_lqr", options,
                        run(load_config(None, [*base, "preview.range_m=2", *options]), "preview_lqr", road),
                        plain.cost))


def comfort_table(iso_duration_s: float) -> None:
    """The same comparison with the cost weighted towards comfort (a smaller acc_ref for both controllers)."""
    from sim.analysis.preview import run
    from sim.config import load_config

    for label, road, overrides in (ROADS[1], ROADS[3]):
        duration = iso_duration_s if road == "iso" else 5.0
        for ref in (1.0, 0.3, 0.1):
            base = (*overrides, f"simulation.duration_s={duration:g}", f"controllers.lqr.acc_ref_m_s2={ref:g}",
                    f"controllers.preview_lqr.acc_ref_m_s2={ref:g}")
            print(f"\n{label}, {duration:g} s, seed 0, acc_ref_m_s2 {ref:g} (both)\n\n{_header()}")
            plain = run(load_config(None, list(base)), "lqr", road)
            print(_line("lqr", (), plain, plain.cost))
            options = ("preview.range_m=2",)
            print(_line("preview_lqr", options, run(load_config(None, [*base, *options]), "preview_lqr", road),
                        plain.cost))


def bus_table() -> None:
    """The full bus on the bump: per corner, the rear wheels with their own sensor or the wheelbase preview."""
    from sim.config import load_config
    from sim.suite.fast_episode import run_fast_bus_episode

    print("\nfull bus, bump 0.08 m x 3 m at 10 m/s, 5 s: J summed over the corners\n")
    print("| controller | --set | J | J rear | peak pitch acc rad/s2 | J vs lqr |\n|---|---|---:|---:|---:|---:|")
    rows = (("lqr", ()), ("preview_lqr", ()), ("preview_lqr", ("preview.range_m=2",)),
            ("preview_lqr", ("preview.range_m=2", "preview.rear=wheelbase")),
            ("preview_lqr", ("preview.range_m=2", "preview.rear=wheelbase", "preview.delay_s=0.05",
                             "preview.noise_std_m=0.001")),
            ("preview_lqr", ("preview.range_m=2", "preview.delay_s=0.05", "preview.noise_std_m=0.001")),
            ("preview_lqr", ("preview.range_m=2", "preview.rear=both", "preview.delay_s=0.05",
                             "preview.noise_std_m=0.001")),
            ("preview_lqr", ("preview.range_m=2", "preview.noise_std_m=0.005")),
            ("preview_lqr", ("preview.range_m=2", "preview.rear=wheelbase", "preview.noise_std_m=0.005")),
            ("preview_lqr", ("preview.range_m=2", "preview.rear=both", "preview.noise_std_m=0.005")))
    plain = None
    for name, options in rows:
        config = load_config(None, ["run.vehicle=full_bus", *options])
        result = run_fast_bus_episode(config, name, "bump")
        costs = [_corner_cost(result.trace, corner, config) for corner in result.corners]
        total = sum(costs)
        plain = total if plain is None else plain
        print(f"| {name} | {' '.join(options) or '-'} | {total:.4f} | {costs[2] + costs[3]:.4f} | "
              f"{result.metrics.get('peak_pitch_acc_rad_s2', float('nan')):.4f} | "
              f"{100 * (total - plain) / plain:+.1f} % |")


def _corner_cost(trace, corner, config) -> float:
    """lqr_cost of one corner's columns (the per-corner LQR's own cost)."""
    import types

    from controllers.lqr import LQRParams
    from sim.analysis.preview import lqr_cost

    corner_trace = types.SimpleNamespace(body_acc=trace[f"body_acc_{corner}"], Y1=trace[f"Y1_{corner}"],
                                         Y2=trace[f"Y2_{corner}"], W=trace[f"W_{corner}"], F=trace[f"F_{corner}"])
    return lqr_cost(corner_trace, LQRParams(), config.simulation.control_period_s)


def check_table() -> None:
    """preview_lqr's gains against the augmented Riccati equation solved by scipy (docs/preview.md)."""
    from controllers.lqr import LQRParams
    from sim.analysis.preview import gain_check

    print("preview_lqr's gains against scipy.linalg.solve_discrete_are on the augmented plant (4 + N states)")
    print("| period s | N | feedback gain, max relative difference | preview gains, max difference / largest |")
    print("|---:|---:|---:|---:|")
    for period, n in ((0.001, 1), (0.001, 40), (0.002, 150)):
        feedback, preview = gain_check(LQRParams(), period, n)
        print(f"| {period:g} | {n} | {feedback:.1e} | {preview:.1e} |")
    print()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=("check", "gain", "erosion", "comfort", "bus", "all"), default="all")
    parser.add_argument("--iso-duration", type=float, default=20.0, metavar="S")
    args = parser.parse_args(argv)
    if args.part in ("check", "all"):
        check_table()
    if args.part in ("gain", "all"):
        gain_table(args.iso_duration)
    if args.part in ("erosion", "all"):
        erosion_table(args.iso_duration)
    if args.part in ("comfort", "all"):
        comfort_table(args.iso_duration)
    if args.part in ("bus", "all"):
        bus_table()
    return 0


if __name__ == "__main__":
    sys.exit(main())
