"""full_mpc with road preview (controllers.mpc_coupled_preview): with no constraint active its first move is the
whole-vehicle preview LQR's, the augmented Riccati equation (plant and the register of road rates) solved here by
scipy on a plant held by ``signal.cont2discrete``, its road input and coordinates derived here by least squares;
without a scan nothing of the road is used; with the force limit active the preview pays on the half bus's bump."""

import numpy as np
import pytest
from scipy import linalg, signal

from controllers.full_lqr import design
from sim.analysis import reference
from sim.config import load_config
from sim.suite.episode import build_bus_controller, build_controller
from tests.test_mpc_coupled import PERIOD_S, quadrature_cost

FREE = ["actuator.force_limit_n=null", "actuator.rate_limit_n_s=null", "controllers.full_mpc.compression_travel_m=10",
        "controllers.full_mpc.rebound_travel_m=10"]


def _preview_lqr_gain(controller, samples: int) -> np.ndarray:
    """K of F = -K (x, w_k .. w_(k+N-1)) (rates time-major), the augmented DARE of the module text."""
    vehicle = controller.vehicle
    a, b, q, r, cross, g = design(vehicle, controller.params)
    _, b_w, b_wd, _ = reference.state_matrices(vehicle)
    n, m = b.shape
    c, half = b_w.shape[1], n // 2
    # The estimate's coordinates q - S W: S W the q whose (d, t) = (0, W) in least squares.
    s = np.linalg.lstsq(g, np.vstack([np.zeros((c, c)), np.eye(c)]), rcond=None)[0]
    e = b_wd.copy()
    e[:half] -= s
    ad, bde, *_ = signal.cont2discrete((a, np.hstack([b, e]), np.eye(n), np.zeros((n, m + c))), PERIOD_S)
    bd, ed = bde[:, :m], bde[:, m:]
    qd, rd, nd = quadrature_cost(a, b, q, r, cross)
    size = n + samples * c
    big_a = np.zeros((size, size))
    big_a[:n, :n], big_a[:n, n:n + c] = ad, ed
    big_a[n:size - c, n + c:] = np.eye((samples - 1) * c)  # the register shifts up one period
    big_b = np.vstack([bd, np.zeros((samples * c, m))])
    big_q = linalg.block_diag(qd, np.zeros((samples * c, samples * c)))
    big_n = np.vstack([nd, np.zeros((samples * c, m))])
    p = linalg.solve_discrete_are(big_a, big_b, big_q, rd, s=big_n)
    return np.linalg.solve(rd + big_b.T @ p @ big_b, big_b.T @ p @ big_a + big_n.T)


@pytest.mark.parametrize("vehicle, samples", [("half_bus", 30), ("half_bus", 12), ("full_bus", 30), ("quarter_bus", 30)])
def test_unconstrained_first_move_is_the_whole_vehicle_preview_lqrs(vehicle, samples):
    """Horizon 20: 30 samples reach past it (the terminal cost's b_H), 12 end inside it."""
    config = load_config(None, [f"run.vehicle={vehicle}", *FREE])
    build = build_controller if vehicle == "quarter_bus" else build_bus_controller
    controller = build(config, "full_mpc")
    controller = getattr(controller, "coupled", controller)  # the quarter bus's: controllers.one_station's wrapper
    gain = _preview_lqr_gain(controller, samples)
    size, corners = gain.shape[1] - samples * len(controller.corners), len(controller.corners)
    rng = np.random.default_rng(1)
    for _ in range(3):  # mm and cm/s; road rates of 0.1 m/s
        x0 = rng.standard_normal(size) * np.r_[2e-3 * np.ones(size // 2), 5e-2 * np.ones(size // 2)]
        rates = 0.1 * rng.standard_normal((corners, samples))
        plan, status = controller.plan(x0, rates=rates)
        expected = -gain @ np.concatenate([x0, rates.T.ravel()])
        error = np.abs(plan[0] - expected).max() / np.abs(expected).max()
        assert status == "solved" and error <= 1e-6, (plan[0], expected, error)


def test_without_a_scan_no_road_term_is_used():
    """Preview off: the episode is the level-road QP's, the road's terms never read (removed, the run the same)."""
    from sim.suite.fast_episode import run_fast_bus_episode

    config = load_config(None, ["run.vehicle=half_bus", "actuator.force_limit_n=1500", "simulation.duration_s=0.6"])
    plain = run_fast_bus_episode(config, "full_mpc", "bump")
    stripped = build_bus_controller(config, "full_mpc")
    stripped._road = stripped._q_road = stripped._extension = None
    again = run_fast_bus_episode(config, stripped, "bump")
    assert plain.ok and again.ok and np.array_equal(plain.trace["F_fl"], again.trace["F_fl"])
    assert np.array_equal(plain.trace["F_rl"], again.trace["F_rl"]) and np.abs(plain.trace["F_fl"]).max() == 1500.0


def test_the_half_bus_warp_share_is_zero_and_the_full_bus_reports_its_own():
    half = build_bus_controller(load_config(None, ["run.vehicle=half_bus"]), "full_mpc")
    full = build_bus_controller(load_config(None, ["run.vehicle=full_bus"]), "full_mpc")
    assert half.warp_share < 1e-12 and 0.01 < full.warp_share < 1.0


def test_with_the_force_limit_active_the_preview_beats_the_level_road_plan_on_the_bump():
    from sim.analysis.full_mpc_compare import episode_cost

    base = ["run.vehicle=half_bus", "actuator.force_limit_n=2000", "simulation.duration_s=1.5"]
    plain = episode_cost(load_config(None, base), "full_mpc", "bump")
    ahead = episode_cost(load_config(None, [*base, "preview.range_m=0.5"]), "full_mpc", "bump")
    assert ahead["peak F N"] == 2000.0 and ahead["failed solves"] == 0
    assert ahead["J"] < 0.97 * plain["J"], (ahead, plain)
    print(f"half bus, bump, 2 kN, 1.5 s: full_mpc J {plain['J']:.5f}, with 0.5 m preview {ahead['J']:.5f}")


@pytest.mark.parametrize("options, match", [
    (["--set", "controllers.full_mpc.horizon=0"], "controllers.full_mpc.horizon: 0 must be an integer >= 1"),
    (["--road", "rig", "--set", "preview.range_m=0.5"], "the rig road has none"),
    (["--vehicle", "quarter_bus", "--set", "preview.range_m=0.5", "--set", "preview.rear=wheelbase"],
     "preview.rear: 'wheelbase' does nothing for run.vehicle quarter_bus"),  # one wheel: no rear to follow
])
def test_bad_input_is_one_line_and_exit_2(options, match, capsys, tmp_path):
    from sim import run

    code = run.main(["--vehicle", "half_bus", "--ctrl", "full_mpc", *options, "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and match in err[0], err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("module, argv, match", [
    ("full_mpc_compare", ["--duration", "0"], "--duration: 0 s; allowed: more than 0, at most 60"),
    ("full_mpc_compare", ["--set", "controllers.full_mpc.horizon=0"], "controllers.full_mpc.horizon: 0 must be"),
    ("full_mpc_compare", ["--vehicle", "quarter_bus"], "--vehicle: 'quarter_bus'; allowed: half_bus, full_bus"),
    ("robust_price", ["--vehicle", "rig"], "--vehicle: 'rig' is not a vehicle; allowed: quarter_bus, half_bus"),
])
def test_the_table_commands_refuse_bad_input_in_one_line(module, argv, match, capsys):
    import importlib

    try:
        code = importlib.import_module(f"sim.analysis.{module}").main(argv)
    except SystemExit as stop:  # argparse's error: the process's exit code
        code = stop.code
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert code == 2 and len(err) == 1 and match in err[0] and not captured.out, (err, captured.out)
