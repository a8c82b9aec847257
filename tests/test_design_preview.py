"""The preview LQR as a design family (sim.design.preview): its exact values on the 1 kHz loop against an
independent route and MuJoCo, its config round trip, its refusals, and the white-velocity cost's two routes."""

import pytest

from controllers.lqr import LQRParams
from sim.config import load_config
from sim.design import exact as ex
from sim.design import lq
from sim.design import preview as pv
from sim.design.families import FAMILIES, Context
from sim.errors import ConfigError

CONFIG = load_config()
CONTEXT = Context.of(CONFIG)
WHITE = ex.Road("C", 20.0, 2.0, None)
ROAD = ex.Road("C", 20.0)
PARAMS = LQRParams()
WEIGHTS = [PARAMS.acc_ref_m_s2**-2, PARAMS.travel_ref_m**-2, PARAMS.tyre_ref_m**-2, PARAMS.force_ref_n**-2]
DESIGN = {"travel_ref_m": 0.08, "tyre_ref_m": 0.01, "force_ref_n": 8000.0, "preview_m": 2.0}


def test_the_continuous_lqr_cost_is_the_riccati_value():
    """J* two ways: the project's lqr loop by Lyapunov (sim.design.lq) and sigma^2 E'PE of the Riccati solution."""
    assert pv.continuous_preview_cost(PARAMS, 0.0, WHITE) == pytest.approx(lq.lq_optimum(CONTEXT, WEIGHTS, WHITE),
                                                                            rel=1e-9)


def test_the_sampled_preview_cost_agrees_with_the_continuous_preview_law():
    """The discrete Lyapunov route against Bender's continuous formula (an independent route): within the 1 kHz
    sampling's share, 1e-3 of J, at 0.05 and 0.15 s."""
    for samples in (50, 150):
        sampled = pv.white_velocity_cost(PARAMS, 0.001, samples, WHITE)
        assert sampled == pytest.approx(pv.continuous_preview_cost(PARAMS, samples * 0.001, WHITE), rel=1e-3)


def test_without_preview_the_sampled_lqr_stays_above_the_lq_limit_and_preview_falls_below():
    bound = lq.lq_optimum(CONTEXT, WEIGHTS, WHITE)
    costs = [pv.white_velocity_cost(PARAMS, 0.001, n, WHITE) / bound for n in (0, 20, 100, 200)]
    assert 1.0 <= costs[0] < 1.0 + 1e-4           # a causal sampled law: at or above the limit, by its sampling
    assert all(b < a for a, b in zip(costs, costs[1:]))  # each longer preview lowers the cost
    assert costs[2] < 0.97 and costs[3] < 0.9     # 0.1 s: 4 % below the limit, 0.2 s: 12 % (docs/design.md)


def test_the_family_value_is_the_configs_loop_on_a_denser_grid():
    """The family's exact values (4 001 points) against sim.analysis.stationary.exact_rms's ideal spectrum (20 001
    points) of the config the design writes (controllers.preview_lqr and preview.range_m): the round trip."""
    from sim.analysis.metrics import static_tyre_load_n
    from sim.analysis.preview import sampled_loop
    from sim.analysis.stationary import IsoRoad, exact_rms
    from sim.design.files import design_config
    from sim.design.study import Study
    from sim.suite.episode import build_controller

    family = FAMILIES["preview_lqr"]
    values = {**family.defaults(CONFIG), **DESIGN}
    objectives = tuple(ex.OBJECTIVES)
    ours = CONTEXT.evaluate(family, values, [ROAD], objectives)[0]
    study = Study("t", "<test>", "", "quarter_bus", None, CONFIG, (ROAD,), objectives, (), {}, {},
                  {"points": 1, "seeds": 1, "duration_s": 60.0})
    config = design_config(study, "preview_lqr", values, 0)
    assert config.preview.range_m == 2.0 and config.controllers.get("preview_lqr")["travel_ref_m"] == 0.08
    form, ahead = sampled_loop(config, build_controller(config, "preview_lqr"))
    assert ahead is not None
    theirs = exact_rms(CONTEXT.plant, form, IsoRoad.from_config(config), static_tyre_load_n(CONFIG.plant), ahead)
    for name in objectives:
        assert ours[name] == pytest.approx(theirs["ideal"][name], rel=1e-4), name
    without = CONTEXT.evaluate(family, {**values, "preview_m": 0.0}, [ROAD], objectives)[0]
    assert max(abs(without[n] / ours[n] - 1.0) for n in objectives) > 0.01  # the feed-forward is in the value


@pytest.mark.slow  # a 30-s MuJoCo run: 3-8 s on this machine
def test_the_exact_sampled_loop_is_what_mujoco_runs():
    """One 30-s MuJoCo run against the exact values of its own road lines (sim.analysis.stationary's generator):
    within 3 % (the run starts at rest; measured 0.04-0.7 % over 60 s)."""
    from sim.analysis.stationary import exact_for_config
    from sim.design.files import design_config
    from sim.design.study import Study
    from sim.suite.fast_episode import run_fast_episode

    values = {**FAMILIES["preview_lqr"].defaults(CONFIG), **DESIGN}
    study = Study("t", "<test>", "", "quarter_bus", None, CONFIG, (ROAD,), (), (), {}, {},
                  {"points": 1, "seeds": 1, "duration_s": 30.0})
    config = design_config(study, "preview_lqr", values, 0)
    exact = exact_for_config(config, "preview_lqr")["generator"]
    run = run_fast_episode(config, "preview_lqr", "iso", 0)
    for name in ("wk_rms_body_acc_m_s2", "rms_suspension_travel_m", "rms_tyre_load_ratio", "rms_force_n"):
        assert run.metrics[name] == pytest.approx(exact[name], rel=0.03), name


@pytest.mark.parametrize("change, message", [
    ({"roads": [{"road_class": "C", "speed_m_s": 20.0, "band_cycles_m": None}]}, "white-velocity road"),
    ({"base_config": "noisy.yaml"}, "makes the scans random"),
    ({"families": {"preview_lqr_wheelbase": {"preview_m": [0.0, 2.0, "linear"]}}}, "needs vehicle half_bus or full_bus"),
    ({"families": {"preview_lqr": {"preview_m": [0.001, 1.0]}}}, "at least one sample"),
])
def test_the_study_refuses_what_the_family_cannot_take(tmp_path, change, message):
    import yaml

    from sim.design.study import load_study

    data = {"roads": [{"road_class": "C", "speed_m_s": 20.0}], "objectives": ["wk_rms_body_acc_m_s2"],
            "constraints": {}, "families": {"preview_lqr": {"preview_m": [0.0, 2.0, "linear"]}}, **change}
    if "base_config" in data:  # a noisy sensor: random scans
        (tmp_path / "noisy.yaml").write_text("preview: {noise_std_m: 0.001}\n")
        data["base_config"] = str(tmp_path / "noisy.yaml")
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=message):
        load_study(path)

