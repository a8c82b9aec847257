"""sim.frequency on the half and full bus: each track's closed loop from the linearised MuJoCo model, held to
the reference's state matrices solved by hand, to the symmetries physics gives, and to a simulated sine."""

import contextlib
import csv
import io
import math

import numpy as np
import pytest

from sim import frequency as entry
from sim.analysis import frequency as fr
from sim.analysis import reference
from sim.analysis.frequency_plant import BODY_OUTPUTS
from sim.config import load_config
from sim.suite.episode import build_vehicle_controller

VEHICLES = ["half_bus", "full_bus"]
CONTROLLERS = ["passive", "skyhook", "pd", "full_lqr", "modal_skyhook"]
POINTS, FMIN, FMAX = 12, 0.3, 30.0


def _config(vehicle):
    return load_config(None, [f"run.vehicle={vehicle}", "actuator.force_limit_n=null"])


@pytest.fixture(scope="module", params=VEHICLES)
def entry_point_run(request, tmp_path_factory):
    """One run of the entry point per vehicle, shared by the tests that read what it writes."""
    out = tmp_path_factory.mktemp("frequency") / request.param
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = entry.main(["--vehicle", request.param, "--ctrl", ",".join(CONTROLLERS), "--points", str(POINTS),
                           "--fmin", str(FMIN), "--fmax", str(FMAX), "--out", str(out)])
    rows = list(csv.DictReader((out / "frequency_response.csv").open())) if code == 0 else []
    return request.param, code, out, printed.getvalue(), rows


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_the_linearised_bus_is_the_reference_plant(vehicle):
    plant = fr.linearise_config(_config(vehicle))
    ours = fr.reference_plant(plant.vehicle)
    np.testing.assert_allclose(plant.a, ours.a, rtol=0, atol=1e-9 * np.max(np.abs(ours.a)))
    for name in ("b_force", "b_road", "c_obs", "d_obs_force", "d_obs_road", "c_out", "d_out_force", "d_out_road"):
        theirs, mine = getattr(plant, name), getattr(ours, name)
        np.testing.assert_allclose(theirs, mine, rtol=0, atol=1e-9 * max(np.max(np.abs(mine)), 1.0), err_msg=name)
    assert plant.observations == ours.observations and plant.outputs == ours.outputs


def _reference_law(config, name, vehicle):
    """(K_x, K_w): F = K_x x + K_w W of the continuous law of ``name``, written from its equations on the
    reference's state x = (q, q'): skyhook F_s = -c_sky Y1_s'; PD F_s = -(Kp d_s + Kd d_s'); modal skyhook
    F = -pinv(T) diag(c) (Z', theta', phi'); full_lqr F = -K_q pinv(G) (d, Y2 - W) - K_v q' (its estimator's
    ODE is the tyre's own, so in steady state it is the true tyre deflection)."""
    eq = reference.equations(vehicle)
    n, nb, m = len(eq.coordinates), eq.body_coordinates, len(eq.stations)
    points = np.array([eq.body_point(i) for i in range(m)])   # Y1_s over q
    wheels = np.eye(n)[nb:]                                   # Y2_s over q
    kx, kw = np.zeros((m, 2 * n)), np.zeros((m, m))
    controller = build_vehicle_controller(config, name)
    if name == "skyhook":
        kx[:, n:] = -config.controllers["skyhook"]["c_sky"] * points
    elif name == "pd":
        gains = config.controllers["pd"]
        kx[:, :n], kx[:, n:] = -gains["kp"] * (points - wheels), -gains["kd"] * (points - wheels)
    elif name == "modal_skyhook":
        kx[:, n:n + nb] = -controller.distribution * controller.modal_damping
    elif name == "full_lqr":
        g = np.linalg.pinv(np.vstack([points - wheels, wheels]))  # q from (d, t) (t = Y2 with the road level)
        kq = controller.gain[:, :n]
        kx[:, :n] = -kq @ g @ np.vstack([points - wheels, wheels])
        kw = kq @ g @ np.vstack([np.zeros((m, m)), np.eye(m)])  # t = Y2 - W
        kx[:, n:] = -controller.gain[:, n:]
    return kx, kw


def _reference_outputs(vehicle, kx, kw, frequency, weights):
    """Z'', theta'', phi'', each station's travel and tyre force per metre of a track: C (jw I - A)^-1 B."""
    a, b_w, b_wd, b_f = reference.state_matrices(vehicle)
    eq = reference.equations(vehicle)
    n, nb, m = len(eq.coordinates), eq.body_coordinates, len(eq.stations)
    closed = a + b_f @ kx
    out = {}
    for k, f in enumerate(frequency):
        jw = 2j * math.pi * f
        w = weights[k]
        u = (b_w + b_f @ kw) @ w + b_wd @ (jw * w)
        x = np.linalg.solve(jw * np.eye(2 * n) - closed, u)
        acc = closed[n:] @ x + u[n:]
        row = {BODY_OUTPUTS[d]: acc[j] for j, d in enumerate(vehicle.body_dofs)}
        for i, s in enumerate(vehicle.stations):
            y2, y2_dot = x[nb + i], x[n + nb + i]
            row[f"suspension_travel_{s.name}"] = eq.body_point(i) @ x[:n] - y2
            row[f"dynamic_tyre_force_{s.name}"] = s.k2 * (w[i] - y2) + s.c2 * (jw * w[i] - y2_dot)
        for key, value in row.items():
            out.setdefault(key, []).append(value)
    return {key: np.array(values) for key, values in out.items()}


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_every_continuous_csv_column_is_the_reference_solved_by_hand(entry_point_run):
    vehicle_name, code, _, _, rows = entry_point_run
    assert code == 0
    config = _config(vehicle_name)
    vehicle = fr.linearise_config(config).vehicle
    grid = np.logspace(math.log10(FMIN), math.log10(FMAX), POINTS)
    speed = config.roads.iso.speed_m_s
    checked, total = 0, 0
    for name in CONTROLLERS:
        kx, kw = _reference_law(config, name, vehicle)
        mine = [row for row in rows if row["controller"] == name and row["loop"] == "continuous"]
        assert [float(r["frequency_hz"]) for r in mine] == pytest.approx(grid, rel=1e-5)
        for track, stations in fr.tracks(vehicle).items():
            expected = _reference_outputs(vehicle, kx, kw, grid, fr.track_weights(vehicle, stations, grid, speed))
            for output, values in expected.items():
                total += len(values)
                magnitude, phase = entry_files_columns(output, track)
                largest = np.max(np.abs(values))
                for row, value in zip(mine, values):
                    if abs(value) < 1e-3 * largest:  # a track's wheels cancel near here: its phase is rounding
                        continue
                    assert float(row[magnitude]) == pytest.approx(abs(value), rel=1e-5), (name, track, output)
                    error = float(row[phase]) - math.degrees(np.angle(value))
                    assert abs((error + 180) % 360 - 180) < 1e-2, (name, track, output)
                    checked += 1
    assert checked > 0.8 * total


def entry_files_columns(output, track):
    from sim.analysis.frequency_files import column_names

    return column_names(output, track)


@pytest.mark.slow  # over ~1.5 s of CPU with its module fixture's run (it alone in the fast tier paid for it)
def test_the_sampled_loop_is_the_continuous_one_at_low_frequency_and_exact_for_passive(entry_point_run):
    vehicle_name, code, _, printed, rows = entry_point_run
    assert code == 0
    column = entry_files_columns("Z_acc", "left")[0]
    for name in CONTROLLERS:
        loops = {loop: np.array([float(r[column]) for r in rows if r["controller"] == name and r["loop"] == loop])
                 for loop in ("sampled", "continuous")}
        gap = np.abs(loops["sampled"] - loops["continuous"]) / np.max(loops["continuous"])
        low = np.logspace(math.log10(FMIN), math.log10(FMAX), POINTS) < 2.0
        assert np.max(gap) < (1e-6 if name == "passive" else 0.2), name
        assert np.max(gap[low]) < (1e-6 if name == "passive" else 0.03), name
    for name in CONTROLLERS:
        assert f"| {name} |" in printed and "UNSTABLE" not in printed


@pytest.mark.slow  # over ~1.5 s of CPU with its module fixture's run (it alone in the fast tier paid for it)
def test_seat_columns_are_the_body_motion_through_wk(entry_point_run):
    vehicle_name, code, _, _, rows = entry_point_run
    from sim.analysis.seats import seat_positions_m

    seats = seat_positions_m(_config(vehicle_name))
    assert seats
    for row in rows[:POINTS]:
        def value(output):
            magnitude, phase = entry_files_columns(output, "left")
            return float(row[magnitude]) * np.exp(1j * np.radians(float(row[phase])))
        for seat, (x, y) in seats.items():
            roll = value("roll_acc") if vehicle_name == "full_bus" else 0.0
            expected = abs(value("Z_acc") - x * value("pitch_acc") + y * roll) * float(row["wk_gain"])
            assert float(row[entry_files_columns(f"seat_{seat}_wk_acc", "left")[0]]) == pytest.approx(expected,
                                                                                                       rel=1e-5)


@pytest.mark.parametrize("name", ["passive", "skyhook", "full_lqr", "modal_skyhook"])
def test_the_symmetric_full_bus_does_not_roll_on_in_phase_tracks(name):
    """Left and right track in phase: no roll; each track heaves the body half as much as both."""
    config = _config("full_bus")
    plant = fr.linearise_config(config)
    law = fr.vehicle_law(build_vehicle_controller(config, name), plant.vehicle, sampled=True)
    f = np.array([0.5, 0.77, 1.3, 6.8, 14.0])
    tracks = fr.tracks(plant.vehicle)
    left, right = (fr.track_response(plant, law, f, tracks[t], 20.0) for t in ("left", "right"))
    both = fr.response(plant, law, f, weights=fr.track_weights(plant.vehicle, range(4), f, 20.0))
    assert np.max(np.abs(both["roll_acc"])) < 1e-9 * np.max(np.abs(left["roll_acc"]))
    np.testing.assert_allclose(left["Z_acc"], 0.5 * both["Z_acc"], rtol=1e-7)
    np.testing.assert_allclose(left["roll_acc"], -right["roll_acc"], rtol=1e-7)


_LINEAR = ["passive", "p", "pi", "pd", "pid", "skyhook", "groundhook", "hybrid", "lqr", "full_lqr", "modal_skyhook"]


@pytest.mark.parametrize("vehicle, name", [(v, n) for v in VEHICLES for n in _LINEAR] + [("full_bus", "roll_skyhook")])
def test_every_linear_controllers_loop_on_mujoco_is_its_loop_on_the_reference_plant(vehicle, name):
    """The same law closed on the linearised MuJoCo bus and on the reference's state matrices, every
    corner's road and output, continuous loop; the sampled loop stable exactly where the reference's
    continuous poles are all damped (the decoupled PI is not: its integral on each corner's deflection
    undamps the bus's pitch mode, +0.073 rad/s on the half bus, while it is stable on the quarter bus; an 80-s
    half-bus bump run with pi grows its pitch 2.1 to 2.3 times every 10 s, e^(0.073 x 10) = 2.08)."""
    from sim.analysis.frequency_reference import vehicle_reference_difference

    config = _config(vehicle)
    plant = fr.linearise_config(config)
    controller = build_vehicle_controller(config, name)
    law = fr.vehicle_law(controller, plant.vehicle, sampled=False)
    assert vehicle_reference_difference(plant, law, np.logspace(-1, 1.5, 15)) < 1e-5
    damped = bool(np.max(fr.closed_loop_poles(fr.reference_plant(plant.vehicle), law).real) < 0)
    assert fr.sampled_loop_stable(plant, fr.vehicle_law(controller, plant.vehicle, sampled=True)) == damped
    assert damped == (name != "pi"), name


@pytest.mark.parametrize("vehicle, name", [("full_bus", "pid"), ("full_bus", "full_lqr"), ("half_bus", "lqr")])
def test_the_sampled_loop_is_the_simulators_sine_response_on_the_bus(vehicle, name):
    """A 6.8 Hz sine under the left track only (rear wheels wheelbase / speed later), 6 s: the body's heave,
    pitch and roll accelerations fitted over the last 2 s are the sampled loop's to 1e-3."""
    from models.bus import CORNERS
    from sim.roads.profiles import SineRoad
    from sim.roads.tracks import LevelRoad, track_road
    from sim.suite.fast_episode import run_fast_bus_episode
    from sim.suite.vehicles import bus_parameters

    config = load_config(None, [f"run.vehicle={vehicle}", "actuator.force_limit_n=null", "simulation.duration_s=6"])
    params, f, speed = bus_parameters(config), 6.8, 20.0
    road = track_road(CORNERS[vehicle], {"left": SineRoad(0.001, f), "right": LevelRoad()},
                      params.wheelbase_m, speed)
    trace = run_fast_bus_episode(config, name, "step", 0, road_profile=road).trace
    plant = fr.linearise_config(config)
    law = fr.vehicle_law(build_vehicle_controller(config, name), plant.vehicle, sampled=True)
    predicted = fr.track_response(plant, law, [f], fr.tracks(plant.vehicle)["left"], speed)
    window = trace.t >= 4.0
    for column, output in (("Z_acc", "Z_acc"), ("pitch_acc", "pitch_acc"), ("roll_acc", "roll_acc"))[
            :len(plant.vehicle.body_dofs)]:
        simulated = fr.sine_fit(trace.t[window], trace[column][window], f) / (-1j * 0.001)
        assert abs(simulated / predicted[output][0] - 1) < 1e-3, column


@pytest.mark.parametrize("argv, message", [
    (["--vehicle", "full_bus", "--ctrl", "nn_coupled"], "no linear state-space form"),
    (["--vehicle", "half_bus", "--check-sine"], "--check-sine: the quarter bus's only"),
    (["--vehicle", "full_bus", "--speed", "0"], "--speed 0.0: must be a finite number > 0"),
])
def test_bad_input_is_one_line(tmp_path, capsys, argv, message):
    assert entry.main([*argv, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err
    assert not (tmp_path / "x").exists()
