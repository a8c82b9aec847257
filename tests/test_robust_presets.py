"""The robust presets of hinf and h2 (controllers.robust_design.ROBUST_PRESETS): the spring's and damper's
uncertainty pulled out as Delta. The small-gain bound the synthesis reports is the project's own loop's (an
independent assembly from the reference's Appendix A plant), it is below 1, the loops it promises stable are, and
MuJoCo agrees on the robustness sweeps' worst plants, where the nominal designs go unstable. h2's synthesis does not
bound it (its norm is a 2-norm): its bound is computed after the synthesis, and a design where it is not below 1 is
refused."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import controllers
from controllers.robust_design import PRESETS, ROBUST_PRESETS, synthesise
from sim.analysis import frequency as fr
from sim.analysis import robust_stability as rs
from sim.analysis.frequency import sampled_loop_radius
from sim.analysis.frequency_plant import linearise_config
from sim.batch.sweep import load_sweep
from sim.config import load_config
from sim.errors import ConfigError

PERIOD_S = 0.001
TABLE_1 = load_config(None, ["actuator.force_limit_n=null"]).plant


def _reference(k1_factor=1.0, c1_factor=1.0):
    """The quarter bus from the reference's Appendix A equations with k1 and c1 scaled."""
    config = load_config(None, ["actuator.force_limit_n=null", f"plant.k1={TABLE_1.k1 * k1_factor!r}",
                                f"plant.c1={TABLE_1.c1 * c1_factor!r}"])
    return fr.reference_plant(fr.linearise_config(config).vehicle, PERIOD_S)


def _force_to_travel(plant, form):
    """T(j 2 pi f): the continuous loop's suspension travel per N of a force added to the actuator's (between
    body and wheel: how the spring's and damper's errors act), assembled here from the plant and the law."""
    law = fr.as_law(plant, form)
    s = np.linalg.inv(np.eye(len(law.d)) - law.d @ plant.d_obs_force)
    fx, fz, ff = s @ law.d @ plant.c_obs, s @ law.c, s @ law.d @ plant.d_obs_force  # F = fx x + fz z + ff f
    n, m = len(plant.a), len(law.a)
    a = np.zeros((n + m, n + m))
    a[:n, :n], a[:n, n:] = plant.a + plant.b_force @ fx, plant.b_force @ fz
    a[n:, :n] = law.b @ (plant.c_obs + plant.d_obs_force @ fx)
    a[n:, n:] = law.a + law.b @ plant.d_obs_force @ fz
    b = np.vstack([plant.b_force @ (ff + 1.0), law.b @ plant.d_obs_force @ (ff + 1.0)])[:, 0]
    travel = list(plant.outputs).index("suspension_travel")
    c = np.concatenate([plant.c_out[travel], np.zeros(m)])
    assert not plant.d_out_force[travel].any()

    def at(frequency_hz):
        omega = 2 * math.pi * np.atleast_1d(np.asarray(frequency_hz, dtype=float))
        states = np.linalg.solve(1j * omega[:, None, None] * np.eye(n + m) - a,
                                 np.broadcast_to(b, (len(omega), n + m))[..., None])[..., 0]
        return states @ c, omega
    return at


KINDS = ("hinf", "h2")


@pytest.fixture(scope="module")
def designs():
    return {(kind, p): controllers.make(kind, PERIOD_S, {"preset": p}) for kind in KINDS for p in ROBUST_PRESETS}


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("preset", list(ROBUST_PRESETS))
def test_the_small_gain_bound_is_the_projects_loop_and_below_1(designs, kind, preset):
    controller = designs[kind, preset]
    p, s = controller.params, controller.synthesis
    transfer = _force_to_travel(_reference(), controller.linear_form())

    def weighted(frequency_hz):  # |W(j w) T(j w)|, W = r_k k1 + r_c c1 s: the uncertainty channel
        t, omega = transfer(frequency_hz)
        return np.abs((p.weight("k1_radius") * p.k1 + 1j * omega * p.weight("c1_radius") * p.c1) * t)

    grid = np.logspace(-6, 3, 2001)
    top = grid[np.argmax(weighted(grid))]
    ours = weighted([1e-9])[0] if top == grid[0] else fr.peak(weighted, top / 3, top * 3)[1]
    static = 1.0 / abs(transfer([1e-9])[0][0])
    print(f"{kind} {preset}: gamma {s.gamma:.6g} (closed loop {s.norm:.6g}, road input {s.road_norm:.6g}), small-gain "
          f"bound {s.delta_norm:.6g} (project's loop {ours:.6g}, peak at {top:.3g} Hz), static stiffness against a "
          f"force between body and wheel {static:.4g} N/m (k1 {p.k1:g})")
    assert ours == pytest.approx(s.delta_norm, rel=1e-6)
    assert s.delta_norm < 1.0 and s.norm <= s.gamma * (1 + 1e-9)
    assert static > (1 + p.weight("k1_radius")) * p.k1  # no cancelled spring: it holds more than k1


def test_the_nominal_design_has_the_bound_the_robust_one_cures():
    """The nominal comfort design's loop under the same weight: a bound far above 1 (the spring cancelled)."""
    nominal = controllers.make("hinf", PERIOD_S, {"preset": "comfort"})
    t, _ = _force_to_travel(_reference(), nominal.linear_form())([1e-9])
    bound = 0.2 * TABLE_1.k1 * abs(t[0])
    print(f"hinf comfort: 0.2 k1 |T(0)| = {bound:.4g}, static stiffness {1 / abs(t[0]):.4g} N/m")
    assert bound > 10.0


@pytest.mark.parametrize("k1_factor, c1_factor", [(0.8, 0.2), (0.8, 1.8), (1.2, 0.2), (1.2, 1.8), (0.05, 1.0),
                                                  (3.0, 1.0)])
def test_the_loops_the_bound_covers_are_stable(designs, k1_factor, c1_factor):
    """Real k1 and c1 inside the radii the bound covers (r / bound: beyond 4 for hinf's k1, 1.1 to 1.7 for h2's),
    continuous and 1 kHz sampled loops on the reference plant; and the nominal design on the softer spring is
    not, so the check can fail. hinf's designs cover every case; h2's those within their own reach."""
    plant = _reference(k1_factor, c1_factor)
    for (kind, preset), controller in designs.items():
        p, bound = controller.params, controller.synthesis.delta_norm
        covered = abs(k1_factor - 1) <= p.weight("k1_radius") / bound and abs(c1_factor - 1) <= p.weight(
            "c1_radius") / bound
        assert covered or kind == "h2", (kind, preset)
        if not covered:
            continue
        assert fr.closed_loop_poles(plant, controller.linear_form()).real.max() < 0, (kind, preset)
        assert fr.sampled_loop_stable(plant, controller.linear_form(sampled=True)), (kind, preset)
    if k1_factor < 1:
        nominal = controllers.make("hinf", PERIOD_S, {"preset": "comfort"})
        assert fr.closed_loop_poles(plant, nominal.linear_form()).real.max() > 0


def test_the_shipped_d_scale_is_the_smallest_gamma():
    """Each robust preset's delta_scale gives a gamma no larger than a third or three times that scale."""
    for preset in ROBUST_PRESETS:
        params = controllers.controller_class("hinf").params_from_mapping({"preset": preset}, "controllers.hinf")
        gammas = [synthesise("hinf", dataclasses.replace(params, delta_scale=params.weight("delta_scale") * f),
                             "hinf").gamma for f in (1 / 3, 1.0, 3.0)]
        assert gammas[1] <= min(gammas), (preset, gammas)


@pytest.fixture(scope="module")
def quarter_plants():
    return {(run.plant_group, run.draw): run for run in rs.plants(load_sweep(rs.DEFAULT_SWEEP))}


@pytest.mark.parametrize("plant", [("k1 +/-20 %", 0), ("monte carlo", 76), ("monte carlo", 23),
                                   ("loaded (m1 +40 %)", 0)], ids=["k1-20%", "mc76", "mc23", "loaded"])
def test_mujoco_holds_the_robust_presets_where_the_nominal_ones_fail(quarter_plants, plant):
    """The exact 1 kHz loop on the MuJoCo plant (robust_stability's radius): below 1 for every robust preset on
    the quarter sweep's worst plants (monte carlo #76: the fastest growth of the nominal designs; #23: the
    robust ones' largest radius), above 1 for the nominal comfort design on the softer springs."""
    run = quarter_plants[plant]
    linear = linearise_config(run.config, "quarter_bus")
    radii = {p: sampled_loop_radius(linear, rs._form(run, "hinf", p)) for p in ("comfort", *ROBUST_PRESETS)}
    assert all(radii[p] < 1.0 for p in ROBUST_PRESETS), radii
    assert (radii["comfort"] > 1.0) == (run.config.plant.k1 < TABLE_1.k1 * 0.983), radii


def test_the_bus_sweeps_worst_plant_holds_them():
    """The full bus, one robust controller per corner, on the bus sweep's Monte Carlo plant #9 (the nominal
    designs' fastest growth there): every robust preset's loop stable, the nominal comfort design's not."""
    sweep = load_sweep("configs/sweeps/bus-robustness.yaml")
    run = next(r for r in rs.plants(sweep) if (r.plant_group, r.draw) == ("monte carlo", 9))
    linear = linearise_config(run.config, run.config.run.vehicle)
    radii = {p: sampled_loop_radius(linear, rs._form(run, "hinf", p)) for p in ("comfort", *ROBUST_PRESETS)}
    assert all(radii[p] < 1.0 for p in ROBUST_PRESETS) and radii["comfort"] > 1.0, radii


def test_the_softer_spring_in_mujoco_settles_under_the_robust_preset(quarter_plants):
    """k1 -20 %, unlimited force, the step, 12 s: hinf comfort's travel grows (1.1 /s, tests/test_robust_stability.py);
    robust_comfort's settles: its last 2 s stay within 1 mm of rest."""
    from sim.suite.fast_episode import run_fast_episode

    run = quarter_plants[("k1 +/-20 %", 0)]
    config = run.config.replace(simulation=dataclasses.replace(run.config.simulation, duration_s=12.0),
                                actuator=dataclasses.replace(run.config.actuator, force_limit_n=None))
    config = rs._with_preset(config, "hinf", "robust_comfort")
    trace = run_fast_episode(config, "hinf", "step", 0).trace
    travel = np.abs(trace.Y1 - trace.Y2)
    print(f"robust_comfort, k1 -20 %, step: peak travel {travel.max():.4g} m, the last 2 s at most "
          f"{travel[-2000:].max():.3g} m")
    assert travel.max() > 0.03 and travel[-2000:].max() < 1e-3, (travel.max(), travel[-2000:].max())


def test_a_design_the_bound_does_not_cover_stops_sim_run_before_any_run(tmp_path, capsys):
    """A force so dear (F_ref 1 N) that the controller cannot hold the spring: the bound is above 1, refused."""
    from sim import run

    out = tmp_path / "out"
    code = run.main(["--ctrl", "hinf", "--set", "controllers.hinf.preset=robust_comfort", "--set",
                     "controllers.hinf.force_ref_n=1.0", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "keeps the small-gain bound below 1" in err[0], err
    assert not out.exists()


def test_h2_refuses_a_design_its_bound_does_not_cover_in_one_line(tmp_path, capsys):
    """h2's synthesis minimises a 2-norm, so its bound is checked after it: a force so dear (F_ref 1 N) that the
    controller cannot hold the spring leaves it above 1, refused before any run."""
    from sim import run

    out = tmp_path / "out"
    code = run.main(["--ctrl", "h2", "--set", "controllers.h2.preset=robust_comfort", "--set",
                     "controllers.h2.force_ref_n=1.0", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "no H2 controller for these weights keeps the small-gain bound" in err[0]
    assert not out.exists()


@pytest.mark.parametrize("params, match", [
    ({"k1_radius": 1.0}, r"controllers.hinf.k1_radius: 1.0 must be in \[0, 1\)"),
    ({"c1_radius": -0.1}, r"controllers.hinf.c1_radius: -0.1 must be in \[0, 1\)"),
    ({"preset": "robust_comfort", "delta_scale": 0.0}, r"controllers.hinf.delta_scale: 0.0 must be > 0"),
], ids=["k1-radius-1", "c1-radius-negative", "scale-0"])
def test_bad_radii_are_refused_in_one_line(params, match):
    with pytest.raises(ConfigError, match=match):
        controllers.make("hinf", PERIOD_S, params)


def test_the_presets_are_the_nominal_weights_with_the_uncertainty():
    for name in ROBUST_PRESETS:
        nominal = PRESETS[name.removeprefix("robust_")]
        assert {k: v for k, v in PRESETS[name].items() if k in ("acc_weight", "travel_ref_m", "tyre_ref_m",
                                                               "force_ref_n")} == {
            k: v for k, v in nominal.items() if k in ("acc_weight", "travel_ref_m", "tyre_ref_m", "force_ref_n")}
        assert PRESETS[name]["k1_radius"] == 0.2 and PRESETS[name]["c1_radius"] == 0.8


@pytest.mark.parametrize("name, factors", [("m1", (0.5, 0.8, 1.4, 2.0, 4.0)), ("m2", (0.5, 2.0)), ("k2", (0.5, 2.0))])
def test_the_masses_and_tyre_the_guarantee_leaves_out_are_checked_on_a_scan(designs, name, factors):
    """Not covered by the small-gain bound (only k1 and c1 are Delta): the body mass, wheel mass and tyre rate,
    each alone from half to 2 (m1: 4) times Table 1's, hold every robust preset's 1 kHz loop on the reference
    plant (a scan, not a guarantee)."""
    for factor in factors:
        value = getattr(TABLE_1, name) * factor
        config = load_config(None, ["actuator.force_limit_n=null", f"plant.{name}={value!r}"])
        plant = fr.reference_plant(fr.linearise_config(config).vehicle, PERIOD_S)
        for preset, controller in designs.items():
            assert fr.sampled_loop_stable(plant, controller.linear_form(sampled=True)), (name, factor, preset)


@pytest.mark.parametrize("preset", list(ROBUST_PRESETS))
def test_the_slow_mode_is_the_step_responses_tail_in_mujoco(quarter_plants, preset):
    """Table 1's plant, the 10 cm step, 20 s: the travel's tail (1 to 3 mm at 5 s) decays in MuJoCo at the exact
    loop's slowest rate (about 0.1 /s, robust_stability's 'nominal plant's' column), to 3 %."""
    from sim.suite.fast_episode import run_fast_episode

    config = load_config(None, ["simulation.duration_s=20", f"controllers.hinf.preset={preset}"])
    run = quarter_plants[("nominal", 0)]
    exact = -math.log(sampled_loop_radius(linearise_config(run.config, "quarter_bus"), rs._form(run, "hinf", preset)))
    exact /= PERIOD_S
    travel = (lambda tr: tr.Y1 - tr.Y2)(run_fast_episode(config, "hinf", "step", 0).trace)
    at = {t: travel[round(t / PERIOD_S) - 1] for t in (2.0, 5.0, 10.0, 20.0)}
    simulated = math.log(at[10.0] / at[20.0]) / 10.0
    print(f"hinf {preset}, step: travel at 2, 5, 10, 20 s: " + ", ".join(f"{1e3 * v:.3g}" for v in at.values())
          + f" mm; tail decays at {simulated:.4f} /s, exact {exact:.4f} /s")
    assert simulated == pytest.approx(exact, rel=0.03)


@pytest.mark.slow  # 1 to 6 s a preset: some 15 syntheses each
@pytest.mark.parametrize("preset", list(ROBUST_PRESETS))
def test_the_search_finds_the_shipped_d_scale(preset):
    from controllers.robust_design import RobustParams
    from controllers.robust_dscale import best_delta_scale

    alpha, gamma = best_delta_scale(RobustParams(preset=preset))
    shipped = ROBUST_PRESETS[preset]
    print(f"hinf {preset}: best delta_scale {alpha:g} (gamma {gamma:.6g}), shipped {shipped:g}")
    assert alpha == pytest.approx(shipped, rel=0.01)
    assert gamma == pytest.approx(controllers.make("hinf", PERIOD_S, {"preset": preset}).synthesis.gamma, rel=1e-12)


def test_the_commands_list_the_robust_presets_the_controller_has():
    from sim.analysis import robust_price

    assert rs.ROBUST_PRESETS == robust_price.ROBUST == tuple(ROBUST_PRESETS)
    assert rs.PRESETS == robust_price.NOMINAL == tuple(p for p in PRESETS if p not in ROBUST_PRESETS)


@pytest.mark.parametrize("preset", list(ROBUST_PRESETS))
def test_h2s_robust_presets_hold_the_sweeps_worst_plants_where_the_nominal_fails(quarter_plants, preset):
    """The exact 1 kHz loop on the MuJoCo plants where h2 comfort grows fastest (quarter bus: Monte Carlo #76;
    k1 -20 %) and the robust ones' largest radius (#23): every robust h2 below 1, the nominal above on the softer
    spring; and its road-input H2 norm within 1 % of the nominal design's of the same weights."""
    radii = {}
    for key in (("monte carlo", 76), ("k1 +/-20 %", 0), ("monte carlo", 23)):
        run = quarter_plants[key]
        linear = linearise_config(run.config, "quarter_bus")
        radii[key] = [sampled_loop_radius(linear, rs._form(run, "h2", p)) for p in (preset, "comfort")]
    assert all(robust < 1.0 for robust, _ in radii.values()), radii
    assert radii["monte carlo", 76][1] > 1.0 and radii["k1 +/-20 %", 0][1] > 1.0, radii
    robust = controllers.make("h2", PERIOD_S, {"preset": preset}).synthesis
    nominal = controllers.make("h2", PERIOD_S, {"preset": preset.removeprefix("robust_")}).synthesis
    print(f"h2 {preset}: road-input H2 norm {robust.road_norm:.6g} against {nominal.road_norm:.6g} nominal "
          f"({100 * (robust.road_norm / nominal.road_norm - 1):+.2f} %), bound {robust.delta_norm:.4g}")
    assert nominal.road_norm < robust.road_norm < 1.01 * nominal.road_norm
