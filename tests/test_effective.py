"""The spring and damper a controller adds (sim.analysis.effective, issue 24): the fit, the equivalent
passive vehicle, and the shipped network's fitted model against its own force."""

import subprocess
import sys

import numpy as np
import pytest

from sim.analysis import effective
from sim.config import load_config
from sim.suite.fast_episode import run_fast_episode
from sim.suite.vehicles import vehicle_of

PLANT = load_config(None).plant


def _run(vehicle: str, controller: str, overrides):
    config = load_config(None, [f"run.vehicle={vehicle}", "run.road=bump", *overrides])
    result = run_fast_episode(config, controller, "bump", 0, vehicle=vehicle)
    assert result.ok, result.message
    return config, result


@pytest.mark.parametrize("added_k, added_c", [(250_000.0, 3_000.0), (-30_000.0, 0.0), (0.0, 12_000.0)],
                         ids=["stiffer-and-damped", "softer", "damper-only"])
def test_the_fit_recovers_a_changed_spring_and_damper_against_the_nominal_plant(added_k, added_c):
    """A passive quarter bus with k1 + dk, c1 + dc, seen from the nominal plant's body equation
    m1 Y1'' = -k1 d - c1 d' + F: the force that the nominal plant would need, F = m1 Y1'' + k1 d + c1 d'
    (MuJoCo's acceleration, the nominal Table 1 values), is the added -dk d - dc d' exactly; the fit
    must give dk and dc to 1e-6 of the nominal k1 and c1."""
    _, result = _run("quarter_bus", "passive", ["simulation.duration_s=1.0", f"plant.k1={PLANT.k1 + added_k!r}",
                                                f"plant.c1={PLANT.c1 + added_c!r}"])
    trace = result.trace
    d, rate = effective.deflection(trace)
    needed = PLANT.m1 * trace.body_acc + PLANT.k1 * d + PLANT.c1 * rate
    fit = effective.fit_spring_damper(d, rate, needed)
    assert abs(fit.stiffness_n_m - added_k) <= 1e-6 * PLANT.k1
    assert abs(fit.damping_n_s_m - added_c) <= 1e-6 * PLANT.c1
    assert fit.relative_rms_residual < 1e-9 and fit.r_squared > 1 - 1e-12


@pytest.mark.parametrize("vehicle", ["quarter_bus", "half_bus", "full_bus"])
def test_the_equivalent_passive_vehicle_of_a_linear_pd_reproduces_its_trace(vehicle):
    """PD with no force limit, run every physics step, is exactly the spring-damper F = -kp d - kd d' of the
    sampled state: the fit gives kp, kd to rounding. The passive vehicle with k1 + kp, c1 + kd then follows
    the PD run up to one difference: PD's force is held over each period (zero-order hold) while the
    spring-damper acts inside the RK4 step. That difference is first order in the period: the stated
    tolerance is 0.5 % of the peak body displacement at 1 ms (measured 0.26 % on the quarter bus, 0.40 % on
    the full bus), and it must halve (ratio 1.8 to 2.2) when the period halves; any other mismatch (a wrong
    station, sign or corner key) would not shrink with the period."""
    kp, kd = 100_000.0, 5_000.0
    errors = []
    for period in (1e-3, 5e-4):
        base = ["simulation.duration_s=1.0", "actuator.force_limit_n=null", f"simulation.timestep_s={period!r}",
                f"simulation.control_period_s={period!r}", f"controllers.pd.kp={kp!r}", f"controllers.pd.kd={kd!r}"]
        config, pd = _run(vehicle, "pd", base)
        stations = vehicle_of(config).station_names
        fits = effective.fit_trace(pd.trace, stations)
        for fit in fits.values():
            assert abs(fit.stiffness_n_m - kp) < 1e-9 * kp and abs(fit.damping_n_s_m - kd) < 1e-9 * kd
            assert fit.relative_rms_residual < 1e-12
        _, passive = _run(vehicle, "passive", [*base, *effective.equivalent_overrides(config, fits)])
        errors.append(max(np.max(np.abs(pd.trace.station(s).Y1 - passive.trace.station(s).Y1))
                          / np.max(np.abs(pd.trace.station(s).Y1)) for s in stations))
    assert errors[0] < 5e-3, errors
    assert 1.8 < errors[0] / errors[1] < 2.2, errors


# docs/nn.md, the quarter bus's bump table, row "nn (shipped)": the stated fit of the shipped weights.
STATED_SHIPPED_NN_BUMP = {"stiffness_kn_m": 527.3, "damping_kn_s_m": 2.75, "r_squared": 0.452, "residual": 0.740}


def test_the_fitted_model_of_the_shipped_network_reproduces_its_force_to_the_stated_residual():
    """The shipped nn on the quarter bus's bump (5 s, as docs/nn.md states it): its force, the fitted
    F = -k d - c d' + f0 predicted from the run's deflection, and the residual computed here from the
    prediction: it must be the stated one (0.740 of the force's RMS), the fit the least-squares one
    (the residual orthogonal to d, d' and 1) and the stated k_eff, c_eff."""
    _, result = _run("quarter_bus", "nn", [])
    d, rate = effective.deflection(result.trace)
    force = result.trace.F
    fit = effective.fit_spring_damper(d, rate, force)
    predicted = -fit.stiffness_n_m * d - fit.damping_n_s_m * rate + fit.offset_n
    residual = force - predicted
    relative = np.sqrt(np.mean(residual ** 2) / np.mean(force ** 2))
    assert round(relative, 3) == STATED_SHIPPED_NN_BUMP["residual"]
    assert round(1 - np.sum(residual ** 2) / np.sum((force - force.mean()) ** 2), 3) == STATED_SHIPPED_NN_BUMP["r_squared"]
    assert round(fit.stiffness_n_m / 1e3, 1) == STATED_SHIPPED_NN_BUMP["stiffness_kn_m"]
    assert round(fit.damping_n_s_m / 1e3, 2) == STATED_SHIPPED_NN_BUMP["damping_kn_s_m"]
    for column in (d, rate, np.ones_like(d)):  # the normal equations of the least squares
        assert abs(residual @ column) <= 1e-9 * np.sqrt(residual @ residual) * np.sqrt(column @ column)


def test_a_spring_or_damper_that_is_not_positive_is_not_run():
    config = load_config(None)
    fit = effective.SpringDamperFit(-PLANT.k1 - 1.0, 0.0, 0.0, 1.0, 0.0)
    assert effective.equivalent_overrides(config, {"": fit}) is None
    fit = effective.SpringDamperFit(1_000.0, -PLANT.c1, 0.0, 1.0, 0.0)
    assert effective.equivalent_overrides(config, {"": fit}) is None
    assert effective.equivalent_overrides(config, {"": fit}, damper=False) == [
        f"plant.k1={PLANT.k1 + 1_000.0!r}", f"plant.c1={PLANT.c1!r}"]


@pytest.mark.parametrize("arrays, match", [
    (([0.0, 1.0, 2.0], [0.0, 1.0], [1.0, 2.0, 3.0]), "one length"),
    (([0.0, 1.0, np.nan], [0.0, 1.0, 2.0], [1.0, 2.0, 3.0]), "non-finite"),
    (([0.0, 1.0, 2.0], [0.0, 1.0, 2.0], [0.0, 0.0, 0.0]), "zero throughout"),
], ids=["lengths", "nan", "no-force"])
def test_the_fit_refuses_what_it_cannot_fit(arrays, match):
    with pytest.raises(ValueError, match=match):
        effective.fit_spring_damper(*arrays)


def test_the_command_refuses_an_unknown_road_in_one_line():
    done = subprocess.run([sys.executable, "-m", "sim.analysis.effective", "--road", "moon"], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.count("\n") == 1 and "moon" in done.stderr and "Traceback" not in done.stderr
