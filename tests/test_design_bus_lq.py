"""The half bus's LQ limit with the wheelbase delay in the design model (sim/design/bus_lq.py, issue 22).

Fast tests at 60 m/s (m = 6 m / (60 m/s x 1 ms) = 100 periods); the sweep at 20 m/s (m = 300) is slow.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from controllers.full_lqr import FullLQRParams, lqr_gain
from controllers.lqr import LQRParams
from controllers.lqr import lqr_gain as corner_lqr_gain
from controllers.preview_lqr import feedback_gain, preview_gains
from sim.design import bus_lq as bl
from sim.design import bus_lq_table

PERIOD = 0.001
TOLERANCE = 1e-9


@functools.lru_cache(maxsize=1)
def vehicle():
    from models.vehicle import from_bus
    from sim.config import load_config
    from sim.suite.vehicles import bus_parameters

    return from_bus(bus_parameters(load_config(), "half_bus"))


def corner_params(p: FullLQRParams) -> LQRParams:
    """The bus's per-corner lqr (its default design model) with full_lqr's references: one cost for both."""
    return LQRParams(acc_ref_m_s2=p.acc_ref_m_s2, travel_ref_m=p.travel_ref_m, tyre_ref_m=p.tyre_ref_m,
                     force_ref_n=p.force_ref_n)


def vehicle_laws(model, p: FullLQRParams, c_sky=(18400.0,)) -> dict[str, np.ndarray]:
    """Gains on the bus's states of full_lqr, the discrete LQR of the bus alone, each corner's lqr, skyhooks."""
    n = model.states
    laws = {"full_lqr": lqr_gain(vehicle(), p), "discrete LQR": bl.vehicle_optimum(model),
            "lqr": bl.corner_law(model, vehicle(), p, corner_lqr_gain(corner_params(p)))[:, :n],
            "passive": np.zeros((2, n))}
    for c in c_sky:
        laws[f"skyhook {c:g}"] = bl.corner_law(model, vehicle(), p, [0.0, c, 0.0, 0.0])[:, :n]
    return laws


def test_the_wheelbase_delay_is_whole_periods_or_refused():
    assert bl.wheelbase_delay(vehicle(), 20.0, PERIOD) == 300
    assert bl.wheelbase_delay(vehicle(), 60.0, PERIOD) == 100
    with pytest.raises(ValueError, match="not a whole number"):
        bl.wheelbase_delay(vehicle(), 7.0, PERIOD)


def test_the_held_road_is_near_the_continuous_white_road_on_the_passive_bus():
    """An independent route to the road's intensity and the delay: the continuous passive half bus on the white
    road, E[x x'] = Phi (L(ef ef' + er er') + e^(A tau) Y + (e^(A tau) Y)'), A Y + Y A' + ef er' = 0; the held
    road lacks the white road's content above the control rate (measured: -0.16 % at 20 m/s, -0.15 % at 60)."""
    from scipy import linalg

    p = FullLQRParams()
    for speed in (20.0, 60.0):
        model = bl.line_model(vehicle(), p, speed, PERIOD)
        a, b, e, q, r, cross, _ = bl.road_relative(vehicle(), p)
        ef, er = e[:, model.front], e[:, model.rear]

        def continuous_cost(gain):  # the continuous loop of F = -gain x on the continuous white road
            closed = a - b @ gain
            y = linalg.solve_continuous_lyapunov(closed, -np.outer(ef, er))
            delayed = linalg.expm(closed * model.delay * PERIOD) @ y
            sigma = (linalg.solve_continuous_lyapunov(closed, -(np.outer(ef, ef) + np.outer(er, er)))
                     + delayed + delayed.T)
            lift = np.vstack([np.eye(a.shape[0]), -gain])
            weight = lift.T @ np.block([[q, cross], [cross.T, r]]) @ lift
            return model.variance * PERIOD * float(np.sum(weight * sigma))

        passive = np.zeros((2, model.states))
        held = bl.vehicle_law_cost(model, passive) / continuous_cost(passive) - 1.0
        assert -3e-3 < held < -5e-4, speed
        gain = lqr_gain(vehicle(), p)  # the continuous loop is not the 1 kHz one: printed, not held
        print(f"{speed:g} m/s: passive, the held road's cost / the white road's - 1: {held:+.3%}; full_lqr's continuous "
              f"loop on the white road / its 1 kHz loop on the held road - 1: "
              f"{continuous_cost(gain) / bl.vehicle_law_cost(model, gain) - 1.0:+.3%}")


def test_the_bound_is_its_own_laws_cost_by_lyapunov_and_by_the_frequency_route():
    model = bl.line_model(vehicle(), FullLQRParams(), 60.0, PERIOD)
    best, gain = bl.optimum(model)
    assert bl.law_cost(model, gain) == pytest.approx(best, rel=1e-8)
    # The bus's own 8-state model, the rear's rate z^-m the front's, the line's gains as delays: no line states.
    assert bl.frequency_cost(model, gain, points=2**14) == pytest.approx(best, rel=1e-8)


def test_a_law_on_the_bus_states_costs_the_same_by_three_routes():
    p = FullLQRParams()
    model = bl.line_model(vehicle(), p, 60.0, PERIOD)
    for name, gain in vehicle_laws(model, p).items():
        closed_form = bl.vehicle_law_cost(model, gain)
        assert bl.law_cost(model, bl.padded(model, gain)) == pytest.approx(closed_form, rel=1e-8), name
        if name == "lqr":
            assert bl.frequency_cost(model, bl.padded(model, gain), points=2**14) == pytest.approx(closed_form, rel=1e-8)


def test_the_laws_of_the_bus_alone_cost_more_than_the_bound():
    p = FullLQRParams()
    model = bl.line_model(vehicle(), p, 60.0, PERIOD)
    best, _ = bl.optimum(model)
    costs = {name: bl.vehicle_law_cost(model, gain) for name, gain in vehicle_laws(model, p).items()}
    for name, cost in costs.items():
        assert cost >= best * (1.0 - TOLERANCE), name
    # The wheelbase information is worth something: the bus-alone optimum is not the bound.
    assert costs["discrete LQR"] > 1.02 * best  # measured 1.027 at 60 m/s (1.107 at 20)
    # An optimum for other weights costs more on these (the check can fail).
    other, gain = bl.optimum(bl.line_model(vehicle(), FullLQRParams(travel_ref_m=0.01), 60.0, PERIOD))
    assert bl.law_cost(model, gain) > best * (1.0 + 1e-3)


def test_a_front_scan_beats_the_bound():
    p = FullLQRParams()
    best, _ = bl.optimum(bl.line_model(vehicle(), p, 60.0, PERIOD))
    scanned = bl.line_model(vehicle(), p, 60.0, PERIOD, preview=20)
    assert bl.optimum(scanned)[0] < best * (1.0 - 1e-3)
    corner = corner_params(p)
    own = bl.corner_law(scanned, vehicle(), p, feedback_gain(corner, PERIOD), preview_gains(corner, PERIOD, 20))
    no_scan = bl.corner_law(scanned, vehicle(), p, feedback_gain(corner, PERIOD))
    assert bl.law_cost(scanned, own) < bl.law_cost(scanned, no_scan)  # the scan helps the per-corner law


def test_the_table_refuses_a_speed_of_no_whole_delay(capsys):
    assert bus_lq_table.main(["--speed", "7"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--speed 7" in err[0] and "whole number" in err[0]


def drawn_designs(model, rng) -> dict[str, np.ndarray]:
    """Gains on the bus's states of designs drawn over the decades the families span: full_lqr and lqr (8
    reference sets, acc_ref 1 m/s^2, as sim.design.lq's sweep), skyhook, hybrid and PD (8 each)."""
    laws = {}
    for i in range(8):
        p = FullLQRParams(travel_ref_m=10 ** rng.uniform(-3, 0), tyre_ref_m=10 ** rng.uniform(-4, -1),
                          force_ref_n=10 ** rng.uniform(2, 5))
        laws[f"full_lqr {i}"] = lqr_gain(vehicle(), p)
        laws[f"lqr {i}"] = bl.corner_law(model, vehicle(), p, corner_lqr_gain(corner_params(p)))[:, :model.states]
    for i in range(8):
        c_sky, c_ground = 10 ** rng.uniform(3, 5), 10 ** rng.uniform(2, 4)
        kp, kd = 10 ** rng.uniform(3, 6), 10 ** rng.uniform(2, 5)
        for name, corner in ((f"skyhook {i}", [0.0, c_sky, 0.0, 0.0]), (f"hybrid {i}", [0.0, c_sky, 0.0, -c_ground]),
                             (f"pd {i}", [kp, kd, 0.0, -kd])):  # F = -K (d, Y1', t, Y2'); PD: F = -kp d - kd d'
            laws[name] = bl.corner_law(model, vehicle(), FullLQRParams(), corner)[:, :model.states]
    return laws


@pytest.mark.slow
def test_no_design_of_the_bus_families_falls_below_the_swept_bound():
    """20 m/s (m = 300): three weight vectors; full_lqr and lqr with those references, six skyhooks, passive, and
    every drawn design (``drawn_designs``) on each; unstable designs skipped."""
    closest, stable = {}, 0
    rng = np.random.default_rng(22)
    drawn = None
    for p in (FullLQRParams(), FullLQRParams(travel_ref_m=0.01, force_ref_n=2000.0),
              FullLQRParams(tyre_ref_m=0.002, force_ref_n=20000.0)):
        model = bl.line_model(vehicle(), p, 20.0, PERIOD)
        best, _ = bl.optimum(model)
        drawn = drawn or drawn_designs(model, rng)  # the gains do not depend on the weights being checked
        for name, gain in {**vehicle_laws(model, p, c_sky=np.geomspace(1e3, 1e5, 6)), **drawn}.items():
            cost = bl.vehicle_law_cost(model, gain)
            if not np.isfinite(cost):
                continue
            stable += 1
            ratio = cost / best
            family = name.split()[0]
            closest[family] = min(closest.get(family, np.inf), ratio)
            assert ratio >= 1.0 - TOLERANCE, (p, name, ratio)
    assert stable > 120
    print(f"{stable} stable designs; closest approach, cost / J*:", {k: round(float(v), 5) for k, v in closest.items()})
