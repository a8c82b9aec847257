"""full_mpc (controllers.mpc_coupled): with no constraint active its first move is the discrete full-state LQR's
(a DARE solved here on full_lqr's model and cost, sampled by scipy's own zero-order hold); the corners' force and
rate limits hold; bad input stops sim.run in one line."""

import numpy as np
import pytest
from scipy import linalg, signal

from controllers.full_lqr import design
from sim.config import load_config
from sim.suite.episode import build_bus_controller
from sim.suite.fast_episode import run_fast_bus_episode

PERIOD_S = 0.001


def _discrete_gain(controller):
    """K of the discrete LQR of full_lqr's cost: the plant held by scipy's cont2discrete, the cost's integral over
    a period by quadrature of e^(A s) (independent of the Van Loan exponential the controller uses)."""
    a, b, q, r, cross, _ = design(controller.vehicle, controller.params)
    n, m = b.shape
    ad, bd, *_ = signal.cont2discrete((a, b, np.eye(n), np.zeros((n, m))), PERIOD_S, method="zoh")
    qd, rd, nd = quadrature_cost(a, b, q, r, cross)
    p = linalg.solve_discrete_are(ad, bd, qd, rd, s=nd)
    return np.linalg.solve(rd + bd.T @ p @ bd, bd.T @ p @ ad + nd.T)


def quadrature_cost(a, b, q, r, cross):
    """(Qd, Rd, Nd): the cost x'Qx + 2x'N F + F'RF over one period with F held, by 8-point Gauss quadrature of
    e^(A s) (not the Van Loan exponential the controllers use)."""
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = a, b
    weights = np.block([[q, cross], [cross.T, r]])
    nodes, w = np.polynomial.legendre.leggauss(8)
    total = np.zeros_like(weights)
    for node, weight in zip(nodes, w):
        phi = linalg.expm(block * PERIOD_S * (node + 1) / 2)
        total += weight * PERIOD_S / 2 * phi.T @ weights @ phi
    return total[:n, :n], total[n:, n:], total[:n, n:]


@pytest.mark.parametrize("vehicle", ["half_bus", "full_bus"])
def test_unconstrained_first_move_is_the_discrete_full_lqrs(vehicle):
    config = load_config(None, [f"run.vehicle={vehicle}", "actuator.force_limit_n=null"])
    controller = build_bus_controller(config, "full_mpc")
    gain = _discrete_gain(controller)
    size = gain.shape[1]
    rng = np.random.default_rng(0)
    for _ in range(3):  # positions of mm, velocities of cm/s to dm/s
        x0 = rng.standard_normal(size) * np.r_[2e-3 * np.ones(size // 2), 5e-2 * np.ones(size // 2)]
        plan, status = controller.plan(x0)
        expected = -gain @ x0
        error = np.abs(plan[0] - expected).max() / np.abs(expected).max()
        assert status == "solved" and error <= 1e-6, (plan[0], expected)
    assert controller.constrained == 0  # no bound acted, and the count says so


@pytest.mark.parametrize("solver, needed", [("active_set", 100), ("osqp", 200)])
def test_the_corners_limits_hold_on_the_pothole(solver, needed):
    """1.5 kN and 50 kN/s per corner: both reached, never passed; the default budget (1000 iterations) suffices,
    where a smaller one (active set: 100 constraints added or dropped; osqp: 200 ADMM iterations, mpc's) leaves
    solves to the fallback (the next test)."""
    config = load_config(None, ["run.vehicle=full_bus", "actuator.force_limit_n=1500", "actuator.rate_limit_n_s=50000",
                                "simulation.duration_s=1", f"controllers.full_mpc.solver={solver}"])
    controller = build_bus_controller(config, "full_mpc")
    forces = []
    inner = controller.__call__

    class Recorder(type(controller)):
        pass

    controller.__class__ = Recorder
    Recorder.__call__ = lambda self, observation: forces.append(inner(observation)) or forces[-1]
    result = run_fast_bus_episode(config, controller, "pothole")
    forces = np.array(forces)
    steps = np.abs(np.diff(np.vstack([np.zeros(4), forces]), axis=0)) / PERIOD_S
    assert result.ok and result.metrics["mpc_solves"] == 1000 and result.metrics["mpc_failed_solves"] == 0
    assert np.abs(forces).max() == 1500.0 and 0.99 * 50000 < steps.max() <= 50000 * (1 + 1e-9)
    assert result.metrics["mpc_max_iterations"] > needed
    assert 0 < result.metrics["mpc_constrained_periods"] <= 4 * 1000  # summed over the corners
    print(f"full_mpc ({solver}), 1.5 kN and 50 kN/s on the pothole: at most {result.metrics['mpc_max_iterations']} "
          "iterations")


@pytest.mark.parametrize("solver, budget", [("active_set", 100), ("osqp", 200)])
def test_a_smaller_budget_falls_back_counted_within_the_limits(solver, budget):
    config = load_config(None, ["run.vehicle=full_bus", "actuator.force_limit_n=1500", "actuator.rate_limit_n_s=50000",
                                "simulation.duration_s=1", f"controllers.full_mpc.max_iterations={budget}",
                                f"controllers.full_mpc.solver={solver}"])
    result = run_fast_bus_episode(config, "full_mpc", "pothole")
    failed = result.metrics["mpc_failed_solves"]
    assert result.ok and failed > 0 and f"mpc: {failed} of 1000 QP solves failed" in result.message
    print(f"full_mpc ({solver}) with a budget of {budget} iterations: {result.message}")
    assert max(result.metrics[f"{c}_peak_force_n"] for c in ("fl", "fr", "rl", "rr")) <= 1500.0


def test_a_horizon_of_zero_stops_sim_run_in_one_line(tmp_path, capsys):
    from sim import run

    code = run.main(["--vehicle", "full_bus", "--ctrl", "full_mpc", "--set", "controllers.full_mpc.horizon=0",
                     "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "controllers.full_mpc.horizon: 0 must be an integer >= 1" in err[0], err
    assert not (tmp_path / "out").exists()


def test_an_unknown_solver_stops_sim_run_in_one_line(tmp_path, capsys):
    from sim import run

    code = run.main(["--vehicle", "full_bus", "--ctrl", "full_mpc", "--set", "controllers.full_mpc.solver=qp",
                     "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "controllers.full_mpc.solver: 'qp'; allowed: active_set, osqp" in err[0], err
    assert not (tmp_path / "out").exists()


def test_polishing_can_be_switched_off_as_on_the_quarter_bus():
    """``polish: false`` is a switch, not a number: full_mpc's parameter check (every number > 0, inherited from
    full_lqr's) refused it with "polish: False must be > 0"; it reaches OSQP's settings now."""
    from controllers.mpc_coupled import FullMPCParams

    base = {"horizon": 5}
    assert FullMPCParams(**base, polish=False).polish is False and FullMPCParams(**base).polish is True
    with pytest.raises(ValueError, match="tolerance: 0.0 must be > 0"):
        FullMPCParams(**base, tolerance=0.0)
