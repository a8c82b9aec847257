"""The preview LQR's feed-forward at every corner of a bus on the 1 kHz loop, each rear wheel's scan as
``preview.rear`` gives it (``sim.suite.preview``): its own sensor, the front wheel's record, or both fused.

On a line of angular frequency w the track's road at its front wheel is W = e^(jwt); station s meets it
D_s = (x_front - x_s) / v later, weight g_s = e^(-jw D_s) (``sim.analysis.frequency.track_weights``). With
q = e^(jwT) and the scan of N + 1 samples taken at step k - o, its sample i is g q^(k - o + i) e^0 (times e^(jwTk)
dropped below), and the controller re-registers a scan of age a to now, reading sample min(j + a, N) as the road j
periods ahead (``controllers.preview_lqr.scan_rates``). The sources of a corner's scan, as (weight, o, a):

    own sensor, d = round(delay / T):          (g_s,      d,           d)
    front's record (rear: wheelbase or both):  (g_front,  max(m, d),   max(d - m, 0)),   m = round(L / (v T))

(the front's latest delivered scan taken at least m periods ago: it exists m >= d periods late, else d). The
record's sample j is the front road at T(k - m + j), the rear road at T(k + j) + e with e = L / v - m T the
rounding's residual (|e| <= T / 2: 1.7e-13 s at 20 m/s for the 6-m bus, m = 300; up to 0.5 ms where L / (v T)
is a half-integer): the rear corner previews its road e late-or-early, which enters here as its record's weight
q^(-m) instead of its own road's e^(-jw L / v). That is exact on the sampled loop: the scan's samples are point
values of the front road, one period apart. ``both`` fuses the two parts as ``RoadPreview._fused`` does (both
re-registered, averaged where both reach, the one that reaches where the other does not, beyond both the farther
end held): fixed index sets, so linear and time-invariant without noise and dropouts, and exact here too.

F_ff = -sum_j Kf_j (s_(j+1) - s_j) / T on the corner's scan s (age 0 after re-registering), Kf of N samples.
"""

from __future__ import annotations

import numpy as np

REARS = ("own", "wheelbase", "both")


def rear_lag(wheelbase_m: float, speed_m_s: float, period_s: float) -> int:
    """m = round(wheelbase / (v T)): how many periods old a front scan is when a rear wheel reads it."""
    return round(wheelbase_m / (speed_m_s * period_s))


class BusFeedforward:
    """Every corner's F_ff per m of its track's road at the front wheel (module text).

    Args:
        controller: the built ``controllers.preview_lqr.PreviewLQR`` every corner runs.
        vehicle: the ``models.vehicle.Vehicle`` (its stations' names and places).
        samples: N, the scan's samples ahead (> 0).
        delay_periods: d.
        rear: ``preview.rear``: own | wheelbase | both.
        lag: m (``rear_lag``), read only when ``rear`` is not own.
    """

    def __init__(self, controller, vehicle, samples: int, delay_periods: int, rear: str, lag: int):
        if rear not in REARS:
            raise ValueError(f"rear {rear!r}: choose one of {', '.join(REARS)}")
        self.controller, self.samples, self.delay = controller, int(samples), int(delay_periods)
        self.rear, self.lag = rear, int(lag)
        names = [s.name for s in vehicle.stations]
        # rear station index -> its track's front station index, as sim.suite.preview.for_bus pairs them
        self.fronts = {i: names.index("f" + n[1:]) for i, n in enumerate(names) if n.startswith("r")} \
            if rear != "own" else {}

    def forces(self, frequency_hz, weights) -> np.ndarray:
        """(K, stations) F_ff per m of the road at the track's front wheel, ``weights`` the track's (K, stations)
        ``track_weights`` (0 off the track)."""
        period = self.controller.control_period_s
        q = np.exp(2j * np.pi * np.atleast_1d(np.asarray(frequency_hz, dtype=float)) * period)
        gains = self.controller.preview_gains(self.samples)
        n, d, m = self.samples, self.delay, self.lag
        out = np.zeros(weights.shape, dtype=complex)
        for i in range(weights.shape[1]):
            own = (weights[:, i], d, d)
            if i not in self.fronts:
                parts = [own]
            else:
                record = (weights[:, self.fronts[i]], max(m, d), max(d - m, 0))
                parts = [record, own] if self.rear == "both" else [record]
            scan = _fused(q, n, parts)
            out[:, i] = -(np.diff(scan, axis=1) / period) @ gains
        return out


def _aligned(q, n: int, part):
    """(K, N + 1) the part's scan re-registered to now, and which of its samples it reaches (module text)."""
    weight, taken, age = part
    index = np.arange(n + 1)
    read = np.minimum(index + age, n)
    return weight[:, None] * q[:, None] ** (read - taken)[None, :], index + age <= n


def _fused(q, n: int, parts) -> np.ndarray:
    """A corner's scan from one part, or two fused as ``sim.suite.preview.RoadPreview._fused`` fuses them."""
    if len(parts) == 1:
        return _aligned(q, n, parts[0])[0]
    (a, va), (b, vb) = (_aligned(q, n, p) for p in parts)
    farther = a if parts[0][2] <= parts[1][2] else b
    return np.where(va & vb, 0.5 * (a + b), np.where(va, a, np.where(vb, b, farther)))


# -- python -m sim.analysis.preview_bus: what the front's record gives the rear seats (docs/design.md) ---------
PROG = "python -m sim.analysis.preview_bus"
ROWS = ((0.0, "own", 0.0), (2.0, "own", 0.0), (2.0, "wheelbase", 0.0), (2.0, "own", 0.05), (2.0, "wheelbase", 0.05),
        (2.0, "both", 0.05))  # (range m, rear, delay s)


def _references(travel_m: float, tyre_m: float, force_n: float) -> tuple[str, ...]:
    return tuple(f"controllers.preview_lqr.{key}={value:g}" for key, value in
                 (("travel_ref_m", travel_m), ("tyre_ref_m", tyre_m), ("force_ref_n", force_n)))


# (label, the LQR's references, rows): the config's, the comfort weights of docs/design.md, and the best design at
# the passive travel of configs/design/full_preview.yaml's preview_lqr_wheelbase (the same design both ways)
WEIGHTS = (("config", (), ROWS), ("comfort", _references(0.2, 0.02, 20000.0), ROWS),
           ("study best", _references(0.4261, 0.04149, 84443.0), ROWS[3:5]))


def table(base: list[str], seed: int = 0) -> str:
    """The worst front-half and rear-half seat's Wk RMS and the worst front and rear corner's RMS travel and force
    of the preview LQR at every corner (``WEIGHTS``) for each of ``ROWS``, on the full bus's 60-s ISO road of
    ``seed`` (``sim.analysis.stationary_sampled.exact_bus_sampled``'s generator values: what ``sim.run --vehicle
    full_bus --ctrl preview_lqr --road iso --duration 60 --seed 0`` with those ``--set`` options measures, within
    its run's start)."""
    from sim.analysis.stationary_sampled import exact_bus_sampled
    from sim.config import load_config

    lines = ["| weights | range m | rear | delay ms | previewed front / rear | front seats Wk | rear seats Wk | "
             "front travel mm | rear travel mm | front force N | rear force N |", "|---|" + "---|" * 10]
    for label, weights, rows in WEIGHTS:
        for range_m, rear, delay in rows:
            config = load_config(None, [*base, *weights, f"preview.range_m={range_m}", f"preview.rear={rear}",
                                        f"preview.delay_s={delay}"])
            values = exact_bus_sampled(config, seed, "preview_lqr")["generator"]
            period, speed = config.simulation.control_period_s, config.roads.iso.speed_m_s
            n, d = round(range_m / (speed * period)), round(delay / period)
            m = rear_lag(config.bus.wheelbase_m, speed, period)
            back = n - (max(d - m, 0) if rear != "own" else d)
            seats = {s.name: s.x_m for s in config.bus.seats}
            worst = lambda keep: max(values[f"seat_{s}_wk_rms_m_s2"] for s, x in seats.items() if keep(x))  # noqa: E731
            corner = lambda row, key: max(values[f"{row}{side}_{key}"] for side in "lr")  # noqa: E731
            lines.append(f"| {label} | {range_m:g} | {rear} | {delay * 1e3:g} | {max(n - d, 0)} / {max(back, 0)} | "
                         f"{worst(lambda x: x > 0):.5f} | {worst(lambda x: x < 0):.5f} | "
                         f"{corner('f', 'rms_suspension_travel_m') * 1e3:.3f} | "
                         f"{corner('r', 'rms_suspension_travel_m') * 1e3:.3f} | "
                         f"{corner('f', 'rms_force_n'):.1f} | {corner('r', 'rms_force_n'):.1f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    import sys

    from sim import cli

    parser = cli.ArgumentParser(prog=PROG, description="The full bus's preview LQR with the rear wheels' own scans "
                                                       "and with the front's record: exact 1 kHz values.")
    parser.add_argument("--speed", type=float, default=20.0, help="the ISO road's speed, m/s (default 20)")
    return cli.run_entry_point(PROG, parser, sys.argv[1:] if argv is None else argv, _run)


def _run(args) -> int:
    from sim.config import load_config
    from sim.errors import UserError

    if not 0 < args.speed <= 60:
        raise UserError(f"--speed {args.speed!r}: allowed: a speed above 0 and at most 60 m/s")
    base = ["run.vehicle=full_bus", "simulation.duration_s=60", "actuator.force_limit_n=null",
            f"roads.iso.speed_m_s={args.speed:g}"]
    config = load_config(None, base)
    period, wheelbase = config.simulation.control_period_s, config.bus.wheelbase_m
    lag = rear_lag(wheelbase, args.speed, period)
    print(f"The full bus on ISO {config.roads.iso.road_class} at {args.speed:g} m/s, the 60-s road of seed 0 (its "
          f"lines), unlimited force, the 1 kHz loop: the rear wheels' record m = {lag} periods old, "
          f"{(wheelbase / args.speed - lag * period) * 1e3:+.3g} ms off their road (wheelbase / v - m T)")
    print()
    print(table(base))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
