"""The bus's exact stationary statistics of the 1 kHz sampled loop (sim/analysis/stationary_sampled.py), each
against an independent route: the continuous reference equations (passive, and the limit T -> 0), the quarter
bus's sampled loop (one station), and MuJoCo (a long run, slow)."""

import math

import numpy as np
import pytest

from sim.analysis import stationary
from sim.analysis.stationary_sampled import POWER, exact_bus_sampled
from sim.config import load_config

BASE = ["actuator.force_limit_n=null", "simulation.duration_s=60"]
STIFF_SKYHOOK = "controllers.skyhook.c_sky=1000000"  # the nine-road grid's top: where the sampling moves Wk most


def _config(vehicle, *changes):
    return load_config(None, [*BASE, f"run.vehicle={vehicle}", *changes])


def _continuous(config, seed, name):
    """{metric: generator value} of sim.analysis.stationary's continuous loop (the reference's M, C, K per line)."""
    from sim.analysis.stationary_power import exact_corner_power

    out = {f"seat_{s}_{k}": v[k] for s, v in stationary.exact_seat_rms(config, seed, name).items()
           for k in ("rms_m_s2", "wk_rms_m_s2")}
    out.update({f"{c}_{m}": v[m] for c, v in stationary.exact_corner_rms(config, seed, name).items()
                for m in stationary.CORNER_METRICS})
    out.update({f"{c}_{POWER}": v[POWER] for c, v in exact_corner_power(config, seed, name).items()})
    return out


@pytest.mark.parametrize("vehicle", ["half_bus", "full_bus"])
@pytest.mark.usefixtures("one_two_track_setup")  # seats, corners and power: one set-up
def test_the_passive_bus_has_no_sampling_so_it_is_the_continuous_loop(vehicle):
    """No controller, nothing held: the sampled loop's values are the continuous reference's (another route: M, C, K
    solved per line, each corner's road summed with the wheelbase delay and the coherence) to 1e-10, seed 3's phases."""
    config = _config(vehicle)
    sampled, continuous = exact_bus_sampled(config, 3, "passive"), _continuous(config, 3, "passive")
    for key, value in continuous.items():
        assert sampled["generator"][key] == pytest.approx(value, rel=1e-10, abs=1e-14), key
    expected = stationary.exact_seat_rms(config, 3, "passive")
    for seat, values in expected.items():
        assert sampled["expected"][f"seat_{seat}_wk_rms_m_s2"] == pytest.approx(values["expected_wk_rms_m_s2"], rel=1e-10)


@pytest.mark.usefixtures("one_two_track_setup")  # seats, corners and power: one set-up
def test_a_stiff_skyhook_on_the_sampled_loop_tends_to_the_continuous_one_as_the_period_shrinks():
    """c_sky = 1e6 N s/m on the full bus: at 1 kHz the worst seat's Wk is 15 % below the continuous loop's; the gap
    falls about tenfold a decade of T (first order in T), to under 0.2 % at 100 kHz, in every output."""
    gaps = []
    for period in (1e-3, 1e-4, 1e-5):
        config = _config("full_bus", STIFF_SKYHOOK, f"simulation.control_period_s={period:.1e}",
                         f"simulation.timestep_s={period:.1e}")
        sampled, continuous = exact_bus_sampled(config, 0, "skyhook")["generator"], _continuous(config, 0, "skyhook")
        gaps.append(max(abs(sampled[k] / v - 1.0) for k, v in continuous.items() if v > 0))
    print("largest relative gap at 1 kHz, 10 kHz, 100 kHz:", gaps)
    assert gaps[0] > 0.10
    assert gaps[1] < gaps[0] / 5 and gaps[2] < gaps[1] / 5
    assert gaps[2] < 3e-3


@pytest.mark.parametrize("name", ["skyhook", "pid", "lqr", "preview_lqr"])
def test_one_station_is_the_quarter_buss_sampled_loop(name):
    """A one-station vehicle (the quarter bus as a Vehicle) through the two-track sums is the quarter bus's sampled
    ``exact_rms`` on the same plant and lines to 1e-12, and its power the verification's ``sampled_power`` (the
    MuJoCo-linearised plant) to 1e-6; the preview LQR (a 1-m scan) with its feed-forward of the road ahead."""
    from models.vehicle import from_plant
    from sim.analysis import frequency as fr
    from sim.analysis.metrics import static_tyre_load_n
    from sim.analysis.stationary_sampled import line_values
    from sim.analysis.preview import sampled_loop
    from sim.design.verify import sampled_power
    from sim.suite.episode import build_controller

    config = _config("quarter_bus", "preview.range_m=1.0")
    plant = fr.reference_plant(from_plant(config.plant), config.simulation.control_period_s)
    form, ahead = sampled_loop(config, build_controller(config, name))
    road = stationary.IsoRoad.from_config(config)
    n, gd = road.lines()
    f = n * road.speed_m_s
    zero = np.zeros_like(n)
    lines = stationary.RoadLines(2 * math.pi * f, gd / road.length_m, zero, zero, zero.astype(complex),
                                 fr.wk_gain(f, 1.0 / plant.control_period_s) ** 2, f)
    static = static_tyre_load_n(config.plant)
    values = line_values(plant, fr.decoupled_law([form], plant.vehicle), lines, road.speed_m_s,
                         {"body_acc": ("rms_body_acc_m_s2", "wk_rms_body_acc_m_s2")}, {"": static}, ahead)
    quarter = stationary.exact_rms(plant, form, road, static, ahead)["generator"]
    for key, value in quarter.items():
        assert values["generator"][key] == pytest.approx(value, rel=1e-12), key
        assert values["expected"][key] == values["generator"][key]  # one track: no phases
    assert values["generator"][POWER] == pytest.approx(sampled_power(config, name), rel=1e-6)


def test_a_controller_without_a_linear_form_or_a_stable_sampled_loop_is_refused():
    from sim.analysis.frequency import NotLinearError

    with pytest.raises(NotLinearError):
        exact_bus_sampled(_config("full_bus"), 0, "sa_skyhook")  # the clipped semi-active law
    with pytest.raises(ValueError, match="1 kHz sampled loop is unstable"):  # stable in continuous time at any kd
        exact_bus_sampled(_config("full_bus", "controllers.pd.kp=10000", "controllers.pd.kd=2000000"), 0, "pd")


@pytest.mark.slow
def test_long_mujoco_runs_hold_the_sampled_values_and_not_the_continuous_ones():
    """Four 60-s runs (seed 0, ~2-5 s of CPU each) of the stiffest skyhook-type grid bests, the full bus's
    per-corner skyhook (c_sky 1e6) and modal skyhook (c_heave 4e6, c_pitch 4e7, c_roll 4e6), and the half bus's
    modal skyhook (measured 0.006061 simulated, 0.006070 sampled, 0.009140 continuous): every seat's Wk RMS
    within 1 % of its sampled exact value on the run's own lines (the worst seat's within 0.5 %), every corner's
    travel, tyre load and force within 2 %, while the continuous loop's worst seat is > 10 % above the run. Measured
    (both alike): the seats -0.68 to +0.01 %, the worst -0.26 %; the rear corners' travel and force -1.3 to
    -1.8 %: the run's start (the rear wheels on level road for the first wheelbase / v = 0.3 s, the 5-m fade-in).
    And the config's preview LQR with a 1-m scan at every corner (its feed-forward in the sampled loop): the same
    tolerances (measured: seats -0.60 to -0.04 %, corners down to -1.3 %; without the scan alike)."""
    from sim.analysis.stationary_sampled import bus_plant
    from sim.suite.fast_episode import run_fast_bus_episode

    modal = ["controllers.modal_skyhook.c_heave=4000000", "controllers.modal_skyhook.c_pitch=40000000"]
    cases = [("full_bus", "skyhook", [STIFF_SKYHOOK]),
             ("full_bus", "modal_skyhook", [*modal, "controllers.modal_skyhook.c_roll=4000000"]),
             ("half_bus", "modal_skyhook", modal),  # 34 % below its continuous Wk on the 1 kHz loop
             ("full_bus", "preview_lqr", ["preview.range_m=1.0"])]  # every corner its own 1-m scan
    for vehicle, name, changes in cases:
        config = _config(vehicle, *changes)
        exact = exact_bus_sampled(config, 0, name)["generator"]
        metrics = run_fast_bus_episode(config, name, "iso", 0).metrics
        seats = [k for k in exact if k.endswith("_wk_rms_m_s2")]
        for key in seats:
            assert metrics[key] == pytest.approx(exact[key], rel=0.01), (name, key)
        worst_seat = max(seats, key=exact.get)
        assert metrics[worst_seat] == pytest.approx(exact[worst_seat], rel=0.005), (name, worst_seat)
        corners = [c.name for c in bus_plant(config)[0].vehicle.stations]
        for corner in corners:
            for metric in stationary.CORNER_METRICS:
                assert metrics[f"{corner}_{metric}"] == pytest.approx(exact[f"{corner}_{metric}"], rel=0.02)
        if name == "preview_lqr":  # no continuous form
            continue
        worst = max(metrics[k] for k in seats)
        continuous = max(v["wk_rms_m_s2"] for v in stationary.exact_seat_rms(config, 0, name).values())
        print(f"{vehicle} {name}: worst seat simulated {worst:.5g}, sampled exact {max(exact[k] for k in seats):.5g}, "
              f"continuous {continuous:.5g}")
        assert continuous > 1.10 * worst


@pytest.mark.parametrize("argv, words", [
    (["--ctrl", "sa_skyhook"], "--ctrl 'sa_skyhook'"), (["--ctrl", "pi"], "1 kHz loop is unstable"),
    (["--ctrl", "preview_lqr", "--set", "preview.range_m=2.0", "--set", "preview.noise_std_m=0.001"], "random scans"),
    (["--vehicle", "quarter_bus"], "--vehicle")])
def test_the_command_refuses_what_it_has_no_sampled_loop_of_in_one_line(argv, words, capsys):
    from sim.analysis.stationary_sampled import main

    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err
