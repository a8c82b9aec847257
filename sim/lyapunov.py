"""Stationary RMS responses of the linear quarter bus on a random road, from a Lyapunov equation.

The road is filtered white noise, a first-order ISO 8608 shaping filter
(w = 2 above its corner n_low) followed by a first-order low-pass at n_high
(the tyre's envelopment of short wavelengths; it also keeps W' of finite
variance, which the tyre damper c2 W' needs):

    u' = -a u + sqrt(q) xi,   W' = b (u - W),   a = 2 pi n_low v,  b = 2 pi n_high v,
    q = 2 pi^2 Gd(n0) n0^2 v        (xi: white noise of unit intensity)

so that W's one-sided PSD is Gd(n0) (n0 / n)^2 for n_low << n << n_high. With
the bus in the states of ``controllers.lqr`` (x1 = Y1 - Y2, x2 = Y1',
x3 = Y2 - W, x4 = Y2') and a linear state feedback F = -K x, the augmented
state z = (x, u, W) obeys z' = M z + g xi, and its stationary covariance P
solves M P + P M' + g g' = 0 (``scipy.linalg.solve_continuous_lyapunov``).

This filtered noise is not the road ``--road iso`` generates (a band-limited sum of
sinusoids with the standard's PSD inside 0.011-2.83 cycles/m and nothing outside): its
corners take a few per cent off every output (3.4 % off the passive body acceleration on
class C at 20 m/s). ``python -m sim.lyapunov`` prints both; the exact values of the
generated road are ``sim.analysis.stationary``'s.

The simulation it is compared with (``python -m sim.lyapunov``,
tests/test_lyapunov.py) runs the MuJoCo bus on a road with exactly this PSD,
made as a sum of sinusoids (``sim.roads.iso8608.sinusoid_profile``) on the grid
n_k = k / L. After the start-up transient, the mean square of any output over
one period L / v is then exactly sum_k |H(j w_k)|^2 A_k^2 / 2, a Riemann sum of
the integral the Lyapunov equation gives, with no sampling noise: the
comparison is exact up to that sum's discretisation (reported as ``sum``).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from controllers.lqr import LQRParams, design_model, lqr_gain
from sim import cli, limits
from sim.errors import UserError
from sim.roads.iso8608 import N0_CYCLES_M, class_gd_m3, sinusoid_profile
from sim.roads.profiles import SampledRoad

OUTPUTS = ("body_acc_m_s2", "suspension_travel_m", "tyre_deflection_m")
PROG = "python -m sim.lyapunov"
LINEAR_CONTROLLERS = ("passive", "skyhook", "groundhook", "hybrid", "pd", "lqr")
MAX_SPEED_M_S = 100.0        # 360 km/h: the filter's poles scale with the speed
MIN_SPEED_M_S = 0.1          # slower, the road filter's poles sit at 0 and the Lyapunov equation is singular
MIN_PERIOD_STEPS = 100       # the RMS is taken over one road period: at least 100 control periods
N_MAX_CYCLES_M = 20.0        # the validation road's sinusoids reach 20 cycles/m


@dataclass(frozen=True)
class ShapingFilter:
    """The road process of the module text (SI units; n in cycles/m)."""

    gd_n0_m3: float
    speed_m_s: float
    n_low_cycles_m: float = 0.011
    n_high_cycles_m: float = 2.83

    @property
    def a(self) -> float:
        return 2.0 * math.pi * self.n_low_cycles_m * self.speed_m_s

    @property
    def b(self) -> float:
        return 2.0 * math.pi * self.n_high_cycles_m * self.speed_m_s

    @property
    def q(self) -> float:
        return 2.0 * math.pi**2 * self.gd_n0_m3 * N0_CYCLES_M**2 * self.speed_m_s

    def spatial_psd_m3(self, n):
        """One-sided PSD of W in distance, m^3, at n cycles/m."""
        omega = 2.0 * math.pi * np.asarray(n, dtype=float) * self.speed_m_s
        temporal = 2.0 * self.q * self.b**2 / ((omega**2 + self.a**2) * (omega**2 + self.b**2))  # m^2/Hz
        return self.speed_m_s * temporal


def feedback_gain(name: str, params: dict) -> np.ndarray:
    """K of F = -K x for the linear controllers (x of the module text)."""
    if name == "passive":
        return np.zeros(4)
    if name in ("skyhook", "groundhook", "hybrid"):
        return np.array([0.0, params.get("c_sky", 0.0), 0.0, -params.get("c_ground", 0.0)])
    if name == "pd":
        return np.array([params["kp"], params["kd"], 0.0, -params["kd"]])
    if name == "lqr":
        return lqr_gain(LQRParams(**params))
    raise ValueError(f"controller {name!r} is not a linear state feedback; choose passive, skyhook, groundhook, "
                     f"hybrid, pd or lqr")


def _augmented(plant, gain: np.ndarray, road: ShapingFilter):
    """(M, g, output rows) of z = (x1, x2, x3, x4, u, W)."""
    p = LQRParams(m1=plant.m1, m2=plant.m2, k1=plant.k1, k2=plant.k2, c1=plant.c1, c2=plant.c2)
    a, b, e, c, d = design_model(p)
    closed = a - np.outer(b, gain)
    m = np.zeros((6, 6))
    m[:4, :4] = closed
    # W' = b (u - W) enters through e.
    m[:4, 4] += e * road.b
    m[:4, 5] -= e * road.b
    m[4, 4] = -road.a
    m[5, 4], m[5, 5] = road.b, -road.b
    g = np.zeros(6)
    g[4] = math.sqrt(road.q)
    rows = np.zeros((3, 6))
    rows[0, :4] = c - d * gain  # Y1'' = C x + D F
    rows[1, 0] = 1.0
    rows[2, 2] = 1.0
    return m, g, rows


def stationary_rms(plant, gain: np.ndarray, road: ShapingFilter) -> dict[str, float]:
    """Exact stationary RMS of ``OUTPUTS`` from the Lyapunov equation."""
    m, g, rows = _augmented(plant, gain, road)
    if np.max(np.linalg.eigvals(m).real) >= 0:
        raise ValueError("the closed loop is not stable")
    covariance = linalg.solve_continuous_lyapunov(m, -np.outer(g, g))
    return dict(zip(OUTPUTS, np.sqrt(np.einsum("ij,jk,ik->i", rows, covariance, rows))))


def validation_road(road: ShapingFilter, length_m: float, random, n_max_cycles_m: float = 20.0) -> SampledRoad:
    """The sum-of-sinusoids road with the filter's PSD over [1 / L, n_max] (module text)."""
    profile = sinusoid_profile(road.spatial_psd_m3, (1.0 / length_m, n_max_cycles_m), length_m, random)
    return SampledRoad(profile, road.speed_m_s, 0.0, float(np.sqrt(np.mean(profile.c0**2))))


def sum_rms(plant, gain: np.ndarray, road: ShapingFilter, length_m: float,
            n_max_cycles_m: float = 20.0) -> dict[str, float]:
    """The RMS the finite sum of sinusoids gives exactly, over one period, in steady state."""
    m, g, rows = _augmented(plant, gain, road)
    k = np.arange(1, int(math.floor(n_max_cycles_m * length_m + 1e-9)) + 1)
    n = k / length_m
    amplitude2 = 2.0 * road.spatial_psd_m3(n) / length_m
    omega = 2.0 * math.pi * n * road.speed_m_s
    # W = H_W(jw) xi; every output is rows (jw - M)^-1 g xi; scale by |W| amplitude / |H_W|.
    responses = np.array([np.linalg.solve(1j * w * np.eye(6) - m, g) for w in omega])  # (K, 6)
    to_road = responses[:, 5]
    outputs = (responses @ rows.T) / to_road[:, None]
    return dict(zip(OUTPUTS, np.sqrt(0.5 * np.sum(np.abs(outputs) ** 2 * amplitude2[:, None], axis=0))))


def simulate_rms(config, name: str, road: ShapingFilter, length_m: float, settle_s: float, seed: int = 0):
    """RMS of ``OUTPUTS`` of the MuJoCo bus over one road period after ``settle_s``."""
    from sim.suite.fast_episode import run_fast_episode

    period_s = length_m / road.speed_m_s
    steps = round(period_s / config.simulation.control_period_s)
    config = config.replace(simulation=type(config.simulation)(**{
        **config.simulation.__dict__, "duration_s": settle_s + period_s}))
    profile = validation_road(road, length_m, np.random.RandomState(seed))
    result = run_fast_episode(config, name, "step", seed, road_profile=profile)
    if not result.ok:
        raise RuntimeError(result.message)
    trace = result.trace
    window = slice(len(trace) - steps, len(trace))
    series = (trace.body_acc, trace.Y1 - trace.Y2, trace.Y2 - trace.W)
    return dict(zip(OUTPUTS, (float(np.sqrt(np.mean(s[window] ** 2))) for s in series)))


def build_parser() -> cli.ArgumentParser:
    parser = cli.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--ctrl", nargs="+", default=["passive", "skyhook", "lqr"],
                        help=f"linear controllers: {', '.join(LINEAR_CONTROLLERS)}")
    parser.add_argument("--class", dest="road_class", default="C", help="ISO 8608 class, A-H")
    parser.add_argument("--speed", type=float, default=20.0, help="m/s")
    parser.add_argument("--length", type=float, default=1000.0, help="road period, m")
    parser.add_argument("--settle", type=float, default=40.0, help="start-up time left out, s")
    return parser


def main(argv: list[str] | None = None) -> int:
    """``python -m sim.lyapunov``: the table of Lyapunov vs simulated RMS values."""
    return cli.run_entry_point(PROG, build_parser(), argv, _run)


def _check_arguments(args, config) -> None:
    """Every option, before any work: one line naming it and what is allowed."""
    from sim.roads.iso8608 import ROAD_CLASSES

    if not (len(args.road_class) == 1 and args.road_class in ROAD_CLASSES):
        raise UserError(f"--class {args.road_class!r}: must be one of {', '.join(ROAD_CLASSES)}")
    if not (math.isfinite(args.speed) and MIN_SPEED_M_S <= args.speed <= MAX_SPEED_M_S):
        raise UserError(f"--speed {args.speed!r}: must be in [{MIN_SPEED_M_S:g}, {MAX_SPEED_M_S:g}] m/s")
    if not (math.isfinite(args.settle) and args.settle >= 0):
        raise UserError(f"--settle {args.settle!r}: must be a finite number of seconds >= 0")
    period = config.simulation.control_period_s
    shortest = MIN_PERIOD_STEPS * period * args.speed
    if not (math.isfinite(args.length) and args.length >= shortest):
        raise UserError(f"--length {args.length!r}: must be at least {shortest:g} m, {MIN_PERIOD_STEPS} control "
                        f"periods at {args.speed:g} m/s (the RMS is taken over one road period)")
    limits.check_count(f"--length {args.length:g}", args.length * N_MAX_CYCLES_M, limits.MAX_ROAD_POINTS // 100,
                       "sinusoids")
    for name in args.ctrl:
        if name not in LINEAR_CONTROLLERS:
            raise UserError(f"--ctrl {name!r}: not a linear state feedback; choose from {', '.join(LINEAR_CONTROLLERS)}")
    memory, time_s = limits.episode_estimate(args.settle + args.length / args.speed, config.simulation.timestep_s,
                                             period)
    limits.check(f"--settle {args.settle:g} with --length {args.length:g} at --speed {args.speed:g}: "
                 f"{len(args.ctrl)} episodes", memory, time_s * len(args.ctrl))


def _run(args) -> int:
    from sim.config import load_config

    config = load_config(None, ["actuator.force_limit_n=null"])
    _check_arguments(args, config)
    road = ShapingFilter(class_gd_m3(args.road_class), args.speed)
    rows = []
    for name in args.ctrl:  # the whole table first: a failure leaves no half table behind
        gain = feedback_gain(name, dict(config.controllers.get(name) or {}))
        try:
            exact = stationary_rms(config.plant, gain, road)
            finite = sum_rms(config.plant, gain, road, args.length)
            simulated = simulate_rms(config, name, road, args.length, args.settle)
        except (ValueError, RuntimeError) as error:  # an unstable loop, a diverged simulation
            print(f"{PROG}: {name}: {' '.join(str(error).split())}", file=sys.stderr)
            return cli.FAILED_EXIT
        rows += [f"| {name} | {output} | {exact[output]:.5g} | {finite[output]:.5g} | {simulated[output]:.5g} | "
                 f"{simulated[output] / exact[output] - 1:+.2%} |" for output in OUTPUTS]
    print(f"ISO class {args.road_class} as filtered white noise, {args.speed:g} m/s, road period {args.length:g} m, "
          f"{args.settle:g} s left out; unlimited force")
    print("| controller | output | Lyapunov | sum of sinusoids | MuJoCo | MuJoCo / Lyapunov - 1 |")
    print("|---|---|---:|---:|---:|---:|")
    print("\n".join(rows))
    _print_generated_road(args, config)
    return 0


def _print_generated_road(args, config) -> None:
    """The road ``--road iso`` really drives is not this filtered noise: its exact values (like with like)."""
    from sim.analysis import stationary
    from sim.analysis.frequency import linear_form, linearise, sampled_loop_stable
    from sim.analysis.metrics import static_tyre_load_n
    from sim.suite.episode import build_controller

    duration = 600.0
    road = stationary.IsoRoad(args.road_class, args.speed, args.speed * duration + config.roads.iso.fade_in_m)
    plant = linearise(config.plant, config.simulation.control_period_s, config.simulation.timestep_s)
    print(f"\nThe road --road iso generates (class {args.road_class}, {args.speed:g} m/s, a {duration:g}-s run: "
          f"L = {road.length_m:g} m, band {road.band_cycles_m[0]:g}-{road.band_cycles_m[1]:g} cycles/m), "
          "1 kHz sampled loop (sim.analysis.stationary; tests/test_stationary.py holds 600-s MuJoCo runs to 1 %):")
    print("| controller | output | generator's lines | ideal band integral | filtered noise above | "
          "filtered / generator - 1 |")
    print("|---|---|---:|---:|---:|---:|")
    pairs = (("body_acc_m_s2", "rms_body_acc_m_s2"), ("suspension_travel_m", "rms_suspension_travel_m"),
             ("tyre_deflection_m", "rms_tyre_deflection_m"))
    for name in args.ctrl:
        form = linear_form(build_controller(config, name), sampled=True)
        if not sampled_loop_stable(plant, form):  # no stationary state to compare (a config's gains can do this)
            print(f"| {name} | - | 1 kHz unstable | - | - | - |")
            continue
        exact = stationary.exact_rms(plant, form, road, static_tyre_load_n(config.plant))
        filtered = stationary_rms(config.plant, feedback_gain(name, dict(config.controllers.get(name) or {})),
                                  ShapingFilter(class_gd_m3(args.road_class), args.speed))
        for output, metric in pairs:
            generator, ideal = exact["generator"][metric], exact["ideal"][metric]
            print(f"| {name} | {output} | {generator:.5g} | {ideal:.5g} | {filtered[output]:.5g} | "
                  f"{filtered[output] / generator - 1:+.2%} |")
        print(f"| {name} | wk_rms_body_acc_m_s2 | {exact['generator']['wk_rms_body_acc_m_s2']:.5g} | "
              f"{exact['ideal']['wk_rms_body_acc_m_s2']:.5g} | - | - |")


if __name__ == "__main__":
    sys.exit(main())
