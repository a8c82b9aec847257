"""Whole-vehicle (coupled) controllers of the half and full bus (controllers/coupled.py, controllers/full_lqr.py)."""

import json
import math

import control
import numpy as np
import pytest

from controllers import coupled
from controllers.coupled_base import corner_to_modal_map, distribution_matrix
from controllers.full_lqr import FullLQRParams, design, lqr_gain
from models import bus as mb
from sim import run
from models.vehicle import from_bus
from sim.analysis import reference
from sim.config import load_config
from sim.suite.episode import build_bus_controller
from sim.suite.fast_episode import run_fast_bus_episode
from sim.suite.vehicles import bus_parameters


def _config(vehicle="full_bus", *overrides):
    return load_config(None, [f"run.vehicle={vehicle}", "simulation.duration_s=1.0", *overrides])


def _bus(vehicle="full_bus", *overrides):
    return bus_parameters(_config(vehicle, *overrides), vehicle)


# -- the distribution, by hand ----------------------------------------------------------------

def test_distribution_of_the_default_full_bus_by_hand():
    # a = b = 3 m, y = +-1.05 m: T's rows are orthogonal, T T' = diag(4, 4 * 9, 4 * 1.05^2), and
    # pinv(T) = T' (T T')^-1: F_c = Fz / 4 - x_c M_theta / 36 + y_c M_phi / 4.41.
    expected = np.array([[0.25, -3 / 36, 1.05 / 4.41], [0.25, -3 / 36, -1.05 / 4.41],
                         [0.25, 3 / 36, 1.05 / 4.41], [0.25, 3 / 36, -1.05 / 4.41]])
    assert np.allclose(distribution_matrix(_bus()), expected, rtol=0, atol=1e-15)
    # A heave force of 4 kN alone: 1 kN at every corner; a roll moment of 4.2 kN m alone: +-1 kN, left up.
    assert np.allclose(distribution_matrix(_bus()) @ [4000.0, 0, 0], [1000.0] * 4)
    assert np.allclose(distribution_matrix(_bus()) @ [0, 0, 4200.0], [1000.0, -1000.0, 1000.0, -1000.0])


def test_distribution_of_a_loaded_bus_gives_the_modal_forces_with_least_norm():
    bus = _bus("full_bus", "bus.cg_x_m=-0.5", "bus.cg_y_m=0.2")
    t, p = corner_to_modal_map(bus), distribution_matrix(bus)
    where = mb.corner_positions_m(bus)
    assert t[1, 0] == -where["fl"][0] and t[2, 1] == where["fr"][1]  # -x_c and +y_c
    assert np.allclose(t @ p, np.eye(3), atol=1e-12)
    # Least norm: F is orthogonal to T's null space (the warp), found here by hand: n with T n = 0.
    x, y = (np.array([where[c][i] for c in mb.CORNERS["full_bus"]]) for i in (0, 1))
    null = np.linalg.svd(t)[2][-1]
    assert np.allclose(t @ null, 0, atol=1e-12) and np.allclose(p.T @ null, 0, atol=1e-12)
    assert np.allclose(null @ np.ones(4), 0) and np.allclose(null @ x, 0) and np.allclose(null @ y, 0)


def test_half_bus_distribution_is_the_inverse():
    t = corner_to_modal_map(_bus("half_bus"))
    assert t.shape == (2, 2) and np.allclose(t, [[1, 1], [-3, 3]])
    assert np.allclose(distribution_matrix(_bus("half_bus")) @ t, np.eye(2))


def _observation(**body):
    values = {"heave_velocity": 0.0, "pitch_rate": 0.0, "roll_rate": 0.0, "roll": 0.0}
    values.update(body)
    return {k: np.array(v) for k, v in values.items()}


def test_modal_skyhook_forces_by_hand():
    controller = coupled.make_coupled("modal_skyhook", _bus(), 1e-3, {"c_heave": 10000.0, "c_pitch": 36000.0,
                                                                      "c_roll": 4410.0, "k_roll": 44100.0})
    # Z' = 0.1 m/s: Fz = -1000 N, 250 N down at every corner.
    assert np.allclose(controller(_observation(heave_velocity=0.1)), [-250.0] * 4)
    # theta' = 0.1 rad/s (nose going down): M = -3600 N m, the front pushed up by 3600/36*3 = 300 N each.
    assert np.allclose(controller(_observation(pitch_rate=0.1)), [300.0, 300.0, -300.0, -300.0])
    # phi' = 0.1 and phi = 0.01 rad (left side going up): M = -441 - 441 N m, left pulled down by 882*1.05/4.41.
    assert np.allclose(controller(_observation(roll_rate=0.1, roll=0.01)), [-210.0, 210.0, -210.0, 210.0])


def test_modal_skyhook_clips_each_corner():
    controller = coupled.make_coupled("modal_skyhook", _bus(), 1e-3, None, force_limit_n=1000.0)
    assert np.allclose(controller(_observation(heave_velocity=1.0)), [-1000.0] * 4)


@pytest.mark.parametrize("vehicle", ["half_bus", "full_bus"])
def test_default_modal_skyhook_is_the_decoupled_skyhook_on_the_symmetric_bus(vehicle):
    # Null gains are c_sky x sum of lever^2; with T's rows orthogonal, pinv(T) diag(T T') = T', so the
    # modal skyhook's F_c = -c_sky (Z' - x_c theta' + y_c phi') = -c_sky Y1_c': the decoupled skyhook's.
    config = _config(vehicle, "roads.pothole.depth_m=0.05")
    road = "pothole" if vehicle == "full_bus" else "bump"
    whole = run_fast_bus_episode(config, "modal_skyhook", road, seed=0)
    corners = run_fast_bus_episode(config, "skyhook", road, seed=0)
    assert whole.ok and corners.ok
    a, b = whole.trace.to_array(), corners.trace.to_array()
    assert np.abs(a - b).max() <= 1e-9 * np.abs(b).max()
    assert np.abs(whole.trace["F_fl"]).max() > 100.0  # not trivially zero


def test_roll_skyhook_reduces_the_roll_of_the_pothole():
    config = _config()
    sky = run_fast_bus_episode(config, "skyhook", "pothole", seed=0).metrics
    roll = run_fast_bus_episode(config, "roll_skyhook", "pothole", seed=0).metrics
    assert roll["peak_roll_rad"] < 0.75 * sky["peak_roll_rad"]


# -- the full-state LQR -----------------------------------------------------------------------

def _python_control_gain(bus, p):
    """K of python-control's lqr, the cost built here from the reference's matrices by another route:
    z = (accelerations, travel, tyre, F) = Cz x + Dz F, travel_c = B_F[:, c]' q (the lever of corner c)."""
    vehicle = from_bus(bus)
    a, _, _, b = reference.state_matrices(vehicle)
    eq = reference.equations(vehicle)
    n, nb, nc = len(eq.coordinates), eq.body_coordinates, len(eq.stations)
    refs = [p.heave_acc_ref_m_s2, p.pitch_acc_ref_rad_s2, p.roll_acc_ref_rad_s2][:nb]
    levers = [nc, sum(s.x_m ** 2 for s in vehicle.stations), sum(s.y_m ** 2 for s in vehicle.stations)]
    refs = [p.acc_ref_m_s2 / math.sqrt(lever) if ref is None else ref for ref, lever in zip(refs, levers)]
    cz = np.zeros((nb + 3 * nc, 2 * n))
    dz = np.zeros((nb + 3 * nc, nc))
    cz[:nb], dz[:nb] = a[n:n + nb], b[n:n + nb]
    cz[nb:nb + nc, :n] = eq.force_input.T
    cz[nb + nc:nb + 2 * nc, nb:n] = np.eye(nc)
    dz[nb + 2 * nc:] = np.eye(nc)
    weights = np.diag([1 / r**2 for r in refs] + [1 / p.travel_ref_m**2] * nc + [1 / p.tyre_ref_m**2] * nc
                      + [1 / p.force_ref_n**2] * nc)
    q, r = cz.T @ weights @ cz, dz.T @ weights @ dz
    if p.roll_ref_rad is not None and nb == 3:
        q[2, 2] += 1 / p.roll_ref_rad**2
    gain, _, _ = control.lqr(a, b, (q + q.T) / 2, (r + r.T) / 2, cz.T @ weights @ dz)
    return np.asarray(gain)


@pytest.mark.parametrize("vehicle,overrides", [
    ("full_bus", ()), ("half_bus", ()),
    ("full_bus", ("bus.cg_x_m=-0.5", "bus.cg_y_m=0.2", "bus.corners.rl.k1=90000.0")),
])
@pytest.mark.parametrize("refs", [{}, {"roll_acc_ref_rad_s2": 0.2, "force_ref_n": 2000.0, "heave_acc_ref_m_s2": 0.3},
                                  {"roll_ref_rad": 0.001}])
def test_full_lqr_gain_matches_python_control(vehicle, overrides, refs):
    bus = _bus(vehicle, *overrides)
    p = FullLQRParams(**refs)
    gain = lqr_gain(bus, p)
    n_states = 14 if vehicle == "full_bus" else 8
    assert gain.shape == (len(mb.CORNERS[vehicle]), n_states)
    reference = _python_control_gain(bus, p)
    assert np.abs(gain - reference).max() <= 1e-6 * np.abs(reference).max()
    a, b, *_ = design(bus, p)
    assert np.linalg.eigvals(a - b @ gain).real.max() < -0.5  # the design's closed loop is stable


def test_full_lqr_tyre_estimate_follows_the_true_tyre_deflection():
    config = _config("full_bus", "simulation.duration_s=2.0")
    controller = build_bus_controller(config, "full_lqr")
    estimates = []
    result = run_fast_bus_episode(config, _Recorder(controller, estimates), "pothole", seed=0)
    assert result.ok
    trace = result.trace
    estimate = np.array(estimates)[: len(trace)]
    for i, c in enumerate(mb.CORNERS["full_bus"]):
        true = trace[f"Y2_{c}"] - trace[f"W_{c}"]
        late = trace.t >= 0.1
        error = np.abs(estimate[late, i] - true[late]).max()
        assert error <= 0.05 * np.abs(true).max() + 1e-7, c


class _Recorder(coupled.WholeVehicleController):
    """Wraps a whole-vehicle controller, keeping its tyre-deflection estimate after every call."""

    Params = FullLQRParams

    def __init__(self, inner, estimates):
        super().__init__(inner.params, inner.control_period_s, inner.force_limit_n, inner.bus)
        self.inner, self.estimates, self.name = inner, estimates, inner.name

    def reset(self):
        self.inner.reset()
        self.estimates.clear()

    def __call__(self, observation):
        force = type(self.inner).__call__(self.inner, observation)
        self.estimates.append(self.inner.tyre_deflection_estimate.copy())
        return force


def test_full_lqr_runs_the_half_and_full_bus_and_beats_passive_in_heave():
    for vehicle, road in (("half_bus", "bump"), ("full_bus", "pothole")):
        config = _config(vehicle, "simulation.duration_s=3.0")
        lqr = run_fast_bus_episode(config, "full_lqr", road, seed=0)
        passive = run_fast_bus_episode(config, "passive", road, seed=0)
        assert lqr.ok and passive.ok
        assert lqr.metrics["rms_heave_acc_m_s2"] < passive.metrics["rms_heave_acc_m_s2"]
        assert np.abs(lqr.trace["F_fl"]).max() <= config.actuator.force_limit_n


# -- the command line -------------------------------------------------------------------------

@pytest.mark.parametrize("name", sorted(coupled.COUPLED))
def test_sim_run_full_bus_pothole(tmp_path, capsys, name):
    out = tmp_path / name
    assert run.main(["--vehicle", "full_bus", "--ctrl", name, "--road", "pothole", "--out", str(out),
                     "--duration", "0.5"]) == 0
    assert capsys.readouterr().out.startswith("full_bus, pothole road, 0.5 s, whole-vehicle control")
    document = json.loads((out / "metrics.json").read_text())
    assert document["status"] == "ok" and document["controller"] == name
    assert math.isfinite(document["metrics"]["peak_roll_rad"])


@pytest.mark.parametrize("argv,words", [
    (["--vehicle", "full_bus", "--ctrl", "modal_skyhook", "--set", "controllers.modal_skyhook.c_roll=-1.0"],
     "controllers.modal_skyhook"),
    (["--vehicle", "full_bus", "--ctrl", "full_lqr", "--set", "controllers.full_lqr.travel_ref_m=0"],
     "travel_ref_m"),
    (["--vehicle", "full_bus", "--ctrl", "full_lqr", "--set", "controllers.full_lqr.bogus=1"], "bogus"),
    (["--vehicle", "full_bus", "--ctrl", "full_lqr", "--set", "controllers.full_lqr.roll_angle=imu"], "roll_angle"),
])
def test_bad_input_is_one_line(tmp_path, capsys, argv, words):
    assert run.main([*argv, "--road", "pothole" if "--vehicle" in argv else "step", "--out",
                     str(tmp_path / "x"), "--duration", "0.2"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err
    assert not (tmp_path / "x").exists()


def test_null_modal_references_make_the_cost_the_sum_of_the_per_corner_costs():
    # On the default bus: sum_c (Y1_c''/acc_ref)^2 = (Z''/a_z)^2 + (theta''/a_theta)^2 + (phi''/a_phi)^2,
    # Y1_c'' = Z'' - x_c theta'' + y_c phi'', for any accelerations (here three random ones).
    from controllers.full_lqr import modal_references

    bus, p = _bus(), FullLQRParams(acc_ref_m_s2=0.7)
    refs = modal_references(bus, p)
    assert np.allclose(refs, [0.7 / 2, 0.7 / 6, 0.7 / math.sqrt(4.41)])
    where = mb.corner_positions_m(bus)
    for acc in np.random.default_rng(0).normal(size=(3, 3)):
        corners = sum(((acc[0] - x * acc[1] + y * acc[2]) / 0.7) ** 2 for x, y in where.values())
        assert math.isclose(corners, sum((a / r) ** 2 for a, r in zip(acc, refs)), rel_tol=1e-12)


def test_full_lqr_roll_option_reduces_the_roll_of_the_pothole():
    config = _config("full_bus", "simulation.duration_s=2.0")
    plain = run_fast_bus_episode(config, "full_lqr", "pothole", seed=0).metrics
    config = _config("full_bus", "simulation.duration_s=2.0", "controllers.full_lqr.roll_ref_rad=0.0005",
                     "controllers.full_lqr.roll_angle=gyro")
    roll = run_fast_bus_episode(config, "full_lqr", "pothole", seed=0).metrics
    assert roll["peak_roll_rad"] < 0.5 * plain["peak_roll_rad"]


@pytest.mark.parametrize("roll_angle", ["estimated", "gyro"])
def test_full_lqr_state_estimate_is_exact_when_the_road_is_a_plane(roll_angle):
    # Any q seen from its suspension deflections, tyre deflections (and roll angle): the controller's
    # force is -K x for that very q (the road a plane: (d, t) = G q exactly).
    bus = _bus("full_bus", "bus.cg_x_m=-0.5", "bus.cg_y_m=0.2")
    controller = coupled.make_coupled("full_lqr", bus, 1e-3, {"roll_angle": roll_angle})
    *_, g = design(bus, controller.params)
    rng = np.random.default_rng(1)
    for _ in range(3):
        q, v = rng.normal(size=7) * 0.01, rng.normal(size=7) * 0.1
        d, t = (g @ q)[:4], (g @ q)[4:]
        positions = np.concatenate([d, t, [q[2]]] if roll_angle == "gyro" else [d, t])
        force = -(controller.position_gain @ positions + controller.velocity_gain @ v)
        assert np.allclose(force, -controller.gain @ np.concatenate([q, v]), rtol=1e-9, atol=1e-9)


def test_coupled_table_reads_the_runs_own_metrics(tmp_path, capsys):
    from sim.analysis import coupled_table

    for name in ("skyhook", "modal_skyhook"):
        assert run.main(["--vehicle", "full_bus", "--ctrl", name, "--road", "kerb", "--out",
                         str(tmp_path / "kerb" / name), "--duration", "0.5"]) == 0
    capsys.readouterr()
    assert coupled_table.main([str(tmp_path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = {line.split(" | ")[0][2:]: line for line in lines if line.startswith("| ") and "scheme" not in line}
    assert set(rows) == {"skyhook", "modal_skyhook"}
    assert " | decoupled | " in rows["skyhook"] and " | coupled | " in rows["modal_skyhook"]
    metrics = json.loads((tmp_path / "kerb" / "skyhook" / "metrics.json").read_text())["metrics"]
    assert f"| {metrics['rms_heave_acc_m_s2']:.4g} |" in rows["skyhook"]
    assert f"| {max(metrics[c + '_peak_force_n'] for c in mb.CORNERS['full_bus']):.4g} |" in rows["skyhook"]
    assert coupled_table.main([str(tmp_path / "missing")]) == 2
