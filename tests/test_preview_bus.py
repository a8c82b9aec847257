"""The preview LQR on the bus with the rear wheels reading the front wheels' scans (sim/analysis/preview_bus.py,
``preview.rear`` wheelbase or both) on the 1 kHz loop, each against an independent route: the sensor and the
controller themselves run on a sinusoidal road (sim.suite.preview.RoadPreview, PreviewLQR.feedforward), the
same information two ways (no delay, a whole lag: the front's record is the rear wheel's own scan), the line sums
of a long road, and MuJoCo (slow)."""

import math

import numpy as np
import pytest

import controllers
from sim.analysis import frequency as fr
from sim.analysis.preview_bus import BusFeedforward, rear_lag
from sim.config import load_config
from sim.design.bus import BusContext
from sim.design.exact import OBJECTIVES, Road
from sim.design.families import FAMILIES
from sim.suite.preview import RoadPreview

PERIOD = 0.001
COMFORT = {"travel_ref_m": 0.2, "tyre_ref_m": 0.02, "force_ref_n": 20000.0}


@pytest.fixture(scope="module")
def full_bus():
    return BusContext.of(load_config(), "full_bus")


@pytest.mark.parametrize("vehicle, rear, speed, delay", [
    ("full_bus", "wheelbase", 20.0, 0), ("full_bus", "wheelbase", 23.0, 20), ("full_bus", "both", 23.0, 20),
    ("full_bus", "both", 20.0, 7), ("full_bus", "own", 23.0, 20), ("full_bus", "wheelbase", 7.0, 870),
    ("half_bus", "both", 23.0, 20)])
def test_the_frequency_form_is_the_sensor_and_the_controller_run_on_a_sinusoid(full_bus, vehicle, rear, speed, delay):
    """On a 3-Hz sinusoid on the left track (the rear wheel wheelbase / v later, exactly), the feed-forward the
    controller computes each period from the sensor's observations settles to Re(F e^(jwTk)) of ``forces``, to 1e-9
    of its amplitude: at 23 m/s the lag 6 / 0.023 = 260.87 periods rounds to 261 (the record 0.13 ms off the rear
    road), at 7 m/s the delay (870 periods) exceeds the lag (857): the front has no preview left, the rear 27 of
    its 40 samples; the half bus (stations fl, rl) likewise."""
    context = full_bus if vehicle == "full_bus" else BusContext.of(load_config(), vehicle)
    vehicle = context.plant.vehicle
    controller = controllers.make("preview_lqr", PERIOD, COMFORT, None)
    n, frequency = 40, 3.0
    lag = rear_lag(context.params.wheelbase_m, speed, PERIOD)
    left = fr.tracks(vehicle)["left"]
    weights = fr.track_weights(vehicle, left, [frequency], speed)  # (1, stations)
    steps = lag + delay + n + 400
    t = np.arange(steps + n + 1) * PERIOD
    # each wheel's road: the left track's W = cos(w t) met (x_front - x_s) / v later; the right track level
    samples = np.real(weights[0][:, None] * np.exp(2j * math.pi * frequency * t)[None, :])
    names = [s.name for s in vehicle.stations]
    followers = {} if rear == "own" else {i: (names.index("f" + c[1:]), lag) for i, c in enumerate(names)
                                           if c.startswith("r")}
    sensor = RoadPreview(samples, n, delay, 0.0, 0.0, PERIOD, followers=followers, fuse=rear == "both")
    random = np.random.default_rng(0)
    model = BusFeedforward(controller, vehicle, n, delay, rear, lag).forces([frequency], weights)[0]
    worst = 0.0
    for k in range(steps):
        observation = {}
        sensor.observe(observation, k * PERIOD, random)
        if k < steps - 50:
            continue
        force = controller.feedforward(observation["road_preview"], observation["road_preview_age_s"])
        expected = np.real(model * np.exp(2j * math.pi * frequency * k * PERIOD))
        worst = max(worst, float(np.max(np.abs(force - expected))))
    assert np.max(np.abs(model[list(left)])) > 10.0  # N per m: the feed-forward is there
    assert worst < 1e-9 * np.max(np.abs(model))


def _evaluate(context, family, rear=None, **changes):
    values = {**FAMILIES[family].defaults(context.config), **COMFORT, "preview_m": 1.0, **changes}
    return context.evaluate(FAMILIES[family], values, [Road("C", 20.0)], OBJECTIVES)[0]


def test_the_front_record_is_the_rear_wheels_own_scan_without_delay_and_longer_with_one(full_bus):
    """At 20 m/s the lag is a whole 300 periods (m T = wheelbase / v), so without a delay the front's record is the
    rear wheel's own scan: own and wheelbase agree to 1e-9 in every objective. With a 50-ms delay the own scan loses
    50 of its 50 samples (1 m: no preview left) while the record keeps them all (it is 300 periods old anyway): the
    rear seats' Wk falls, and both (the two fused: the same heights where both reach) is wheelbase."""
    own, wheelbase = _evaluate(full_bus, "preview_lqr"), _evaluate(full_bus, "preview_lqr_wheelbase")
    for name in OBJECTIVES:
        assert wheelbase[name] == pytest.approx(own[name], rel=1e-9), name
    delayed = BusContext.of(load_config(None, ["preview.delay_s=0.05"]), "full_bus")
    late_own, late_wheelbase = _evaluate(delayed, "preview_lqr"), _evaluate(delayed, "preview_lqr_wheelbase")
    fused = load_config(None, ["run.vehicle=full_bus", "preview.delay_s=0.05", "preview.rear=both"])
    both = BusContext.of(fused, "full_bus")
    late_both = _evaluate(both, "preview_lqr")
    for name in OBJECTIVES:
        assert late_both[name] == pytest.approx(late_wheelbase[name], rel=1e-9), name
    assert late_wheelbase["wk_rms_body_acc_m_s2"] < late_own["wk_rms_body_acc_m_s2"] * (1 - 1e-3)


@pytest.mark.slow  # the 600-s road's 34 000 lines: 9-19 s of CPU
def test_the_band_integral_is_the_line_sums_of_a_long_road():
    """preview_lqr_wheelbase (a 2-m scan, 20 ms late) on the full bus: the design's band integral is the expected
    value of a 600-s road's lines through ``exact_bus_sampled`` (the run's own config, rear: wheelbase) to 0.1 %
    (a 200-s road's travel is 0.22 % off: its lowest lines are 1/4000 cycles/m apart)."""
    from sim.analysis.stationary_sampled import exact_bus_sampled
    from sim.design.verify import bus_worst

    delayed = BusContext.of(load_config(None, ["preview.delay_s=0.02"]), "full_bus")
    band = _evaluate(delayed, "preview_lqr_wheelbase", preview_m=2.0)
    sets = [f"controllers.preview_lqr.{k}={v}" for k, v in COMFORT.items()]
    config = load_config(None, ["run.vehicle=full_bus", "simulation.duration_s=600", "preview.range_m=2.0",
                                "preview.rear=wheelbase", "preview.delay_s=0.02", *sets])
    lines = bus_worst(exact_bus_sampled(config, 0, "preview_lqr")["expected"], config)
    for name in ("wk_rms_body_acc_m_s2", "rms_suspension_travel_m", "rms_tyre_load_ratio", "rms_force_n"):
        assert band[name] == pytest.approx(lines[name], rel=1e-3), name


@pytest.mark.slow  # a 60-s full-bus MuJoCo run: about 10 s of CPU (both: the sinusoid's check above, 13 s more here)
def test_a_60_s_mujoco_run_holds_the_exact_sampled_value():
    """The config's preview LQR with a 1-m scan 20 ms late at 23 m/s (lag 261 periods, the record 0.13 ms off the
    rear road) on the full bus, seed 0: every seat's Wk within 1 % and every corner's travel, tyre load and force
    within 2 % of the sampled loop's value on the run's own lines (measured: seats -0.53 to -0.11 %, corners down
    to -1.4 %, as with every wheel's own scan: the run's start)."""
    from sim.analysis import stationary
    from sim.analysis.stationary_sampled import exact_bus_sampled
    from sim.suite.fast_episode import run_fast_bus_episode

    config = load_config(None, ["run.vehicle=full_bus", "simulation.duration_s=60", "preview.range_m=1.0",
                                "actuator.force_limit_n=null", "preview.rear=wheelbase", "preview.delay_s=0.02",
                                "roads.iso.speed_m_s=23"])
    exact = exact_bus_sampled(config, 0, "preview_lqr")["generator"]
    metrics = run_fast_bus_episode(config, "preview_lqr", "iso", 0).metrics
    for key in [k for k in exact if k.startswith("seat_") and k.endswith("_wk_rms_m_s2")]:
        assert metrics[key] == pytest.approx(exact[key], rel=0.01), key
    for corner in ("fl", "fr", "rl", "rr"):
        for metric in stationary.CORNER_METRICS:
            key = f"{corner}_{metric}"
            assert metrics[key] == pytest.approx(exact[key], rel=0.02), key


def test_the_shipped_study_loads_and_the_quarter_bus_refuses_the_wheelbase_family(tmp_path):
    """configs/design/full_preview.yaml: the three families on the full bus with the 2-m sensor 50 ms late; its
    front point's config runs the wheelbase family with preview.rear wheelbase (sim.design.files), and the family
    is the bus's."""
    import yaml

    from sim.design.files import design_config
    from sim.design.study import load_study
    from sim.errors import ConfigError

    study = load_study("configs/design/full_preview.yaml")
    assert set(study.families) == {"lqr", "preview_lqr", "preview_lqr_wheelbase"}
    assert (study.config.preview.range_m, study.config.preview.delay_s, study.config.preview.rear) == (2.0, 0.05, "own")
    values = {**FAMILIES["preview_lqr_wheelbase"].defaults(study.config), "preview_m": 2.0}
    config = design_config(study, "preview_lqr_wheelbase", values, 0)
    assert (config.preview.rear, config.preview.range_m, config.run.controller) == ("wheelbase", 2.0, "preview_lqr")
    data = {"vehicle": "quarter_bus", "roads": [{"road_class": "C", "speed_m_s": 20.0}], "constraints": {},
            "objectives": ["wk_rms_body_acc_m_s2"], "families": {"preview_lqr_wheelbase": {"preview_m": [0.0, 2.0]}}}
    (tmp_path / "q.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="reads the front wheels' scans at the rear: it needs vehicle half_bus"):
        load_study(tmp_path / "q.yaml")


def test_the_command_refuses_a_bad_speed_in_one_line(capsys):
    from sim.analysis.preview_bus import main

    assert main(["--speed", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--speed 0.0" in err


def test_the_stationary_command_prints_the_preview_lqr_on_the_sampled_loop_alone(capsys):
    """``python -m sim.analysis.stationary_sampled --ctrl preview_lqr`` with a scan (it stopped with a traceback
    before: the preview LQR has no continuous form): its continuous cells are "-", its 1 kHz cells printed."""
    from sim.analysis.stationary_sampled import main

    assert main(["--ctrl", "preview_lqr", "--set", "preview.range_m=1", "--set", "preview.rear=wheelbase"]) == 0
    row = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("| preview_lqr |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1::3] == ["-"] * 4 and all(float(c) > 0 for c in cells[2::3]), row
