"""The LQ trade-off limit (sim.design.lq): on the white-velocity road (ISO 8608 waviness 2, no band
limits), in the continuous form on both sides, no design of another family costs less than the LQR
designed for the same weights, q . E[z^2] >= J*(q), beyond the numerical tolerance."""

import numpy as np
import pytest

from controllers.robust_design import SynthesisError
from sim.config import load_config
from sim.design import exact as ex
from sim.design import lq
from sim.design.families import FAMILIES, Context

CONTEXT = Context.of(load_config())
WHITE = ex.Road("C", 20.0, 2.0, None)
TOLERANCE = 1e-9


def _weights(rng, count):
    """(q_a, q_s, q_t, q_f): acceleration 1, the rest over the decades a bus designer weighs."""
    return [np.array([1.0, 10 ** rng.uniform(0, 5), 10 ** rng.uniform(2, 8), 10 ** rng.uniform(-10, -5)])
            for _ in range(count)]


def _designs(rng, family, count):
    """Random designs of ``family`` over wide log ranges, the stable ones (the bound is for stable loops)."""
    ranges = {"skyhook": {"c_sky": (1e2, 2e5)}, "groundhook": {"c_ground": (1e2, 5e4)},
              "hybrid": {"c_sky": (1e2, 2e5), "c_ground": (1e2, 5e4)}, "p": {"kp": (1e2, 1e6)},
              "pi": {"kp": (1e2, 1e6), "ki": (1e2, 1e5)}, "pd": {"kp": (1e2, 1e6), "kd": (1e2, 1e5)},
              "pid": {"kp": (1e2, 1e6), "ki": (1e2, 1e5), "kd": (1e2, 1e5)},
              **dict.fromkeys(("hinf", "h2"), {"acc_weight": (0.1, 10.0), "travel_ref_m": (1e-3, 0.3),
                                               "tyre_ref_m": (3e-4, 3e-2), "force_ref_n": (300.0, 3e4)})}[family]
    out = []
    while len(out) < count:
        values = {**FAMILIES[family].defaults(CONTEXT.config),
                  **{p: float(10 ** rng.uniform(np.log10(lo), np.log10(hi))) for p, (lo, hi) in ranges.items()}}
        try:
            out.append(lq.mean_squares(CONTEXT, family, values, WHITE))
        except (ValueError, SynthesisError):  # unstable (no stationary statistics), or no controller
            continue
    return out


BOUNDED = ("skyhook", "groundhook", "hybrid", "p", "pi", "pd", "pid", "hinf", "h2")
# The quarter bus's exact families this test leaves out, and why (test_every_family_is_bounded_or_excluded).
EXCLUDED = {"passive": "a point of every case below (Table 1's)", "lqr": "the limit itself",
            "preview_lqr": "it sees the road ahead, so it is not causal in the road and the limit does not bind it: "
                           "it falls below (tests/test_design_preview.py, docs/design.md)"}


def test_every_family_is_bounded_or_excluded():
    """A new quarter-bus family with exact values joins the bound's test or states why it does not."""
    exact = {n for n, f in FAMILIES.items() if not f.simulated and not f.buses_only}
    assert exact == set(BOUNDED) | set(EXCLUDED)


@pytest.mark.parametrize("family", BOUNDED)
def test_no_design_of_another_family_falls_below_the_lq_limit(family):
    rng = np.random.default_rng(22)
    designs = _designs(rng, family, 25)
    passive = lq.mean_squares(CONTEXT, "passive", FAMILIES["passive"].defaults(CONTEXT.config), WHITE)
    closest = np.inf
    for weights in _weights(rng, 8):
        bound = lq.lq_optimum(CONTEXT, weights, WHITE)
        for point in [*designs, passive]:
            ratio = lq.quadratic_cost(point, weights) / bound
            closest = min(closest, ratio)
            assert ratio >= 1.0 - TOLERANCE, (family, weights, ratio)
    assert np.isfinite(closest)
    print(f"{family}: closest approach {closest:.4f} J*")  # docs/design.md quotes these (pytest -s)


def test_the_lqr_is_the_optimum_of_its_own_weights_only():
    """The check can fail: an LQR designed for other weights costs more under these (strictly)."""
    weights = np.array([1.0, 400.0, 1e6, 1e-8])
    other = np.array([1.0, 4.0, 1e4, 1e-6])
    bound = lq.lq_optimum(CONTEXT, weights, WHITE)
    values = {**FAMILIES["lqr"].defaults(CONTEXT.config), **lq.references(other)}
    mismatched = lq.quadratic_cost(lq.mean_squares(CONTEXT, "lqr", values, WHITE), weights)
    assert mismatched > bound * (1 + 1e-3)


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_the_swept_lqr_gives_a_front_on_the_iso_road():
    """lq_front on a band-limited ISO road: stable, non-dominated, ordered along the first objective."""
    from sim.design.study import Study

    study = Study("t", "<test>", "", "quarter_bus", None, CONTEXT.config, (ex.Road("C", 20.0),),
                  ("wk_rms_body_acc_m_s2", "rms_suspension_travel_m"), (), {}, {}, {})
    front = lq.lq_front(CONTEXT, study)
    wk = [r["objectives"]["wk_rms_body_acc_m_s2"] for r in front]
    travel = [r["objectives"]["rms_suspension_travel_m"] for r in front]
    assert len(front) >= 10 and wk == sorted(wk) and travel == sorted(travel, reverse=True)
