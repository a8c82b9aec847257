"""mpc (controllers.mpc): with no constraint active its first move is the discrete LQR's and the preview LQR's,
each from a Riccati equation solved here; its forces keep the force and rate limits; bad input stops before any
run in one line."""

import numpy as np
import pytest
from scipy import linalg

import controllers
from controllers.lqr import LQRParams
from controllers.preview_lqr import discrete_model
from sim.analysis.preview import augmented_model
from sim.config import load_config
from sim.errors import ConfigError

PERIOD_S = 0.001
# Quarter-bus states (x1, x2, x3, x4) inside the rattle space: 1 cm travel, body and wheel moving.
STATES = np.array([[0.01, 0.05, -0.001, 0.2], [-0.02, -0.1, 0.002, -0.4], [0.0, 0.3, 0.0, 0.0]])


def _mpc(**params):
    return controllers.make("mpc", PERIOD_S, params, force_limit_n=None)


def _discrete_lqr_gain() -> np.ndarray:
    """K of the discrete LQR on lqr.py's sampled cost, from scipy's DARE solved here."""
    ad, bd, _, qd, rd, nd = discrete_model(LQRParams(), PERIOD_S)
    p = linalg.solve_discrete_are(ad, bd, qd, rd, s=nd)
    return np.linalg.solve(rd + bd.T @ p @ bd, bd.T @ p @ ad + nd.T).ravel()


def _augmented_gain(samples: int) -> np.ndarray:
    """The gain on (x, w_0 .. w_(N-1)) of the whole preview problem as one DARE (sim.analysis.preview)."""
    a, b, q, r, s = augmented_model(LQRParams(), PERIOD_S, samples)
    p = linalg.solve_discrete_are(a, b, q, r, s=s)
    return np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a + s.T).ravel()


@pytest.mark.parametrize("horizon", [1, 20, 50])
def test_unconstrained_first_move_is_the_discrete_lqrs(horizon):
    mpc, gain = _mpc(horizon=horizon), _discrete_lqr_gain()
    errors = []
    for x0 in STATES:
        plan, status = mpc.plan(x0)
        expected = -gain @ x0
        errors.append(abs(plan[0] - expected) / abs(expected))
        assert status == "solved" and errors[-1] <= 1e-6, (plan[0], expected)
    assert mpc.constrained == 0  # no bound acted: the count that admits the LQR's exact values says so
    print(f"mpc horizon {horizon}, no scan: first move against the discrete LQR's, largest relative error "
          f"{max(errors):.1e}")


@pytest.mark.parametrize("horizon, samples", [(50, 30), (20, 60)], ids=["scan-within-horizon", "scan-beyond-horizon"])
def test_unconstrained_first_move_with_a_scan_is_the_preview_lqrs(horizon, samples):
    """A road of rates up to 0.3 m/s (a 5 cm, 1 m dip at 10 m/s) over the scan; the preview LQR's law from the
    augmented DARE, the terminal cost beyond a shorter horizon the same system's cost-to-go."""
    mpc, gain = _mpc(horizon=horizon), _augmented_gain(samples)
    rates = 0.3 * np.sin(np.arange(samples) / 7.0)
    errors = []
    for x0 in STATES:
        plan, status = mpc.plan(x0, rates)
        expected = -gain @ np.concatenate([x0, rates])
        errors.append(abs(plan[0] - expected) / abs(expected))
        assert status == "solved" and errors[-1] <= 1e-6, (plan[0], expected)
    print(f"mpc horizon {horizon}, scan of {samples} rates: first move against the augmented DARE's preview LQR, "
          f"largest relative error {max(errors):.1e}")


def test_the_controller_gives_the_preview_lqrs_force_on_the_same_observations():
    """Through __call__ (the state estimate, the scan's rates re-registered by its age), against preview_lqr."""
    mpc = _mpc(horizon=20)
    preview = controllers.make("preview_lqr", PERIOD_S, {}, force_limit_n=None)
    rng = np.random.default_rng(0)
    for k in range(50):
        observation = {"suspension_deflection": 0.01 * rng.standard_normal(), "body_velocity": 0.1 * rng.standard_normal(),
                       "wheel_velocity": 0.3 * rng.standard_normal(), "body_acceleration": rng.standard_normal(),
                       "wheel_acceleration": 10 * rng.standard_normal(),
                       "road_preview": np.cumsum(1e-3 * rng.standard_normal(41)), "road_preview_age_s": (k % 3) * PERIOD_S}
        got, expected = mpc(observation), preview(observation)
        assert abs(got - expected) <= 1e-6 * abs(expected), (k, got, expected)


def _episode_forces(config, road="bump"):
    """The forces the mpc commands in an episode (before the actuator's own limits), and the result."""
    from sim.suite.episode import build_controller
    from sim.suite.fast_episode import run_fast_episode

    inner = build_controller(config, "mpc")

    class Recorder:
        name, forces = "mpc", []

        def reset(self):
            inner.reset()

        def __call__(self, observation):
            self.forces.append(inner(observation))
            return self.forces[-1]

        def episode_metrics(self):
            return inner.episode_metrics()

        def episode_message(self):
            return inner.episode_message()

    recorder = Recorder()
    result = run_fast_episode(config, recorder, road, 0)
    return np.array(recorder.forces), result


def test_the_force_limit_holds_and_is_reached_on_the_bump():
    forces, result = _episode_forces(load_config(None, ["actuator.force_limit_n=1500", "simulation.duration_s=2"]))
    assert result.ok and result.metrics["mpc_failed_solves"] == 0 and result.metrics["mpc_solves"] == len(forces)
    assert np.abs(forces).max() <= 1500.0 and np.abs(forces).max() == 1500.0  # active, never beyond
    assert 0 < result.metrics["mpc_constrained_periods"] < len(forces)


def test_a_period_counts_as_constrained_exactly_when_its_first_move_leaves_the_unconstrained_laws():
    """The count (``mpc_constrained_periods``) tells whether a bound acted from the unconstrained optimum alone;
    checked here against what the QP did: where it counts, the plan's first force is not the discrete LQR's
    (by more than 1e-4), and where it does not, it is (to 1e-6, as above)."""
    mpc = controllers.make("mpc", PERIOD_S, {"max_iterations": 4000}, force_limit_n=1500.0)
    gain = _discrete_lqr_gain()
    counted = []
    for scale in (0.01, 0.1, 0.3, 1.0, 3.0, 10.0):  # the LQR's force for the largest far beyond 1.5 kN
        for x0 in STATES * scale:
            before = mpc.constrained
            plan, status = mpc.plan(x0)
            expected, acted = -gain @ x0, mpc.constrained > before
            counted.append(acted)
            error = abs(plan[0] - expected) / max(abs(expected), 1.0)
            assert status == "solved" and (error > 1e-4 if acted else error <= 1e-6), (scale, x0, plan[0], expected)
    assert any(counted) and not all(counted)


def test_the_rate_limit_of_the_config_holds():
    config = load_config(None, ["actuator.rate_limit_n_s=20000", "simulation.duration_s=2"])
    forces, result = _episode_forces(config)
    steps = np.abs(np.diff(np.concatenate([[0.0], forces]))) / PERIOD_S
    assert result.ok and steps.max() <= 20000.0 * (1 + 1e-9) and steps.max() > 0.99 * 20000.0, steps.max()


def test_a_failed_solve_runs_the_last_plan_shifted_and_is_counted():
    """A budget of one iteration (the active-set solver's: one constraint added) cannot solve a step with the limit
    active: each failure applies the last solved plan's next force, and the episode's message and metrics say how
    many failed."""
    config = load_config(None, ["actuator.force_limit_n=1500", "simulation.duration_s=1",
                                "controllers.mpc.max_iterations=1", "controllers.mpc.polish=false"])
    forces, result = _episode_forces(config)
    failures = result.metrics["mpc_failed_solves"]
    assert result.ok and 0 < failures <= len(forces) and f"mpc: {failures} of {len(forces)} QP solves failed" \
        in result.message
    assert np.abs(forces).max() <= 1500.0


def test_sim_run_says_when_solves_failed(tmp_path, capsys):
    """The run completes (the fallback's forces are within the limits) and says how many solves failed: in the
    table, on stderr and in metrics.json (the budget here: one iteration, too few once the limit is active)."""
    import json

    from sim import run

    code = run.main(["--ctrl", "mpc", "--road", "bump", "--duration", "0.5", "--set", "actuator.force_limit_n=1500",
                     "--set", "controllers.mpc.max_iterations=1", "--out", str(tmp_path / "out")])
    captured = capsys.readouterr()
    document = json.loads((tmp_path / "out" / "metrics.json").read_text())
    failed = document["metrics"]["mpc_failed_solves"]
    assert code == 0 and failed > 0 and f"mpc: {failed} of 500 QP solves failed" in document["message"]
    assert f"warning: mpc on bump: mpc: {failed} of 500" in captured.err and document["message"] in captured.out


@pytest.mark.parametrize("params, match", [
    ({"horizon": 0}, r"controllers.mpc.horizon: 0 must be an integer >= 1"),
    ({"acc_ref_m_s2": -1.0}, r"controllers.mpc.acc_ref_m_s2: -1.0 must be > 0"),
    ({"travel_slack_weight": -5.0}, r"controllers.mpc.travel_slack_weight: -5.0 must be > 0"),
    ({"compression_travel_m": 0.0}, r"controllers.mpc.compression_travel_m: 0.0 must be > 0"),
    ({"rate_limit_n_s": -1.0}, r"controllers.mpc.rate_limit_n_s: -1.0 must be > 0"),
    ({"horizon": 2.5}, r"controllers.mpc.horizon: 2.5 must be an integer"),
    ({"solver": "qpoases"}, r"controllers.mpc.solver: 'qpoases'; allowed: active_set, osqp"),
], ids=["horizon-0", "negative-weight", "negative-slack-weight", "no-rattle-space", "negative-rate", "horizon-float",
        "unknown-solver"])
def test_bad_parameters_are_refused_in_one_line(params, match):
    with pytest.raises(ConfigError, match=match):
        controllers.make("mpc", PERIOD_S, params)


@pytest.mark.parametrize("yaml, message", [
    ("controllers:\n  mpc:\n    horizon: 0\n", "controllers.mpc.horizon: 0 must be an integer >= 1"),
    ("controllers:\n  mpc:\n    force_ref_n: -5000.0\n", "controllers.mpc.force_ref_n: -5000.0 must be > 0"),
    ("nonlinear:\n  rebound_travel_m: 0.0\n", "rebound_travel_m"),
], ids=["horizon-0", "negative-weight", "no-rattle-space"])
def test_bad_input_stops_sim_run_before_any_run(tmp_path, capsys, yaml, message):
    from sim import run

    config = tmp_path / "bad.yaml"
    config.write_text(yaml)
    code = run.main(["--config", str(config), "--ctrl", "mpc", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and message in err[0], err
    assert not (tmp_path / "out").exists()


def test_the_lean_loop_gives_the_suites_episode_and_metrics():
    """The solve counts reach metrics.json through both loops (sim.suite.episode, sim.suite.fast_episode)."""
    from sim.suite.episode import run_episode
    from sim.suite.fast_episode import run_fast_episode

    config = load_config(None, ["actuator.force_limit_n=1500", "simulation.duration_s=0.5"])
    slow, fast = run_episode(config, "mpc", "bump"), run_fast_episode(config, "mpc", "bump")
    assert np.array_equal(slow.trace.to_array(), fast.trace.to_array())
    assert slow.metrics == fast.metrics and fast.metrics["mpc_solves"] == 500


def test_an_episode_does_not_depend_on_the_episodes_before_it():
    """reset() restores OSQP's step size and warm start: the same controller's second episode (after one on
    another road) is a fresh controller's, bit for bit."""
    from sim.suite.episode import build_controller
    from sim.suite.fast_episode import run_fast_episode

    config = load_config(None, ["actuator.force_limit_n=1500", "simulation.duration_s=0.5"])
    used = build_controller(config, "mpc")
    run_fast_episode(config, used, "step")
    again, fresh = run_fast_episode(config, used, "bump"), run_fast_episode(config, "mpc", "bump")
    assert np.array_equal(again.trace.to_array(), fresh.trace.to_array())


def test_the_bus_runs_one_mpc_per_corner():
    from sim.suite.episode import build_bus_controller
    from sim.suite.fast_episode import run_fast_bus_episode

    config = load_config(None, ["run.vehicle=full_bus", "simulation.duration_s=0.5", "actuator.force_limit_n=1500"])
    bus = build_bus_controller(config, "mpc")
    assert not bus.vectorised and len({id(c) for c in bus.controllers}) == 4
    result = run_fast_bus_episode(config, bus, "pothole")
    assert result.ok and result.metrics["mpc_solves"] == 4 * 500 and result.metrics["mpc_failed_solves"] == 0
    assert max(result.metrics[f"{corner}_peak_force_n"] for corner in bus.corners) <= 1500.0


def _cost(config, name, road):
    from sim.analysis.preview import lqr_cost
    from sim.suite.episode import build_controller
    from sim.suite.fast_episode import run_fast_episode

    controller = build_controller(config, name)
    result = run_fast_episode(config, controller, road, 0)
    assert result.ok, result.message
    return lqr_cost(result.trace, controller.params, PERIOD_S), result.metrics


@pytest.mark.parametrize("road, overrides", [
    ("bump", []),
    ("bump", ["preview.range_m=0.5", "roads.bump.height_m=-0.05", "roads.bump.length_m=1.0"]),
], ids=["bump", "dip-with-preview"])
def test_it_beats_lqr_clipped_to_the_same_limit_on_lqrs_cost(road, overrides):
    """docs/robust.md's table (python -m sim.analysis.mpc_compare): J below clipped lqr's at 2 kN, H = 50. On the
    dip without preview it does not (+0.08 %), and the table says so."""
    config = load_config(None, ["actuator.force_limit_n=2000", "controllers.mpc.horizon=50", *overrides])
    mpc, _ = _cost(config, "mpc", road)
    lqr, _ = _cost(config, "lqr", road)
    assert mpc < 0.995 * lqr, (mpc, lqr)


def test_the_soft_travel_limit_takes_travel_off_the_step():
    """The 10 cm step passes the 80 mm rattle space: the slack's cost makes the mpc hold the travel lower than
    clipped lqr (at a higher J), and the lower the limit, the lower the peak."""
    base = ["actuator.force_limit_n=2000", "simulation.duration_s=1.5"]
    _, lqr = _cost(load_config(None, base), "lqr", "step")
    _, mpc = _cost(load_config(None, base), "mpc", "step")
    _, tight = _cost(load_config(None, [*base, "nonlinear.compression_travel_m=0.05", "nonlinear.rebound_travel_m=0.05"]),
                     "mpc", "step")
    assert tight["peak_deflection_m"] < mpc["peak_deflection_m"] < lqr["peak_deflection_m"] - 1e-3, (tight, mpc, lqr)


@pytest.mark.parametrize("name", ["mpc", "full_mpc"])
@pytest.mark.parametrize("solver", ["active_set", "osqp"])
def test_a_subclass_s_own_clip_bounds_the_force_it_applies_and_the_rate_it_steps_from(name, solver):
    """A subclass that narrows ``clip`` to 700 N (the actuator allows 1500): each solver's force stays within it,
    and the rate limit counts from the force applied, not the period's own clip."""
    from sim.batch.compiled_laws import law_of
    from sim.suite.episode import build_controller
    from sim.suite.fast_episode import run_fast_episode

    config = load_config(None, ["actuator.force_limit_n=1500", "actuator.rate_limit_n_s=200000",
                                "simulation.duration_s=1", f"controllers.{name}.solver={solver}"])
    inner = build_controller(config, name)
    target = getattr(inner, "coupled", inner)  # the quarter bus's full_mpc is a FullMPC behind controllers.one_station
    target.__class__ = type("Narrower", (type(target),), {"clip": lambda self, force: np.clip(force, -700.0, 700.0)})
    assert law_of(inner) is None  # the compiled loop refuses it: the Python loop calls its clip
    forces = []

    class Recorder:
        def __getattr__(self, key):  # reset, episode_metrics, ... are the controller's
            return getattr(inner, key)

        def __call__(self, observation):
            forces.append(float(np.ravel(inner(observation))[0]))
            return forces[-1]

    Recorder.name = name
    result = run_fast_episode(config, Recorder(), "bump", 0)
    steps = np.abs(np.diff(np.concatenate([[0.0], forces]))) / PERIOD_S
    assert result.ok and np.abs(forces).max() == 700.0, np.abs(forces).max()
    assert steps.max() <= 200000.0 * (1 + 1e-9), steps.max()


def test_a_subclass_with_its_own_road_terms_keeps_the_python_loop():
    """The compiled law takes the road level (no preview in a compiled episode): a subclass that reads the road
    otherwise is refused there, with the reason."""
    from controllers.mpc import MPC
    from sim.batch.compiled_laws import law_and_reason

    mpc = _mpc()
    assert law_and_reason(mpc)[0] is not None
    mpc.__class__ = type("OwnRoad", (MPC,), {"_road_rates": lambda self, observation: np.full(5, 0.1)})
    law, reason = law_and_reason(mpc)
    assert law is None and reason == "OwnRoad: its own __call__, reset, road terms or state estimate"
