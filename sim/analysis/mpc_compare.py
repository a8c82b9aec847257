"""The mpc against LQR clipped to the same force limit, on the config's objective: docs/robust.md's MPC table.

    python -m sim.analysis.mpc_compare [--horizon 50] [--set KEY=VALUE ...]

The objective is the cost both minimise, ``sim.analysis.preview.lqr_cost`` of the recorded episode
(controllers.lqr's references): J = sum_k T ((Y1''/a)^2 + ((Y1 - Y2)/s)^2 + ((Y2 - W)/t)^2 + (F/F_r)^2).
Quarter bus, default config; for each road, force limit and preview: ``lqr`` (the continuous design, clipped),
``preview_lqr`` (the discrete LQR and its preview feed-forward, clipped; without a scan the discrete LQR) and
``mpc`` (the limit a constraint, the rattle space of the bump stops a soft one). Roads: the default bump (8 cm,
3 m, 10 m/s); ``dip``, the bus's pothole on the quarter bus (the bump road 5 cm deep and 1 m long); the default
step (10 cm: the travel passes the 8 cm rattle space, the soft limit is active).
"""

from __future__ import annotations

import sys

from sim import cli
from sim.analysis.report import pipe_table

PROG = "python -m sim.analysis.mpc_compare"
ROADS = {"bump": ("bump", []), "dip": ("bump", ["roads.bump.height_m=-0.05", "roads.bump.length_m=1.0"]),
         "step": ("step", [])}
LIMITS_N = (1000.0, 2000.0)
PREVIEW_M = 0.5  # 50 samples at 10 m/s and 1 kHz: 50 ms ahead
CONTROLLERS = ("lqr", "preview_lqr", "mpc")


def rows(horizon: int, overrides: list[str]) -> list[dict]:
    """One dict per road, limit, preview and controller: J, its change against lqr's, and the metrics quoted."""
    from sim.analysis.preview import lqr_cost
    from sim.config import load_config
    from sim.suite.episode import build_controller
    from sim.suite.fast_episode import run_fast_episode

    table = []
    for label, (road, road_overrides) in ROADS.items():
        for limit in LIMITS_N:
            for preview in (0.0, PREVIEW_M):
                config = load_config(None, [*overrides, *road_overrides, f"actuator.force_limit_n={limit}",
                                            f"preview.range_m={preview}", f"controllers.mpc.horizon={horizon}"])
                baseline = None
                for name in CONTROLLERS:
                    controller = build_controller(config, name)
                    result = run_fast_episode(config, controller, road, 0)
                    if not result.ok:
                        raise RuntimeError(f"{name} on {label}: {result.message}")
                    cost = lqr_cost(result.trace, controller.params, config.simulation.control_period_s)
                    baseline = cost if baseline is None else baseline
                    m = result.metrics
                    table.append({"road": label, "limit N": f"{limit:g}",
                                  "preview": f"{preview:g} m" if preview else "none",
                                  "controller": name, "J": cost, "vs lqr %": 100.0 * (cost - baseline) / baseline,
                                  "peak travel m": m["peak_deflection_m"], "peak F N": m["peak_force_n"],
                                  "Wk RMS m/s2": m["wk_rms_body_acc_m_s2"],
                                  "failed solves": m.get("mpc_failed_solves", "-")})
    return table


def markdown(table: list[dict]) -> str:
    return "\n".join(pipe_table(list(table[0]), [
        [row["road"], row["limit N"], row["preview"], row["controller"], f"{row['J']:.5f}", f"{row['vs lqr %']:+.2f}",
         f"{row['peak travel m']:.4f}", f"{row['peak F N']:.0f}", f"{row['Wk RMS m/s2']:.4f}",
         str(row["failed solves"])] for row in table], 4))


def main(argv=None) -> int:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--horizon", type=int, default=50, help="the mpc's horizon, control periods (default 50)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a config override")

    def body(args) -> int:
        if args.horizon < 1:
            parser.error(f"--horizon: {args.horizon} must be an integer >= 1 (control periods)")
        table = rows(args.horizon, args.set)  # bad input stops here, before anything is printed
        print(f"quarter bus, 5 s, mpc horizon {args.horizon}; J = sim.analysis.preview.lqr_cost (lqr's references)")
        print(markdown(table), flush=True)
        return 0

    return cli.run_entry_point(PROG, parser, argv, body)


if __name__ == "__main__":
    sys.exit(main())
