"""The one reference (sim.analysis.reference) against the equations it is written from.

(a) one station under a body in heave is the paper's Appendix A, term by term and trace for
    trace, against Appendix A written out here as the paper states it;
(b) every vehicle's reference equals its equations integrated period by period, nothing shared
    but the matrices; (c) modes, the rig, the stations' places and the recorded road.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from models import bus
from models import quarter_bus as qb
from models.vehicle import from_bus, from_plant
from sim.analysis import reference as ref
from sim.roads.base import StepRoad
from tests.reference_support import TABLE_1, moved, relative

ODD = qb.PlantParameters(m1=2317.3, m2=291.7, k1=81234.5, k2=478901.3, c1=371.9, c2=14321.7)  # no exact quotients
PERIOD_S = 0.001
EXPECTED_POLES = np.array([-23.976 - 35.187j, -23.976 + 35.187j, -0.1098 - 5.2504j, -0.1098 + 5.2504j])


def appendix_a(p: qb.PlantParameters) -> tuple[np.ndarray, np.ndarray]:
    """Appendix A as the paper writes it, x = (Y1, Y1', Y2, Y2'), u = (F, W, W'):
    m1 Y1'' = -c1 (Y1' - Y2') - k1 (Y1 - Y2) + F
    m2 Y2'' =  c1 (Y1' - Y2') + k1 (Y1 - Y2) + c2 (W' - Y2') + k2 (W - Y2) - F"""
    a = np.array([[0.0, 1.0, 0.0, 0.0],
                  [-p.k1 / p.m1, -p.c1 / p.m1, p.k1 / p.m1, p.c1 / p.m1],
                  [0.0, 0.0, 0.0, 1.0],
                  [p.k1 / p.m2, p.c1 / p.m2, -(p.k1 + p.k2) / p.m2, -(p.c1 + p.c2) / p.m2]])
    b = np.array([[0.0, 0.0, 0.0], [1.0 / p.m1, 0.0, 0.0], [0.0, 0.0, 0.0], [-1.0 / p.m2, p.k2 / p.m2, p.c2 / p.m2]])
    return a, b


# -- (a) one station is Appendix A -----------------------------------------------------------
@pytest.mark.parametrize("plant", [TABLE_1, ODD], ids=["table_1", "odd"])
def test_one_station_equations_are_appendix_a_term_by_term(plant):
    p = plant
    eq = ref.equations(from_plant(p))
    assert eq.coordinates == ("heave", "Y2")
    np.testing.assert_array_equal(eq.mass, [[p.m1, 0.0], [0.0, p.m2]])
    np.testing.assert_array_equal(eq.stiffness, [[p.k1, -p.k1], [-p.k1, p.k1 + p.k2]])
    np.testing.assert_array_equal(eq.damping, [[p.c1, -p.c1], [-p.c1, p.c1 + p.c2]])
    np.testing.assert_array_equal(eq.road_stiffness, [[0.0], [p.k2]])
    np.testing.assert_array_equal(eq.road_damping, [[0.0], [p.c2]])
    np.testing.assert_array_equal(eq.force_input, [[1.0], [-1.0]])
    a, b = ref.paired_state_matrices(from_plant(p))
    expected_a, expected_b = appendix_a(p)
    np.testing.assert_allclose(a, expected_a, rtol=1e-15, atol=0)  # (1/m) k against k/m: one rounding
    np.testing.assert_allclose(b, expected_b, rtol=1e-15, atol=0)
    assert not np.any((a == 0) != (expected_a == 0)) and not np.any((b == 0) != (expected_b == 0))


def test_one_station_poles_are_appendix_a():
    np.testing.assert_allclose(ref.poles(from_plant(TABLE_1)), EXPECTED_POLES, atol=6e-4)
    np.testing.assert_allclose(ref.poles(from_plant(ODD)), np.sort_complex(np.linalg.eigvals(appendix_a(ODD)[0])),
                               rtol=1e-12)
    assert [m.name for m in ref.modes(from_plant(TABLE_1))] == ["heave", "wheel hop"]


def _appendix_a_reference(p, road, period, steps, law, limit):
    """The quarter bus's reference as it stood (sim/analysis/appendix_a.py), on Appendix A written
    above: the road's response by one DOP853 run, the held forces' exact by expm, F in the loop."""
    a, b = appendix_a(p)
    derivative = lambda t, x, force: a @ x + b @ (force, road.height(t), road.rate(t))
    times = np.arange(steps + 1) * period
    free = solve_ivp(lambda t, x: derivative(t, x, 0.0), (0.0, times[-1]), np.zeros(4), method="DOP853",
                     rtol=ref.RTOL, atol=ref.ATOL, t_eval=times).y.T
    block = np.zeros((5, 5))
    block[:4, :4], block[:4, 4] = a, b[:, 0]
    exponential = expm(block * period)
    phi, gamma = exponential[:4, :4], exponential[:4, 4]
    held, acc, rows = np.zeros(4), np.zeros(2), np.zeros((steps, 6))
    for k in range(steps):
        x = free[k] + held
        observation = ref.station_observation(x[0], x[1], acc[0], x[2], x[3], acc[1])
        force = min(max(float(law(observation)), -limit), limit)
        rows[k] = (*x, force, derivative(times[k], x, force)[1])
        held = phi @ held + gamma * force
        acc = derivative(times[k + 1], free[k + 1] + held, force)[[1, 3]]
    return dict(zip(("Y1", "Y1_dot", "Y2", "Y2_dot", "F", "body_acc"), rows.T))


@pytest.mark.parametrize("plant", [TABLE_1, ODD], ids=["table_1", "odd"])
def test_one_station_trace_is_the_appendix_a_reference(plant):
    """The paper's PD on the road step, 1.5 s: the one reference against the quarter bus's reference on
    Appendix A as the paper writes it. Table 1's matrices are Appendix A's to the bit, and so is every
    column. Elsewhere A differs in the last bit ((1/m) k against k/m), the adaptive DOP853 takes other
    steps, and the two differ by the integration's own error: the states by under 1e-12 of their peak
    (3e-12 m/s, 3e-14 m), the force and Y1'' by the PD's gain on that (kd = 2.8e5 N s/m: 1e-6 N)."""
    from sim.config import load_config
    from sim.suite.episode import build_controller

    config = load_config("configs/paper.yaml")
    road, steps, limit = StepRoad(step_height_m=0.1, rise_time_s=0.02), 1500, 20000.0
    expected = _appendix_a_reference(plant, road, PERIOD_S, steps, build_controller(config, "pd"), limit)
    actual = ref.simulate(from_plant(plant), ref.profile_road(road), PERIOD_S, steps,
                          [build_controller(config, "pd")], force_limit_n=limit)
    assert np.max(np.abs(expected["F"])) > 1000.0  # the PD pushes: the forces' part is tested
    for name, column in expected.items():
        if plant is TABLE_1:
            np.testing.assert_array_equal(actual[name], column, err_msg=name)
        else:
            assert relative(actual[name], column) <= (1e-12 if name.startswith("Y") else 1e-10), name
    np.testing.assert_array_equal(actual["Z"], actual["Y1"])  # the body point of one station is the heave


# -- (b) every vehicle against its equations integrated period by period ---------------------
def _vehicle(name):
    return from_plant(TABLE_1) if name == "quarter_bus" else from_bus(moved(name))


@pytest.mark.parametrize("name", ["quarter_bus", "half_bus", "full_bus"])
def test_reference_equals_the_equations_integrated_period_by_period(name):
    """The reference sums the road's response (one integration) and the held forces' (expm): against
    x' = A x + B_W W + B_Wd W' + B_F F integrated period by period, on a pothole (the quarter bus: a
    cosine step) and forces that change every period."""
    vehicle, steps = _vehicle(name), 300
    stations = vehicle.station_names
    profile = ref.cosine_step(0.1, 0.02) if name == "quarter_bus" else ref.cosine_bump(-0.05, 1.0, 10.0, 0.5)
    road = ref.station_roads(stations, profile, ref.level, rear_delay_s=0.06)
    forces = 3000.0 * np.sin(np.arange(steps)[:, None] * 0.05 + np.arange(len(stations)))
    a, b_w, b_wd, b_f = ref.state_matrices(vehicle)
    x, states = np.zeros(len(a)), []
    for k in range(steps):
        states.append(x)
        f = lambda t, y: a @ y + b_w @ road(t)[0] + b_wd @ road(t)[1] + b_f @ forces[k]
        x = solve_ivp(f, (k * PERIOD_S, (k + 1) * PERIOD_S), x, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
    expected = np.array(states)
    actual = ref.simulate(vehicle, road, PERIOD_S, steps, forces_n=forces)
    n, nb = len(a) // 2, len(vehicle.body_dofs)
    for i, station in enumerate(stations):
        np.testing.assert_allclose(actual[vehicle.column("Y2", station)], expected[:, nb + i], rtol=0, atol=1e-12)
        np.testing.assert_allclose(actual[vehicle.column("Y2_dot", station)], expected[:, n + nb + i], rtol=0,
                                   atol=1e-11)
        np.testing.assert_array_equal(actual[vehicle.column("F", station)], forces[:, i])
    for j, dof in enumerate(vehicle.body_dofs):
        np.testing.assert_allclose(actual[ref.BODY_COLUMNS[dof]], expected[:, j], rtol=0, atol=1e-12)


def test_the_laws_see_their_stations_observation_and_the_limit():
    """Closed loop on the full bus: each station's law gets its own body point and wheel; F is clipped."""
    vehicle = from_bus(moved("full_bus"))
    road = ref.station_roads(vehicle.station_names, ref.cosine_bump(-0.05, 1.0, 10.0, 0.5), ref.level)
    seen = {s: [] for s in vehicle.station_names}

    def law(station):
        def force(observation):
            seen[station].append(float(observation["suspension_deflection"]))
            return -1e6 * observation["suspension_deflection"]
        return force

    out = ref.simulate(vehicle, road, PERIOD_S, 200, [law(s) for s in vehicle.station_names], force_limit_n=500.0)
    for s in vehicle.station_names:
        np.testing.assert_allclose(seen[s], out[f"Y1_{s}"] - out[f"Y2_{s}"], rtol=0, atol=1e-17)
        assert np.max(np.abs(out[f"F_{s}"])) <= 500.0
    assert np.max(np.abs(out["F_fl"])) == 500.0 and np.max(np.abs(seen["fr"])) > 0  # the left pothole moves the right


# -- (c) modes, the rig, the places, the recorded road --------------------------------------
def test_modes_are_named_heave_pitch_roll_and_four_wheel_hops():
    found = ref.modes(from_bus(bus.default_parameters("full_bus", TABLE_1)))
    names = [m.name for m in found]
    assert sorted(names[:3]) == ["heave", "pitch", "roll"]
    assert len(set(names[3:])) == 4 and all(n.startswith("wheel hop") for n in names[3:])
    assert all(0 < m.damping_ratio < 1 for m in found)


def test_modes_of_a_moved_bus_stay_one_per_coordinate():
    found = ref.modes(from_bus(moved("full_bus")))
    assert len(found) == 7 and len({m.name for m in found}) == 7


@pytest.mark.parametrize("vehicle", ["half_bus", "full_bus"])
def test_symmetric_bus_heave_and_in_phase_wheel_hop_are_the_quarter_bus(vehicle):
    """M = n m1 on n Table 1 stations: the heave and in-phase wheel-hop poles are Appendix A's."""
    found = {m.name: m.pole for m in ref.modes(from_bus(bus.default_parameters(vehicle, TABLE_1)))}
    quarter = np.linalg.eigvals(appendix_a(TABLE_1)[0])
    quarter = quarter[quarter.imag > 0]
    assert np.min(np.abs(quarter - found["heave"])) < 1e-9 * abs(found["heave"])
    assert np.min(np.abs(quarter - found["wheel hop, in phase"])) < 1e-9 * abs(found["wheel hop, in phase"])


def test_full_bus_on_the_rig_is_the_quarter_bus_per_corner():
    road = StepRoad(step_height_m=0.1, rise_time_s=0.02)
    steps = 1500
    quarter = ref.simulate(from_plant(TABLE_1), ref.profile_road(road), PERIOD_S, steps)
    four = ref.simulate(from_bus(bus.default_parameters("full_bus", TABLE_1)),
                        ref.station_roads(bus.CORNERS["full_bus"], road.at), PERIOD_S, steps)
    for c in bus.CORNERS["full_bus"]:
        assert relative(four[f"Y1_{c}"], quarter["Y1"]) < 1e-9
        assert relative(four[f"Y2_{c}"], quarter["Y2"]) < 1e-9


@pytest.mark.parametrize("vehicle", ["half_bus", "full_bus"])
def test_stations_stand_where_the_wheelbase_track_and_centre_of_mass_put_them(vehicle):
    """Written here from the geometry: a = L/2 - x_cg ahead, b = L/2 + x_cg behind, left t/2 - y_cg."""
    params = moved(vehicle)
    a, b = params.wheelbase_m / 2 - params.cg_x_m, params.wheelbase_m / 2 + params.cg_x_m
    left, right = params.track_m / 2 - params.cg_y_m, params.track_m / 2 + params.cg_y_m
    expected = ({"fl": (a, 0.0), "rl": (-b, 0.0)} if vehicle == "half_bus" else
                {"fl": (a, left), "fr": (a, -right), "rl": (-b, left), "rr": (-b, -right)})
    stations = from_bus(params).stations
    assert [s.name for s in stations] == list(expected)
    for s in stations:
        assert (s.x_m, s.y_m) == pytest.approx(expected[s.name], abs=1e-15), s.name


def test_recorded_road_is_exact_for_cubics_and_passes_through_the_samples():
    t = np.linspace(0.0, 1.0, 11)
    heights = np.column_stack([2 * t**3 - t, t**2])
    rates = np.column_stack([6 * t**2 - 1, 2 * t])
    road = ref.recorded_road(t, heights, rates)
    for time in (0.0, 0.123, 0.5, 0.977):
        height, rate = road(time)
        np.testing.assert_allclose(height, [2 * time**3 - time, time**2], rtol=0, atol=1e-14)
        np.testing.assert_allclose(rate, [6 * time**2 - 1, 2 * time], rtol=0, atol=1e-13)
