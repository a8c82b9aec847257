"""Road preview: the look-ahead sensor (sim.suite.preview) and the preview LQR (controllers/preview_lqr.py).

The preview gains are checked against the whole augmented Riccati equation
(the plant and the road's shift register), solved by scipy and by
python-control, not against the closed-form recursion the controller uses.
"""

import re

import numpy as np
import pytest
from scipy import integrate, linalg

from controllers.lqr import LQRParams, cost_matrices, design_model, lqr_gain
from controllers.preview_lqr import PreviewLQR, discrete_model, feedback_gain, preview_gains
from sim.analysis.preview import augmented_model as _augmented, gain_check, run
from sim.config import load_config
from sim.errors import ConfigError


@pytest.mark.parametrize("period, n", [(0.001, 1), (0.001, 40), (0.002, 150)], ids=["1ms-N1", "1ms-N40", "2ms-N150"])
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_preview_gains_solve_the_augmented_riccati_equation(period, n):
    p = LQRParams()
    a, b, q, r, s = _augmented(p, period, n)
    riccati = linalg.solve_discrete_are(a, b, q, r, s=s)
    gain = np.linalg.solve(r + b.T @ riccati @ b, b.T @ riccati @ a + s.T).ravel()
    np.testing.assert_allclose(gain[:4], feedback_gain(p, period), rtol=1e-9)
    kf = preview_gains(p, period, n)
    np.testing.assert_allclose(gain[4:], kf, rtol=0, atol=1e-9 * np.max(np.abs(kf)))
    assert max(gain_check(p, period, n)) < 1e-9  # the figure bench/bench_preview.py --part check prints


def test_preview_gains_agree_with_python_control_dlqr():
    import control  # python-control, the second independent solver (a dependency)
    p, period, n = LQRParams(), 0.001, 60
    a, b, q, r, s = _augmented(p, period, n)
    gain, _, _ = control.dlqr(a, b, q, r, s)
    kf = preview_gains(p, period, n)
    np.testing.assert_allclose(np.asarray(gain).ravel()[:4], feedback_gain(p, period), rtol=1e-8)
    np.testing.assert_allclose(np.asarray(gain).ravel()[4:], kf, rtol=0, atol=1e-8 * np.max(np.abs(kf)))


def test_sampled_cost_is_the_continuous_cost_over_a_period():
    """Van Loan's Qd, Nd, Rd against a quadrature of the continuous integrand with F held."""
    p, period = LQRParams(), 0.002
    a, b, _, _, _ = design_model(p)
    q, r, n = cost_matrices(p)
    abar = np.zeros((5, 5))
    abar[:4, :4], abar[:4, 4] = a, b
    qbar = np.block([[q, n], [n.T, r]])
    quad, _ = integrate.quad_vec(lambda t: linalg.expm(abar * t).T @ qbar @ linalg.expm(abar * t), 0, period,
                                 epsrel=1e-12)
    _, _, _, qd, rd, nd = discrete_model(p, period)
    np.testing.assert_allclose(np.block([[qd, nd], [nd.T, rd]]), quad, rtol=1e-8, atol=1e-12 * np.abs(quad).max())


def test_zero_horizon_is_the_discrete_lqr_and_tends_to_lqr_as_the_period_shrinks():
    """The feedback part is lqr.py's gain sampled: equal in the limit, first order in T (measured)."""
    p = LQRParams()
    continuous = lqr_gain(p)
    errors = [np.max(np.abs(feedback_gain(p, t) - continuous) / np.abs(continuous)) for t in (0.001, 0.0005)]
    assert errors[0] < 0.025  # 2.3 % at 1 kHz (the tyre-deflection gain), docs/preview.md
    assert 0.45 < errors[1] / errors[0] < 0.55  # O(T): halving T halves it
    controller = PreviewLQR(p, 0.001)
    np.testing.assert_array_equal(controller.gain, feedback_gain(p, 0.001))


def test_a_stale_scan_is_re_registered_not_shifted_in_time():
    controller = PreviewLQR(LQRParams(), 0.001)
    scan = np.random.RandomState(0).standard_normal(41) * 0.01
    shifted = np.concatenate([scan[7:], np.full(7, scan[-1])])  # what is left ahead, the rest level
    assert controller.feedforward(scan, 0.007) == controller.feedforward(shifted, 0.0)
    both = controller.feedforward(np.vstack([scan, scan]), np.array([0.0, 0.007]))  # per corner, vectorised
    np.testing.assert_allclose(both, [controller.feedforward(scan, 0.0), controller.feedforward(shifted, 0.0)], rtol=1e-12)
    assert controller.feedforward(scan, 0.05) == 0.0  # older than the scan is long: nothing ahead is known


def _config(*overrides):
    return load_config(None, ["simulation.duration_s=2", *overrides])


def test_perfect_preview_beats_the_plain_lqr_on_its_own_cost_on_the_bump():
    plain = run(_config(), "lqr", "bump")
    discrete = run(_config(), "preview_lqr", "bump")
    preview = run(_config("preview.range_m=2"), "preview_lqr", "bump")
    assert abs(discrete.cost - plain.cost) < 0.01 * plain.cost  # no sensor: the sampled LQR, within 1 %
    assert preview.cost < 0.85 * plain.cost  # 2 m of preview at 10 m/s: -20 % (docs/preview.md)
    assert preview.metrics["rms_tyre_load_ratio"] < plain.metrics["rms_tyre_load_ratio"]


def test_longer_preview_never_costs_more_on_the_bump():
    costs = [run(_config(f"preview.range_m={r}"), "preview_lqr", "bump").cost for r in (0.5, 1.0, 2.0, 4.0)]
    assert costs == sorted(costs, reverse=True)


# -- the sensor ------------------------------------------------------------------------------
def _observations(config, road="bump", steps=300, seed=0):
    from sim.suite.tasks import load_task as load

    env = load(road, {"config": config, "random": seed})
    observations = [env.reset().observation]
    for _ in range(steps):
        observations.append(env.step([0.0]).observation)
    return env, observations


def test_a_perfect_sensor_scans_the_road_ahead():
    env, observations = _observations(_config("preview.range_m=0.5"))
    road, period = env.task.road, 0.001
    for k in (0, 150, 300):
        scan = observations[k]["road_preview"]
        assert scan.shape == (51,)  # 0.5 m at 10 m/s and 1 ms: 50 samples ahead
        np.testing.assert_array_equal(scan, road.height(period * (k + np.arange(51))))
        assert observations[k]["road_preview_age_s"] == 0.0


def test_the_first_observation_holds_the_scan_of_step_0():
    """With no delay the scan taken at t = 0 is delivered at once: on the default step (rising from t = 0) the
    first observation is the rise ahead, not the level road assumed before any scan (a bug until 2026-12-24:
    the level road's placeholder carried the step number 0 and so passed for that scan)."""
    env, observations = _observations(_config("preview.range_m=0.5"), road="step", steps=2)
    expected = env.task.road.height(0.001 * np.arange(51))
    assert expected.max() > 0.09  # the 20 ms rise is within 0.5 m at 10 m/s
    np.testing.assert_array_equal(observations[0]["road_preview"], expected)


@pytest.mark.parametrize("road, speed", [("sine", 5.0), ("chirp", 20.0)])
def test_on_the_sine_and_the_chirp_the_scan_looks_ahead_at_their_speed(road, speed):
    """A function of time laid on the road at speed v: the sample d ahead is W(t + d / v), d = j v T."""
    config = _config("preview.range_m=0.5", f"roads.{road}.speed_m_s={speed}")
    env, observations = _observations(config, road=road)
    samples = round(0.5 / (speed * 0.001)) + 1
    for k in (0, 150, 300):
        scan = observations[k]["road_preview"]
        assert scan.shape == (samples,)
        np.testing.assert_array_equal(scan, env.task.road.height(0.001 * (k + np.arange(samples))))


def test_delay_noise_and_dropout():
    config = _config("preview.range_m=0.5", "preview.delay_s=0.01", "preview.noise_std_m=0.001",
                     "preview.dropout=0.3")
    env, observations = _observations(config)
    ages = np.array([float(o["road_preview_age_s"]) for o in observations])
    assert ages.min() == pytest.approx(0.01) and ages[:10].tolist() == pytest.approx(0.001 * (10 + np.arange(10)))
    held = np.mean(ages[11:] > 0.0105)
    assert 0.2 < held < 0.4  # a period's scan lost with probability 0.3
    k = 200
    taken = k - round(ages[k] / 0.001)
    error = observations[k]["road_preview"] - env.task.road.height(0.001 * (taken + np.arange(51)))
    assert 0.0005 < np.std(error) < 0.0015
    _, again = _observations(config)  # the same seed, the same scans
    np.testing.assert_array_equal(again[k]["road_preview"], observations[k]["road_preview"])
    _, other = _observations(config, seed=1)
    assert not np.array_equal(other[k]["road_preview"], observations[k]["road_preview"])


def test_the_rear_wheels_get_the_front_wheels_scans_wheelbase_over_speed_later():
    from sim.suite.tasks import load

    config = load_config(None, ["run.vehicle=full_bus", "simulation.duration_s=1", "preview.range_m=0.5",
                                "preview.rear=wheelbase", "preview.noise_std_m=0.001"])
    env = load("full_bus", "bump", {"config": config, "random": 0})
    observation, scans = env.reset().observation, []
    for _ in range(900):
        observation = env.step(np.zeros(4)).observation
        scans.append(observation["road_preview"].copy())
    # 6 m / 10 m/s = 600 periods: the rear's scan now is the front's of 600 periods ago, its noise too.
    np.testing.assert_array_equal(scans[850][2], scans[250][0])
    np.testing.assert_array_equal(scans[850][3], scans[250][1])
    truth = env.task.road.height(0.001 * (851 + np.arange(51)))[:, 2]
    assert 0.0005 < np.std(scans[850][2] - truth) < 0.0015 and np.abs(truth).max() > 0.01


def test_with_rear_both_the_rear_wheels_fuse_their_own_scan_and_the_fronts():
    from sim.suite.tasks import load

    def rear_errors(rear):
        config = load_config(None, ["run.vehicle=half_bus", "simulation.duration_s=1", "preview.range_m=0.5",
                                    f"preview.rear={rear}", "preview.noise_std_m=0.002"])
        env = load("half_bus", "bump", {"config": config, "random": 0})
        env.reset()
        errors = []
        for k in range(1, 901):
            observation = env.step(np.zeros(2)).observation
            if k > 600:  # the front's record reaches the rear wheel
                assert observation["road_preview_age_s"][1] == 0.0
                errors.append(observation["road_preview"][1] - env.task.road.height(0.001 * (k + np.arange(51)))[:, 1])
        return np.std(errors)

    own, both = rear_errors("own"), rear_errors("both")
    assert 0.0018 < own < 0.0022 and 0.0013 < both < 0.0016  # two independent scans: the noise / sqrt(2)


def test_two_stale_scans_fused_hold_the_farther_end_beyond_both():
    """Where neither scan reaches, the younger scan's far end is held (as one stale scan is), not the
    mean of two ends measured at different places, which would be a false step in the road."""
    from types import SimpleNamespace

    from sim.suite.preview import RoadPreview

    n, road = 5, lambda position: position + 2.0  # a ramp: height 2 m under the wheel now
    scan = lambda age: road(np.arange(n + 1) - age)  # sample j of a scan age periods old: j - age ahead
    for parts in ([(scan(2), 2), (scan(1), 1)], [(scan(1), 1), (scan(2), 2)]):
        fused = RoadPreview._fused(SimpleNamespace(n=n), parts)
        np.testing.assert_array_equal(fused, [2.0, 3.0, 4.0, 5.0, 6.0, 6.0])


def test_fast_loops_give_the_dm_control_episodes_bit_for_bit_with_the_sensor():
    from sim.suite.fast_episode import run_fast_bus_episode
    from sim.suite.episode import run_episode as run_bus_episode
    from sim.suite.episode import run_episode
    from sim.suite.fast_episode import run_fast_episode

    noisy = ["simulation.duration_s=0.6", "preview.range_m=0.5", "preview.delay_s=0.005", "preview.noise_std_m=0.001",
             "preview.dropout=0.2"]
    config = load_config(None, noisy)
    slow, fast = run_episode(config, "preview_lqr", "bump"), run_fast_episode(config, "preview_lqr", "bump")
    np.testing.assert_array_equal(slow.trace.to_array(), fast.trace.to_array())
    for rear in ("wheelbase", "both"):
        config = load_config(None, [*noisy, "run.vehicle=half_bus", f"preview.rear={rear}"])
        slow = run_bus_episode(config, "preview_lqr", "bump")
        fast = run_fast_bus_episode(config, "preview_lqr", "bump")
        np.testing.assert_array_equal(slow.trace.to_array(), fast.trace.to_array())
    assert np.abs(fast.trace.to_array()).max() > 0


def test_the_sensor_changes_nothing_for_a_controller_that_ignores_it():
    from sim.suite.fast_episode import run_fast_episode

    plain = run_fast_episode(_config(), "pid", "bump")
    scanned = run_fast_episode(_config("preview.range_m=1", "preview.noise_std_m=0.01"), "pid", "bump")
    np.testing.assert_array_equal(plain.trace.to_array(), scanned.trace.to_array())


# -- bad input -------------------------------------------------------------------------------
@pytest.mark.parametrize("options, match", [
    (["--set", "preview.range_m=-1"], r"--set preview.range_m=-1: preview.range_m: -1.0 must be >= 0"),
    (["--set", "preview.dropout=1.5"], r"preview.dropout: 1.5 must be a probability in \[0, 1\]"),
    (["--set", "preview.delay_s=0.0015"], r"preview.delay_s: 0.0015 must be a whole multiple"),
    (["--road", "iso", "--set", "preview.range_m=6"], r"preview.range_m: 6.0 m looks past the end of the iso road"),
    (["--road", "csv", "--duration", "20", "--set", "preview.range_m=2"],
     r"looks past the end of the csv road: the run ends at 200 m"),
    (["--vehicle", "half_bus", "--road", "rig", "--set", "preview.range_m=2"], r"the rig road has none"),
    (["--set", "preview.range_m=0.001"], r"shorter than one sample"),
    (["--set", "preview.rear=front"], r"preview.rear: .front. must be one of own, wheelbase, both"),
], ids=["negative", "dropout", "delay", "iso-end", "csv-end", "no-speed", "below-a-sample", "rear"])
def test_bad_preview_input_is_one_line_and_exit_2(options, match, capsys, tmp_path):
    from sim import run as sim_run

    assert sim_run.main(["--ctrl", "preview_lqr", "--out", str(tmp_path / "out"), *options]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert re.search(match, err), err
    assert not (tmp_path / "out").exists()


def test_bus_range_beyond_the_iso_road_is_refused_before_work():
    from sim.suite import preview

    config = load_config(None, ["run.vehicle=full_bus", "run.road=iso", "preview.range_m=6"])
    with pytest.raises(ConfigError, match="looks past the end of the iso road"):
        preview.sample_count(config, "iso")


def test_warnings_for_who_ignores_or_lacks_the_preview(capsys, tmp_path):
    from sim import run as sim_run

    assert sim_run.main(["--ctrl", "pid", "--duration", "0.1", "--out", str(tmp_path / "a"),
                         "--set", "preview.range_m=1"]) == 0
    assert "warning: preview: pid does not use the road preview" in capsys.readouterr().err
    assert sim_run.main(["--ctrl", "preview_lqr", "--duration", "0.1", "--out", str(tmp_path / "b")]) == 0
    assert "preview_lqr without a road preview" in capsys.readouterr().err


# -- the bus and the benchmark -----------------------------------------------------------------
def _rear_cost(*options):
    import types

    from sim.analysis.preview import lqr_cost
    from sim.suite.fast_episode import run_fast_bus_episode

    config = load_config(None, ["run.vehicle=full_bus", "simulation.duration_s=1.5", *options])
    result = run_fast_bus_episode(config, "preview_lqr", "bump")
    assert result.ok, result.message
    trace = result.trace
    return sum(lqr_cost(types.SimpleNamespace(body_acc=trace[f"body_acc_{c}"], Y1=trace[f"Y1_{c}"], Y2=trace[f"Y2_{c}"],
                                              W=trace[f"W_{c}"], F=trace[f"F_{c}"]), LQRParams(), 0.001)
               for c in ("rl", "rr"))


def test_on_the_bus_the_wheelbase_preview_hides_the_sensor_delay_from_the_rear_wheels():
    blind = _rear_cost()
    own = _rear_cost("preview.range_m=2", "preview.delay_s=0.05")
    wheelbase = _rear_cost("preview.range_m=2", "preview.delay_s=0.05", "preview.rear=wheelbase")
    assert wheelbase < own < blind  # 50 ms of the 600 ms wheelbase delay: the rear's scans are never late


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_the_benchmark_runs_preview_lqr_with_the_sensor_on(tmp_path, capsys):
    from sim import benchmark

    out = tmp_path / "bench"
    assert benchmark.main(["--ctrl", "lqr", "preview_lqr", "--duration", "1", "--seeds", "1", "--out", str(out)]) == 0
    text = (out / "benchmark.md").read_text()
    rows = {line.split("|")[2].strip(): line for line in text.splitlines() if line.startswith("| bump")}
    assert rows["lqr"] != rows["preview_lqr"]
    assert "--ctrl preview_lqr --set preview.range_m=2" in text


def test_sim_batch_refuses_a_preview_it_cannot_give(tmp_path, capsys):
    from sim.batch.__main__ import main

    base = tmp_path / "base.yaml"
    base.write_text("preview: {range_m: 2.0}\n")
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(f"base_config: {base}\ncontrollers: [preview_lqr]\nduration_s: 0.1\n")
    assert main([str(sweep), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "has no road-preview sensor" in err, err
