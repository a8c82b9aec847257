"""python -m sim.benchmark --vehicle half_bus|full_bus: the bus's tables hold the runs' own metrics.json figures."""

import json
import re

import numpy as np
import pytest

from sim import benchmark
from sim.benchmark import tables as bench_tables
from sim.benchmark import three_models
from sim import run as sim_run
from sim.config import load_config

DURATION = "0.3"
ISO_C = ["--set", "roads.iso.road_class=C", "--set", "roads.iso.speed_m_s=20"]


def _tables(text: str) -> list[list[list[str]]]:
    """Every markdown table of ``text``: its rows below the header, each a list of cells."""
    tables, previous = [], ""
    for line in text.splitlines():
        if line.startswith("|---"):
            tables.append([])
        elif line.startswith("| ") and previous.startswith("|"):
            tables[-1].append([cell.strip() for cell in line.strip("|").split("|")])
        previous = line
    return tables


def _sim_run_metrics(tmp_path, name: str, argv: list[str]) -> dict:
    """metrics.json of the ``python -m sim.run`` command the benchmark prints, for controller ``name``."""
    out = tmp_path / f"run-{name}-{len(list(tmp_path.iterdir()))}"
    assert sim_run.main([*argv, "--ctrl", name, "--duration", DURATION, "--out", str(out)]) == 0
    return json.loads((out / "metrics.json").read_text())["metrics"]


@pytest.fixture(scope="module")
def full_bus(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "full"
    code = benchmark.main(["--vehicle", "full_bus", "--ctrl", "passive", "skyhook", "full_lqr", "--duration", DURATION,
                           "--seeds", "1", "--out", str(out)])
    assert code == 0
    return (out / "benchmark.md").read_text()


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_one_row_per_controller_and_scenario_and_the_iso_tables(full_bus):
    main, seats, exact, models = _tables(full_bus)
    assert len(main) == 3 * len(benchmark.BUS_SCENARIOS)
    assert all(len(row) == 2 + len(bench_tables.BUS_COLUMNS) for row in main)
    iso = [s for s in benchmark.BUS_SCENARIOS if s.road == "iso"]
    assert len(seats) == 3 * len(iso) and all(len(row) == 2 + 7 + 4 for row in seats)
    names = ["passive", "skyhook", "full_lqr"] * len(iso)  # the controllers with exact values, the coupled one too
    assert [row[1] for row in exact] == names and all(re.fullmatch(r"[\d.]+", row[2]) for row in exact)
    assert [row[1] for row in models] == names and all(len(r) == 11 for r in models)
    assert all(r[2] == r[5] == r[8] == r[9] == "-" and r[3] != "-" for r in models if r[1] == "full_lqr")  # no quarter bus
    assert "python -m sim.run --vehicle full_bus --ctrl all --road pothole --duration 0.3" in full_bus


@pytest.mark.slow  # over ~1.5 s of CPU with its module fixture's run (it alone in the fast tier paid for it)
def test_the_main_row_is_the_sim_run_commands_metrics_json(full_bus, tmp_path):
    main = _tables(full_bus)[0]
    for name in ("skyhook", "full_lqr"):
        m = _sim_run_metrics(tmp_path, name, ["--vehicle", "full_bus", "--road", "iso", *ISO_C])
        row = next(r for r in main if r[0] == "ISO C, 20 m/s" and r[1] == name)
        wk = {k[len("seat_"):-len("_wk_rms_m_s2")]: v for k, v in m.items() if k.endswith("_wk_rms_m_s2")}
        worst = max(wk, key=wk.get)
        assert [s for s, v in wk.items() if v >= wk[worst] * (1 - 1e-9)] == [worst]  # no tie on the two-track road
        corners = ("fl", "fr", "rl", "rr")
        expected = [worst, f"{wk[worst]:.3f}",
                    f"{max(v for k, v in m.items() if k.endswith('_vdv_m_s1_75')):.3f}",
                    f"{max(v for k, v in m.items() if k.endswith('_msdv_m_s1_5')):.4f}"]
        assert row[2:6] == expected
        body = [f"{1000 * m[f'{kind}_pitch_rad']:.2f}" for kind in ("rms", "peak")]
        body += [f"{m[f'{kind}_pitch_acc_rad_s2']:.3f}" for kind in ("rms", "peak")]
        body += [f"{1000 * m[f'{kind}_roll_rad']:.2f}" for kind in ("rms", "peak")]
        body += [f"{m[f'{kind}_roll_acc_rad_s2']:.3f}" for kind in ("rms", "peak")]
        assert row[6:14] == body
        assert row[14:] == [f"{1000 * max(m[f'{c}_peak_deflection_m'] for c in corners):.1f}",
                            f"{max(m[f'{c}_rms_tyre_load_ratio'] for c in corners):.3f}",
                            f"{max(m[f'{c}_rms_force_n'] for c in corners):,.0f}",
                            f"{max(m[f'{c}_peak_force_n'] for c in corners):,.0f}"]


@pytest.mark.slow  # over ~1.5 s of CPU with its module fixture's run (it alone in the fast tier paid for it)
def test_the_seat_table_is_every_seats_figure_beside_the_quarter_bus_on_the_same_road(full_bus, tmp_path):
    seats = _tables(full_bus)[1]
    bus = _sim_run_metrics(tmp_path, "skyhook", ["--vehicle", "full_bus", "--road", "iso", *ISO_C])
    quarter = _sim_run_metrics(tmp_path, "skyhook", ["--road", "iso", *ISO_C])["wk_rms_body_acc_m_s2"]
    row = next(r for r in seats if r[0] == "ISO C, 20 m/s" and r[1] == "skyhook")
    names = ["driver", "front_left", "front_right", "middle_left", "middle_right", "rear_left", "rear_right"]
    wk = [bus[f"seat_{s}_wk_rms_m_s2"] for s in names]
    assert row[2:9] == [f"{v:.3f}" for v in wk]
    everyone = np.sqrt(np.mean(np.square(wk)))
    assert row[9:] == [f"{quarter:.3f}", *(f"{100 * (quarter / v - 1):+.0f} %" for v in (max(wk), min(wk), everyone))]
    assert next(r for r in seats if r[1] == "full_lqr")[9] == "-"  # a whole-vehicle controller has no quarter bus


def test_the_exact_columns_are_the_sampled_loops_beside_the_seeds_mean(tmp_path):
    from scipy import stats

    from sim.analysis.stationary_sampled import exact_bus_sampled
    from sim.config import load_config

    out = tmp_path / "bench"
    assert benchmark.main(["--vehicle", "full_bus", "--ctrl", "skyhook", "--duration", DURATION, "--seeds", "2",
                           "--out", str(out)]) == 0
    exact_rows = _tables((out / "benchmark.md").read_text())[2]
    row = next(r for r in exact_rows if r[0] == "ISO C, 20 m/s")
    config = load_config(None, ["run.vehicle=full_bus", "roads.iso.road_class=C", "roads.iso.speed_m_s=20",
                                f"simulation.duration_s={DURATION}", "actuator.force_limit_n=null"])
    runs = [_sim_run_metrics(tmp_path, "skyhook", ["--vehicle", "full_bus", "--road", "iso", *ISO_C, "--seed", str(s)])
            for s in (0, 1)]
    travel = [max(m[f"{c}_rms_suspension_travel_m"] for c in ("fl", "fr", "rl", "rr")) * 1000 for m in runs]
    half = stats.t.ppf(0.975, 1) * np.std(travel, ddof=1) / np.sqrt(2)
    sampled = [exact_bus_sampled(config, s, "skyhook")["generator"] for s in (0, 1)]
    exact = np.mean([max(g[f"{c}_rms_suspension_travel_m"] for c in ("fl", "fr", "rl", "rr")) for g in sampled]) * 1000
    assert row[4:6] == [f"{exact:.2f}", f"{np.mean(travel):.2f} ± {half:.2f}"]
    seat = max(runs[0], key=lambda k: np.mean([m[k] for m in runs]) if k.endswith("_wk_rms_m_s2") else -1)
    assert row[2] == f"{np.mean([g[seat] for g in sampled]):.3f}"


def test_the_exact_figures_are_exact_bus_sampleds_to_1e_12():
    """The benchmark's exact values of a stiff law (skyhook at c_sky = 1e6 N s/m: the continuous loop's worst seat ~15 %
    off) are the sampled loop's, not ``sim.analysis.stationary``'s; unlimited force, as the exact column's note says."""
    from sim.analysis.stationary import exact_seat_rms
    from sim.analysis.stationary_sampled import exact_bus_sampled

    base = ["run.vehicle=full_bus", "simulation.duration_s=60", "roads.iso.road_class=D", "roads.iso.speed_m_s=10",
            "controllers.skyhook.c_sky=1000000"]
    seeds, corners = (0, 1), ("fl", "fr", "rl", "rr")
    figures, mark = bench_tables.exact_figures(load_config(None, base), "skyhook", seeds, "driver", corners)
    sampled = [exact_bus_sampled(load_config(None, [*base, "actuator.force_limit_n=null"]), s, "skyhook")["generator"]
               for s in seeds]
    expected = [np.mean([g["seat_driver_wk_rms_m_s2"] for g in sampled]),
                *(np.mean([max(g[f"{c}_{m}"] for c in corners) for g in sampled])
                  for m in ("rms_suspension_travel_m", "rms_tyre_load_ratio", "rms_force_n"))]
    assert mark == "" and np.allclose(figures, expected, rtol=1e-12, atol=0.0)
    continuous = np.mean([exact_seat_rms(load_config(None, base), s, "skyhook")["driver"]["wk_rms_m_s2"] for s in seeds])
    assert abs(figures[0] / continuous - 1) > 0.1  # the switch matters: the continuous loop's is another figure


def test_an_unstable_sampled_loop_or_no_sampled_form_says_so(monkeypatch):
    from sim.analysis import frequency, stationary_sampled
    from sim.analysis.stationary import exact_seat_rms

    config = load_config(None, ["run.vehicle=full_bus", "simulation.duration_s=5"])
    assert bench_tables.exact_figures(config, "pi", (0,), "driver", ("fl",)) == (None, "1 kHz unstable")
    assert three_models.expected_seats(config, "pi") == (None, "1 kHz unstable")  # the three models' table too
    quarter = load_config(None, ["simulation.duration_s=5"])
    assert three_models.models_row("r", "pi", quarter, None, config)[3:] == ["-"] * 3 + ["1 kHz unstable"] + [""] * 4

    def no_form(*args):
        raise frequency.NotLinearError("no sampled form")

    monkeypatch.setattr(stationary_sampled, "exact_bus_sampled", no_form)
    figures, mark = bench_tables.exact_figures(config, "skyhook", (0,), "driver", ("fl",))
    assert mark == bench_tables.CONTINUOUS == " (continuous)"
    unlimited = load_config(None, ["run.vehicle=full_bus", "simulation.duration_s=5", "actuator.force_limit_n=null"])
    assert figures[0] == exact_seat_rms(unlimited, 0, "skyhook")["driver"]["wk_rms_m_s2"]
    seats, mark = three_models.expected_seats(config, "skyhook")
    assert mark == bench_tables.CONTINUOUS and seats == {
        s: v["expected_wk_rms_m_s2"] for s, v in exact_seat_rms(unlimited, None, "skyhook").items()}
    assert three_models.models_row("r", "skyhook", quarter, None, config)[6].endswith(" (continuous)")


@pytest.mark.slow  # over ~1.5 s of CPU with its module fixture's run (it alone in the fast tier paid for it)
def test_the_three_models_table_is_the_sampled_loops_expected_values(full_bus):
    from sim.analysis import stationary
    from sim.analysis.stationary_sampled import exact_bus_sampled
    from sim.config import load_config

    row = next(r for r in _tables(full_bus)[3] if r[0] == "ISO D, 10 m/s" and r[1] == "skyhook")
    base = ["roads.iso.road_class=D", "roads.iso.speed_m_s=10", f"simulation.duration_s={DURATION}",
            "actuator.force_limit_n=null"]
    quarter = stationary.exact_for_config(load_config(None, base), "skyhook")["generator"]["wk_rms_body_acc_m_s2"]
    assert row[2] == f"{quarter:.3f}"
    for column, vehicle in ((3, "half_bus"), (6, "full_bus")):
        expected = exact_bus_sampled(load_config(None, [*base, f"run.vehicle={vehicle}"]), None, "skyhook")["expected"]
        wk = {k[len("seat_"):-len("_wk_rms_m_s2")]: v for k, v in expected.items() if k.endswith("_wk_rms_m_s2")}
        worst = bench_tables.worst_seats({f"seat_{k}_wk_rms_m_s2": v for k, v in wk.items()}, list(wk))
        assert row[column] == f"{' = '.join(worst)} {wk[worst[0]]:.3f}"
        assert row[column + 1] == f"{np.sqrt(np.mean(np.square(list(wk.values())))):.3f}"
        assert row[column + 2] == f"{100 * (quarter / wk[worst[0]] - 1):+.0f} %"


def test_the_three_models_bus_cells_are_exact_bus_sampleds_expected_to_1e_12():
    """A stiff skyhook (c_sky = 1e6 N s/m), whose continuous loop is >10 % off: the three models' bus cells are the
    1 kHz loop's seed-free expected values, as the exact column's are that loop's; full_lqr has its own now."""
    from sim.analysis.stationary import exact_seat_rms
    from sim.analysis.stationary_sampled import exact_bus_sampled

    base = ["simulation.duration_s=60", "roads.iso.road_class=D", "roads.iso.speed_m_s=10",
            "controllers.skyhook.c_sky=1000000"]
    for vehicle, name in (("half_bus", "skyhook"), ("full_bus", "full_lqr")):
        config = load_config(None, [*base, f"run.vehicle={vehicle}"])
        seats, mark = three_models.expected_seats(config, name)
        unlimited = load_config(None, [*base, f"run.vehicle={vehicle}", "actuator.force_limit_n=null"])
        expected = exact_bus_sampled(unlimited, None, name)["expected"]
        assert mark == "" and seats.keys() == {s.name for s in config.bus.seats}
        assert all(abs(v - expected[f"seat_{s}_wk_rms_m_s2"]) <= 1e-12 * v for s, v in seats.items())
    continuous = exact_seat_rms(load_config(None, [*base, "run.vehicle=half_bus"]), None, "skyhook")
    seats = three_models.expected_seats(load_config(None, [*base, "run.vehicle=half_bus"]), "skyhook")[0]
    assert abs(seats["driver"] / continuous["driver"]["expected_wk_rms_m_s2"] - 1) > 0.1


def test_seats_alike_on_a_symmetric_road_are_named_together():
    metrics = {"seat_a_wk_rms_m_s2": 0.5, "seat_b_wk_rms_m_s2": 0.7 * (1 + 1e-14), "seat_c_wk_rms_m_s2": 0.7}
    assert bench_tables.BUS_COLUMNS[0].cell(metrics, (), ("a", "b", "c")) == "b = c"
    assert bench_tables.worst_seat(metrics, ("a", "b", "c")) == "b" and bench_tables.worst_seat({}, ()) is None
    still = dict.fromkeys(metrics, 0.0)
    assert bench_tables.BUS_COLUMNS[0].cell(still, (), ("a", "b", "c")) == "all alike"


def test_the_half_bus_has_no_roll_columns(tmp_path):
    out = tmp_path / "bench"
    assert benchmark.main(["--vehicle", "half_bus", "--ctrl", "passive", "--duration", "0.3", "--seeds", "1",
                           "--out", str(out)]) == 0
    text = (out / "benchmark.md").read_text()
    main = _tables(text)[0]
    assert len(main) == len(benchmark.BUS_SCENARIOS)
    assert all(len(row) == 2 + len(bench_tables.BUS_COLUMNS) - 4 for row in main) and " roll " not in text.split("\n\n")[1]


@pytest.mark.parametrize("vehicle", ["quarter_bus", "half_bus", "full_bus"])
def test_the_benchmark_runs_every_controller_sim_run_ctrl_all_runs(vehicle):
    import controllers
    from controllers.coupled import COUPLED
    from controllers.decoupled import runs_per_corner
    from sim.suite.episode import controller_names

    config = load_config(None, [f"run.vehicle={vehicle}", "run.controller=all"])
    assert benchmark.controllers_of(vehicle) == tuple(controller_names(config))
    decoupled = [n for n in controllers.names() if vehicle == "quarter_bus" or runs_per_corner(controllers.controller_class(n))]
    assert benchmark.controllers_of(vehicle) == (*decoupled, *COUPLED)  # every registered one, then the coupled


def _config(tmp_path, text: str) -> str:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("argv, message", [
    (["--vehicle", "lorry"], r"--vehicle 'lorry': choose one of quarter_bus, half_bus, full_bus"),
    (["--ctrl", "nonesuch"], r"unknown controller 'nonesuch'"),
    (["--seeds", "0"], r"--seeds 0: must be 1 to 1000"),
    (["--config", "roads:\n  iso:\n    coherence_model: ammon\n"],
     r"roads.iso.coherence_model: 'ammon' must be one of isotropic, independent, identical"),
    (["--config", "roads:\n  iso:\n    coherence_separation_m: -1\n"], r"roads.iso.coherence_separation_m: -1.0 must be > 0"),
    (["--config", "bus:\n  seats: [{name: a, x_m: 7.0, y_m: 0.0}]\n"], r"bus.seats\[0\].x_m: 7.0 puts seat a outside"),
    (["--config", "roads:\n  iso:\n    length_m: 100\nbus:\n  wheelbase_m: 120\n", "--duration", "1"],
     r"bus.wheelbase_m: 120.0 m makes the rear wheels' delay \(6 s\) longer than the generated profile"),
], ids=["vehicle", "controller", "seeds", "coherence", "separation", "seat", "delay"])
def test_bus_user_errors_are_one_line_and_exit_2_before_any_work(tmp_path, capsys, argv, message):
    argv = [_config(tmp_path, a) if argv[i - 1:i] == ["--config"] else a for i, a in enumerate(argv)]
    if "--vehicle" not in argv:
        argv = ["--vehicle", "full_bus", *argv]
    out = tmp_path / "bench"
    assert benchmark.main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and re.search(message, err), err
    assert not out.exists()


def test_vehicle_quarter_bus_runs_the_quarter_bus_of_a_bus_config(tmp_path):
    out = tmp_path / "bench"
    assert benchmark.main(["--vehicle", "quarter_bus", "--config", _config(tmp_path, "run:\n  vehicle: full_bus\n"),
                           "--ctrl", "passive", "--duration", "0.3", "--seeds", "1", "--out", str(out)]) == 0
    text = (out / "benchmark.md").read_text()
    assert text.startswith("Benchmark: config") and len(_tables(text)[0]) == len(benchmark.SCENARIOS)


def test_a_config_beyond_the_linear_model_gets_no_exact_value(tmp_path):
    out = tmp_path / "bench"
    assert benchmark.main(["--vehicle", "full_bus", "--config", "configs/realistic.yaml", "--ctrl", "passive",
                           "--duration", "0.3", "--seeds", "1", "--out", str(out)]) == 0
    _, _, exact, models = _tables((out / "benchmark.md").read_text())
    assert all(row[2] == row[4] == "nonlinear plant" for row in exact) and all(r[2] == "nonlinear plant" for r in models)
    assert bench_tables.not_linear(load_config(None, ["actuator.bandwidth_hz=10"]), "skyhook") == "not linear"
    assert bench_tables.not_linear(load_config(None, ["actuator.bandwidth_hz=10"]), "passive") == ""


@pytest.mark.parametrize("vehicle", ["half_bus", "full_bus"])
def test_exact_values_are_for_every_controller_with_a_sampled_form_the_coupled_too(vehicle):
    config = load_config(None, [f"run.vehicle={vehicle}"])
    names = ("passive", "pd", "lqr", "skyhook", "sa_skyhook", "full_lqr", "modal_skyhook", "roll_skyhook", "nn_coupled")
    assert [n for n in names if bench_tables.has_exact_values(config, n)] == [
        "passive", "pd", "lqr", "skyhook", "full_lqr", "modal_skyhook", "roll_skyhook"]


def test_a_coupled_controllers_exact_figures_are_exact_bus_sampleds():
    from sim.analysis.stationary_sampled import exact_bus_sampled

    base = ["run.vehicle=full_bus", "simulation.duration_s=60"]
    corners = ("fl", "fr", "rl", "rr")
    figures, mark = bench_tables.exact_figures(load_config(None, base), "modal_skyhook", (0,), "driver", corners)
    sampled = exact_bus_sampled(load_config(None, [*base, "actuator.force_limit_n=null"]), 0, "modal_skyhook")["generator"]
    expected = [sampled["seat_driver_wk_rms_m_s2"], *(max(sampled[f"{c}_{m}"] for c in corners)
                                                    for m in ("rms_suspension_travel_m", "rms_tyre_load_ratio", "rms_force_n"))]
    assert mark == "" and np.allclose(figures, expected, rtol=1e-12, atol=0.0)


@pytest.mark.parametrize("switch", ["tyre_liftoff", "bump_stops", "spring_hardening", "damper_asymmetric",
                                    "damper_quadratic", "semi_active"])
def test_no_exact_value_for_any_nonlinear_plant(switch):
    """The exact stationary values are the linear loop's: any nonlinear.* switch makes them another plant's."""
    config = load_config(None, ["run.vehicle=full_bus", f"nonlinear.{switch}=true"])
    assert bench_tables.not_linear(config, "skyhook") == "nonlinear plant"
    assert bench_tables.not_linear(load_config(None, ["run.vehicle=full_bus"]), "skyhook") == ""


@pytest.mark.parametrize("travel, acted", [("0.08", False), ("0.006", True)])
def test_an_mpcs_exact_cells_say_when_its_constraints_acted(travel, acted):
    """full_mpc's exact values are its unconstrained law's: the cells give them only for runs in which no bound
    acted (metrics.json's mpc_constrained_periods, counted by the controller), else 'constraints acted'. A 6-mm
    rattle space acts on ISO C at 20 m/s (RMS travel ~12 mm); the 8-cm one and the force limit (20 kN) do not."""
    from sim.suite.episode import build_bus_controller
    from sim.suite.fast_episode import run_fast_bus_episode

    config = load_config(None, ["run.vehicle=full_bus", "simulation.duration_s=0.5", *(s for s in ISO_C if s != "--set"),
                                f"controllers.full_mpc.compression_travel_m={travel}",
                                f"controllers.full_mpc.rebound_travel_m={travel}"])
    result = run_fast_bus_episode(config, build_bus_controller(config, "full_mpc"), "iso", 0)
    assert result.ok and (result.metrics["mpc_constrained_periods"] > 0) == acted
    exact = bench_tables.exact_cells(config, "full_mpc", [result], (0,))[0::2]
    assert all(c == "constraints acted" for c in exact) if acted else all(re.fullmatch(r"[0-9.,]+", c) for c in exact)
