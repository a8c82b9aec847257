"""hinf and h2: the closed loop the project linearises has the norm the synthesis reported, and bad designs
are refused in one line (controllers.hinf, controllers.robust_design)."""

import math

import numpy as np
import pytest
from scipy import signal

import controllers
from controllers.robust_design import PRESETS, wk_rational
from sim.analysis import frequency as fr
from sim.config import load_config
from sim.errors import ConfigError

PERIOD_S = 0.001


@pytest.fixture(scope="module")
def quarter_plant():
    """The quarter bus's plant from the reference's Appendix A equations (no MuJoCo)."""
    config = load_config(None, ["actuator.force_limit_n=null"])
    return fr.reference_plant(fr.linearise_config(config).vehicle, PERIOD_S)


def _weighted(plant, controller, sampled):
    """||z(j 2 pi f)|| per unit of the road-input d, from the project's closed-loop response (velocity input)."""
    p = controller.params
    num, den = wk_rational()
    form = controller.linear_form(sampled)

    def norm_at(frequency_hz):
        f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
        r = fr.response(plant, form, f, kind="velocity")
        wk = signal.freqs(num, den, 2 * math.pi * f)[1]
        z = np.stack([p.weight("acc_weight") * wk * r["body_acc"], r["suspension_travel"] / p.weight("travel_ref_m"),
                      r["tyre_deflection"] / p.weight("tyre_ref_m"), r["force"] / p.weight("force_ref_n")])
        return p.road_velocity_m_s * np.linalg.norm(z, axis=0)
    return norm_at


def _h2(norm_at, fmax_hz, poles):
    """sqrt(2 * integral_0^inf ||T(j 2 pi f)||^2 df): quadrature on a log axis cut at every decade and every
    pole's frequency up to ``fmax_hz``, and beyond it the tail of a response that falls as 1/f (the tyre's
    deflection per road velocity), ||T(fmax)||^2 fmax. Each cut's span is composite Gauss-Legendre (32 nodes a
    piece), every node in one call of the response: 64 pieces a span, checked against 32 pieces to 1e-10
    (scipy's adaptive quad, one frequency a call, took 35,000 calls and 10 s of CPU a preset for the same)."""
    cuts = sorted({*range(-8, int(math.log10(fmax_hz)) + 1), math.log10(fmax_hz),
                   *(math.log10(abs(p) / (2 * math.pi)) for p in poles if 1e-8 < abs(p) / (2 * math.pi) < fmax_hz)})
    nodes, weights = np.polynomial.legendre.leggauss(32)

    def integral(pieces):
        edges = np.concatenate([np.linspace(low, high, pieces + 1)[:-1] for low, high in zip(cuts[:-1], cuts[1:])]
                               + [[cuts[-1]]])
        half = np.diff(edges)[:, None] / 2.0
        u = (edges[:-1, None] + half * (nodes[None, :] + 1.0)).ravel()  # log10 of the frequency
        integrand = norm_at(10.0 ** u) ** 2 * 10.0 ** u * math.log(10)
        return float(np.sum(integrand.reshape(half.shape[0], -1) * weights[None, :] * half))

    total, coarse = integral(64), integral(32)
    assert abs(total - coarse) <= 1e-10 * total, (total, coarse)  # the quadrature converged
    return math.sqrt(2.0 * (total + norm_at([fmax_hz])[0] ** 2 * fmax_hz))


@pytest.mark.parametrize("kind, preset", [(kind, p) for kind in ("hinf", "h2") for p in PRESETS])
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_the_projects_closed_loop_has_the_synthesised_norm(quarter_plant, kind, preset):
    controller = controllers.make(kind, PERIOD_S, {"preset": preset})
    reported = controller.synthesis
    continuous = _weighted(quarter_plant, controller, sampled=False)
    sampled = _weighted(quarter_plant, controller, sampled=True)
    if kind == "hinf":
        ours = fr.peak(continuous, 1e-3, 1e3)[1]
        ours_sampled = fr.peak(sampled, 1e-3, 499.0)[1]
    else:
        ours = _h2(continuous, 1e6, fr.closed_loop_poles(quarter_plant, controller.linear_form()))
        ours_sampled = None
    print(f"{kind} {preset}: synthesis {reported.road_norm:.9g} (road input; all inputs {reported.norm:.6g}, "
          f"gamma {reported.gamma:.6g}), project's loop {ours:.9g}, sampled loop "
          f"{'' if ours_sampled is None else f'{ours_sampled:.6g}'}")
    assert ours == pytest.approx(reported.road_norm, rel=1e-6)
    assert reported.road_norm <= reported.norm <= reported.gamma * (1 + 1e-9)
    if ours_sampled is not None:
        assert ours_sampled == pytest.approx(ours, rel=0.05)  # the 1 kHz loop is close to the continuous one
    assert fr.sampled_loop_stable(quarter_plant, controller.linear_form(sampled=True))


@pytest.mark.parametrize("params, match", [
    ({"acc_weight_num": [1.0, 0.0, 0.0], "acc_weight_den": [1.0, 1.0]}, r"acc_weight_num: .* is improper"),
    ({"acc_weight_num": [[1.0]], "acc_weight_den": [1.0, 1.0]}, r"acc_weight_num: .* list of finite numbers"),
    ({"acc_weight_num": [1.0]}, r"acc_weight_num: give acc_weight_num and acc_weight_den together"),
    ({"acc_weight_num": [1.0], "acc_weight_den": [1.0, -1.0]}, r"acc_weight_den: .* right half-plane"),
    ({"preset": "sporty"}, r"preset: 'sporty' is not a design"),
    ({"norm_max": 0.01}, r"controllers.hinf.norm_max: 0.01 is infeasible"),
    ({"gain": 1.0}, r"controllers.hinf.gain: unknown key"),
], ids=["improper", "wrong-shape", "half-given", "unstable", "preset", "gamma-infeasible", "unknown-key"])
def test_bad_designs_are_refused_in_one_line(params, match):
    with pytest.raises(ConfigError, match=match):
        controllers.make("hinf", PERIOD_S, params)


def test_an_infeasible_gamma_stops_sim_run_before_any_run(tmp_path, capsys):
    from sim import run

    config = tmp_path / "bad.yaml"
    config.write_text("controllers:\n  hinf:\n    norm_max: 0.01\n")
    code = run.main(["--config", str(config), "--ctrl", "hinf", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "norm_max: 0.01 is infeasible" in err[0], err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("band_hz, bound", [((1.0, 20.0), 0.013), ((0.8, 50.0), 0.031), ((0.5, 80.0), 0.19)],
                         ids=["1-20Hz", "0.8-50Hz", "0.5-80Hz"])
def test_the_wk_approximation_error_against_the_standards_filter(band_hz, bound):
    from sim.analysis.comfort import wk_analog_gain

    f = np.logspace(math.log10(band_hz[0]), math.log10(band_hz[1]), 4001)
    num, den = wk_rational()
    error = np.abs(np.abs(signal.freqs(num, den, 2 * math.pi * f)[1]) / wk_analog_gain(f) - 1).max()
    print(f"Wk approximation, {band_hz[0]:g}-{band_hz[1]:g} Hz: largest gain error {100 * error:.2f} %")
    assert 0.5 * bound < error < bound
