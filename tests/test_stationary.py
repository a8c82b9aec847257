"""Exact stationary statistics on the ISO road the generator drives, every vehicle: the quarter bus's
metrics against 200-s and 600-s MuJoCo runs, the bus's seats and corners on the two-track road against long runs,
the whole-vehicle linear controllers (full_lqr, modal_skyhook) among them, and their runs' intervals."""

import time

import numpy as np
import pytest

from sim import lyapunov
from sim.analysis import seats, stationary
from sim.analysis.stationary import CORNER_METRICS, exact_corner_rms, exact_seat_rms
from sim.config import load_config
from sim.roads.iso8608 import class_gd_m3, iso_psd_m3, sinusoid_profile
from sim.batch.batched import BatchedEpisodes

CONFIG = load_config(None, ["actuator.force_limit_n=null", "run.road=iso", "simulation.duration_s=600"])
BASE = ["run.road=iso", "actuator.force_limit_n=null"]


def test_the_lines_are_those_the_generator_sums():
    road = stationary.IsoRoad("C", 20.0, 400.0)
    n, gd = road.lines()
    profile = sinusoid_profile(lambda x: iso_psd_m3(x, "C"), road.band_cycles_m, road.length_m,
                               np.random.RandomState(3))
    assert np.mean(profile.c0**2) == pytest.approx(np.sum(gd) / road.length_m, rel=1e-9)
    assert n[0] >= 0.011 and n[-1] <= 2.83 and np.allclose(np.diff(n), 1 / 400.0)



@pytest.mark.parametrize("controller", ["passive", "skyhook", "pd"])
def test_one_stations_response_through_the_reference_is_appendix_a_by_python_control(controller):
    """station_responses (the reference's equations, any vehicle) on one station: the body's
    acceleration, the travel and the tyre deflection per metre of road are those of Appendix A's
    closed loop built with python-control (sim.analysis.frequency.reference_response)."""
    from models.vehicle import from_plant
    from sim.analysis import frequency as fr
    from sim.suite.episode import build_controller

    f = np.array([0.3, 1.1, 4.0, 11.0, 35.0])
    law = build_controller(CONFIG, controller)
    from sim.analysis.frequency_reference import reference_response

    expected = reference_response(CONFIG.plant, law, f)
    h, _ = stationary.station_responses(from_plant(CONFIG.plant), f,
                                        None if controller == "passive" else fr.linear_form(law, sampled=False))
    heave, wheel = h[:, 0, 0], h[:, 1, 0]
    omega = 2 * np.pi * f
    for name, value in (("body_acc", -omega**2 * heave), ("suspension_travel", heave - wheel),
                        ("tyre_deflection", wheel - 1.0)):
        np.testing.assert_allclose(value, expected[name], rtol=1e-9, err_msg=name)

def test_the_road_length_follows_the_run():
    assert stationary.IsoRoad.from_config(CONFIG).length_m == pytest.approx(20.0 * 600 + 5.0)


def test_the_filtered_noise_of_sim_lyapunov_is_not_the_generated_road():
    """The first-order shaping filter's corners take 3.4 % off the passive body acceleration of the real road."""
    exact = stationary.exact_for_config(CONFIG, "passive")["generator"]["rms_body_acc_m_s2"]
    filtered = lyapunov.stationary_rms(CONFIG.plant, np.zeros(4), lyapunov.ShapingFilter(class_gd_m3("C"), 20.0))
    assert 0.02 < exact / filtered["body_acc_m_s2"] - 1 < 0.05


def test_identical_tracks_make_the_full_bus_the_half_bus():
    seat = ["bus.seats=[{name: a, x_m: 4.0, y_m: 0.0}, {name: b, x_m: -5.0, y_m: 0.0}]",
            "roads.iso.coherence_model=identical", "simulation.duration_s=60"]
    full = exact_seat_rms(load_config(None, [*BASE, *seat, "run.vehicle=full_bus"]))
    half = exact_seat_rms(load_config(None, [*BASE, *seat[::2], "run.vehicle=half_bus"]))  # one track: no coherence
    for name in ("a", "b"):
        for key, value in full[name].items():
            assert value == pytest.approx(half[name][key], rel=1e-9)
        assert full[name]["rms_m_s2"] == pytest.approx(full[name]["expected_rms_m_s2"], rel=1e-12)


def test_less_coherence_heaves_less_and_rolls_more():
    def mean_square(model, y):
        config = load_config(None, [*BASE, "run.vehicle=full_bus", "simulation.duration_s=60",
                                    f"bus.seats=[{{name: s, x_m: 0.0, y_m: {y}}}]", f"roads.iso.coherence_model={model}"])
        return exact_seat_rms(config)["s"]["expected_rms_m_s2"] ** 2

    centre = {m: mean_square(m, 0.0) for m in ("identical", "isotropic", "independent")}
    roll = {m: mean_square(m, 1.0) - centre[m] for m in centre}  # what 1 m off the centre line adds
    assert centre["identical"] > centre["isotropic"] > centre["independent"]
    assert abs(roll["identical"]) < 1e-12 * centre["identical"] and 0 < roll["isotropic"] < roll["independent"]


@pytest.mark.parametrize("vehicle", ["half_bus", "full_bus"])
def test_the_modal_skyhook_of_the_default_bus_is_the_decoupled_skyhook(vehicle):
    """T's rows are orthogonal on the default bus (centre of mass midway), so the modal skyhook with the null
    gains gives the decoupled skyhook's forces (controllers/coupled.py): the same exact values."""
    config = load_config(None, [*BASE, f"run.vehicle={vehicle}", "simulation.duration_s=60"])
    modal = exact_seat_rms(config, controller="modal_skyhook")
    for name, values in exact_seat_rms(config, controller="skyhook").items():
        for key, value in values.items():
            assert modal[name][key] == pytest.approx(value, rel=1e-12)
    modal = exact_corner_rms(config, controller="modal_skyhook")
    for corner, values in exact_corner_rms(config, controller="skyhook").items():
        for key, value in values.items():
            assert modal[corner][key] == pytest.approx(value, rel=1e-12)


@pytest.mark.parametrize("vehicle, name", [("half_bus", "full_lqr"), ("half_bus", "modal_skyhook"),
                                           ("full_bus", "full_lqr"), ("full_bus", "modal_skyhook"),
                                           ("full_bus", "roll_skyhook")])
def test_a_whole_vehicle_laws_responses_are_the_linearised_mujoco_loops(vehicle, name):
    """station_responses of a whole-vehicle law (the reference's equations) equals the continuous loop of
    the MuJoCo bus linearised (sim.analysis.frequency), station by station, in heave and in force."""
    from sim.analysis import frequency as fr

    config = load_config(None, [*BASE, f"run.vehicle={vehicle}"])
    plant = fr.linearise_config(config)
    law = stationary.linear_controller(config, name)
    f = np.array([0.4, 1.1, 3.0, 7.0, 15.0])
    h, g = stationary.station_responses(plant.vehicle, f, law)
    for i, station in enumerate(plant.vehicle.station_names):
        expected = fr.response(plant, law, f, road_input=i)
        np.testing.assert_allclose(-(2 * np.pi * f) ** 2 * h[:, 0, i], expected["Z_acc"], rtol=1e-8)
        np.testing.assert_allclose(np.einsum("fj,fj->f", g[:, i, :], h[:, :, i]), expected[f"force_{station}"],
                                   rtol=1e-8)


def test_the_linear_forms_loop_is_the_skyhook_damping():
    from models.vehicle import from_bus
    from sim.analysis.stationary import station_responses
    from sim.analysis.frequency import LinearController
    from sim.suite.vehicles import bus_parameters

    vehicle = from_bus(bus_parameters(load_config(None, ["run.vehicle=full_bus"])))
    f = np.array([0.5, 1.3, 7.0])
    _, g = station_responses(vehicle, f, LinearController.static({"body_velocity": -9000.0}))
    assert np.allclose(g[:, 0, 0], -9000.0 * 2j * np.pi * f)  # F_fl = -c Y1_fl', Y1_fl = Z - x theta + y phi


def _long_runs(config, name, seeds):
    """The episodes of ``config``'s vehicle on its ISO road, one per seed, in one batched model through the compiled
    loop (``sim.batch``): the lean episode loop's results to rounding (tests/test_batch*.py hold the two equal;
    measured on 60 s: the metrics to 1e-11 relative), two to four times cheaper over minutes of road."""
    vehicle = config.run.vehicle
    return BatchedEpisodes([config] * len(seeds), config, name, ["iso"] * len(seeds), list(seeds),
                           vehicle).run_batched()


def _check_run(vehicle, name, seconds, seeds=(None,), rel=0.02):
    """Episodes (one per seed, run together) against the exact values of their road: the quarter bus's metrics
    (1 kHz sampled loop, its generator; seed 0), the bus's every seat and corner (each seed's right-left phases;
    continuous controller). Returns each seed's (result, exact values)."""
    if vehicle == "quarter_bus":
        config = CONFIG.replace(simulation=type(CONFIG.simulation)(**{**CONFIG.simulation.__dict__,
                                                                       "duration_s": seconds}))
        exact = stationary.exact_for_config(config, name)
        started = time.perf_counter()
        result, = _long_runs(config, name, [0])
        print(f"{name}: {seconds:g}-s episode in {time.perf_counter() - started:.1f} s")
        assert result.ok
        for metric in stationary.METRIC_NAMES:
            if name == "passive" and metric == "rms_force_n":
                assert result.metrics[metric] == 0.0
                continue
            assert result.metrics[metric] == pytest.approx(exact["generator"][metric], rel=rel), metric
            assert exact["ideal"][metric] == pytest.approx(exact["generator"][metric], rel=0.002), metric
        return [(result, exact)]
    config = load_config(None, [*BASE, f"run.vehicle={vehicle}", f"simulation.duration_s={seconds}"])
    seeds = [config.run.seed if seed is None else seed for seed in seeds]
    start = time.perf_counter()
    results = _long_runs(config, name, seeds)
    print(f"{name}: {len(seeds)} {seconds:g}-s {vehicle} episodes in {time.perf_counter() - start:.1f} s")
    checked = []
    for seed, result in zip(seeds, results):
        exact, corners = exact_seat_rms(config, seed, name), exact_corner_rms(config, seed, name)
        assert result.ok
        for seat, (x, y) in seats.seat_positions_m(config).items():
            rms = float(np.sqrt(np.mean(seats.seat_acceleration(result.trace, x, y) ** 2)))
            assert rms == pytest.approx(exact[seat]["rms_m_s2"], rel=rel), (seed, seat)
            assert result.metrics[f"seat_{seat}_wk_rms_m_s2"] == pytest.approx(exact[seat]["wk_rms_m_s2"],
                                                                               rel=rel), (seed, seat)
        for corner, values in corners.items():
            for metric in CORNER_METRICS:
                if metric == "rms_force_n" and name == "passive":
                    assert values[metric] == 0.0 and result.metrics[f"{corner}_{metric}"] == 0.0
                    continue
                assert result.metrics[f"{corner}_{metric}"] == pytest.approx(values[metric], rel=rel), \
                    (seed, corner, metric)
        checked.append((result, (exact, corners)))
    return checked


@pytest.mark.slow
@pytest.mark.parametrize("vehicle, name, seconds, rel", [
    ("quarter_bus", "passive", 600.0, 0.01), ("quarter_bus", "skyhook", 200.0, 0.01),
    ("quarter_bus", "lqr", 200.0, 0.01),
    ("full_bus", "skyhook", 60.0, 0.02), ("full_bus", "lqr", 60.0, 0.02), ("full_bus", "pd", 60.0, 0.02),
    ("full_bus", "passive", 600.0, 0.02), ("half_bus", "full_lqr", 60.0, 0.02),
])
@pytest.mark.usefixtures("one_two_track_setup")  # seats and corners: one set-up
def test_a_long_run_is_within_its_exact_value(vehicle, name, seconds, rel):
    """One episode each, through the compiled batched loop (``_long_runs``): the quarter bus to 1 %, passive 600 s
    (measured: 0.40 % short at 600 s, 2.4 % at 200 s: its body mode fills for about 10 s), skyhook and LQR 200 s
    (measured, seed 0, worst metric: 0.063 % and 0.062 % at 200 s, 0.020 % and 0.016 % at 600 s); the bus
    60 s, passive 600 s (its body modes, damping ratio 0.02, take 9 to 13 s to build up from rest, so a short run
    falls short) to 2 % at every seat and corner. The bus's exact values leave the 1 kHz sampling out (continuous
    controllers). Measured at a load average of 13 on 2 cores, CPU per 60 s of road: the quarter bus's lqr 0.6 s
    (1.8 s through the lean episode loop), the full bus's passive 1.2 s (2.7 s)."""
    _check_run(vehicle, name, seconds, rel=rel)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["full_lqr", "modal_skyhook"])
@pytest.mark.usefixtures("one_two_track_setup")  # seats and corners: one set-up
def test_a_whole_vehicle_controllers_runs_hold_its_exact_values_in_their_interval(name):
    """Three 60-s full-bus episodes (seeds 0-2, in one batched model: full_lqr's 3.0 s of CPU at a load average
    of 13, 10.5 s through the lean episode loop one by one): each within 3 % of its
    seed's exact values (modal_skyhook, as the decoupled skyhook it equals here, leaves a corner's travel
    2.0 % short on one seed: its slowest closed-loop mode, 0.25 Hz, builds up over tens of seconds), and the worst seat's Wk RMS and the largest RMS travel averaged over the seeds
    inside the runs' mean +/- its 95 % interval (Student's t), as sim.benchmark's table prints them,
    widened by 1 % of the value: the runs' bias, which no number of seeds narrows (they start from rest,
    and they run the 1 kHz loop the continuous exact values leave out). Measured: full_lqr's worst seat
    0.1874 +/- 0.0004 against 0.1880, 0.3 % short."""
    from sim.benchmark.tables import interval

    checked = _check_run("full_bus", name, 60.0, seeds=(0, 1, 2), rel=0.03)
    runs, exact = [result.metrics for result, _ in checked], [values for _, values in checked]
    worst = max(exact[0][0], key=lambda s: exact[0][0][s]["wk_rms_m_s2"])
    figures = {
        "worst seat Wk RMS": ([m[f"seat_{worst}_wk_rms_m_s2"] for m in runs],
                              [s[worst]["wk_rms_m_s2"] for s, _ in exact]),
        "largest RMS travel": ([max(m[f"{c}_rms_suspension_travel_m"] for c in ("fl", "fr", "rl", "rr")) for m in runs],
                               [max(v["rms_suspension_travel_m"] for v in c.values()) for _, c in exact]),
    }
    for label, (simulated, expected) in figures.items():
        mean, half = float(np.mean(simulated)), interval(simulated)
        print(f"{name}, {label}: runs {mean:.5g} +/- {half:.2g}, exact {float(np.mean(expected)):.5g}")
        assert abs(float(np.mean(expected)) - mean) <= half + 0.01 * mean, (label, mean, half, expected)
