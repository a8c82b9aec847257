"""hinf and h2 as sim.design families (issue 23): each design is the synthesis sim.run runs, evaluated
exactly; weights that admit no controller are an infeasible design, not a failed study; a front point's
config reproduces its design."""

import numpy as np
import pytest

pytest.importorskip("control", reason="python-control (hinf, h2) is not installed")

from controllers.robust_design import SynthesisError  # noqa: E402
from sim.analysis import frequency as fr  # noqa: E402
from sim.config import load_config  # noqa: E402
from sim.design import exact as ex  # noqa: E402
from sim.design import search  # noqa: E402
from sim.design.families import FAMILIES, Context  # noqa: E402
from sim.suite.episode import build_controller  # noqa: E402

CONFIG = load_config()
CONTEXT = Context.of(CONFIG)
ROAD = ex.Road("C", 20.0)


@pytest.mark.parametrize("family", ["hinf", "h2"])
def test_a_design_is_the_controller_sim_run_builds_with_those_weights(family):
    values = {"travel_ref_m": 0.03, "tyre_ref_m": 0.004, "force_ref_n": 3000.0}
    got = CONTEXT.evaluate(FAMILIES[family], values, [ROAD])[0]
    config = load_config(None, [f"controllers.{family}.{k}={v!r}" for k, v in values.items()])
    controller = build_controller(config, family)  # what python -m sim.run --config of the design runs
    plant = fr.reference_plant(CONTEXT.plant.vehicle, CONFIG.simulation.control_period_s)
    exact = ex.exact_rms(plant, fr.linear_form(controller), ROAD, CONTEXT.static_load_n, tuple(got))
    for objective, value in got.items():
        assert value == pytest.approx(exact[objective], rel=1e-12), objective
    assert FAMILIES[family].defaults(config) == pytest.approx(values)  # the design read back from its config


def test_weights_without_a_controller_are_an_infeasible_design(monkeypatch):
    def no_controller(*args, **kwargs):
        raise SynthesisError("controllers.hinf: the hinf synthesis finds no stabilising controller")

    monkeypatch.setattr("sim.design.families.controllers.make", no_controller)
    study = type("Study", (), {"roads": [ROAD], "objectives": ("wk_rms_body_acc_m_s2",), "constraints": (),
                               "vehicle": "quarter_bus", "transient_roads": (), "nonlinear": ()})()
    scored = search.score(CONTEXT, study, "hinf", {"travel_ref_m": 0.03})
    assert scored["stable"] is False and set(scored["objectives"].values()) == {search.UNSTABLE}


def test_the_synthesis_failures_are_synthesis_errors():
    """A weight set the H-infinity synthesis cannot meet is a SynthesisError (a study's infeasible design), and
    a command still refuses it in one line (it is a ConfigError)."""
    from sim.errors import ConfigError

    import controllers

    params = {**(CONFIG.controllers.get("hinf") or {}), "norm_max": 0.01}  # no controller reaches so small a norm
    with pytest.raises(SynthesisError, match="norm_max: 0.01 is infeasible"):
        controllers.make("hinf", CONFIG.simulation.control_period_s, params, None, where="design hinf")
    with pytest.raises(ConfigError, match="norm_max: 0.01 is infeasible"):  # sim.run: one line, exit 2
        build_controller(load_config(None, ["controllers.hinf.norm_max=0.01"]), "hinf")
    assert np.isfinite(CONTEXT.evaluate(FAMILIES["h2"], {"force_ref_n": 3000.0}, [ROAD])[0]["rms_force_n"])


def test_on_the_full_bus_each_corner_runs_the_synthesis_of_the_design():
    """A full-bus design of hinf: the corners' synthesis of its weights, exact and finite, its force moved by the
    force weight as the weight says (dearer force, less of it)."""
    from sim.design.bus import BusContext

    context = BusContext.of(load_config(None, ["run.vehicle=full_bus"]), "full_bus")
    own = context.evaluate(FAMILIES["hinf"], {}, [ROAD])[0]
    dear = context.evaluate(FAMILIES["hinf"], {"force_ref_n": 1000.0}, [ROAD])[0]  # force 5x dearer
    cheap = context.evaluate(FAMILIES["hinf"], {"force_ref_n": 20000.0}, [ROAD])[0]
    assert all(np.isfinite(v) for v in (*own.values(), *dear.values(), *cheap.values()))
    assert dear["rms_force_n"] < own["rms_force_n"] < cheap["rms_force_n"]  # measured 815, 1199, 1215 N
