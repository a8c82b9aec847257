"""The bus's LQ front (sim.design.lq on the half and full bus): the whole-vehicle LQR (full_lqr) swept over
the quarter bus's references, each design scored by the bus's exact evaluation (sim.design.bus) on the study's
road, the non-dominated ones kept; ``python -m sim.design`` writes it as lq_front.csv / .parquet and draws it.
A reference curve, not a bound (docs/design.md): the bound with the wheelbase line is tests/test_design_bus_lq.py's."""

import textwrap

import numpy as np
import pytest

from sim.config import load_config
from sim.design import __main__ as design
from sim.design import exact as ex
from sim.design import lq
from sim.design.bus import BusContext
from sim.design.families import FAMILIES
from sim.design.study import Study

ROAD = ex.Road("C", 20.0)
OBJECTIVES = ("wk_rms_body_acc_m_s2", "rms_suspension_travel_m", "rms_force_n")


def _study(vehicle):
    config = load_config(None, [f"run.vehicle={vehicle}"])
    return Study("t", "<test>", "", vehicle, None, config, (ROAD,), OBJECTIVES, (), {}, {}, {})


def _small_sweep(monkeypatch):
    """3 x 2 x 3 of the references (the same decades as the full sweep): the fast tier's cost."""
    monkeypatch.setattr(lq, "TRAVEL_REFS_M", np.geomspace(3e-3, 0.3, 3))
    monkeypatch.setattr(lq, "TYRE_REFS_M", np.geomspace(1e-3, 1e-2, 2))
    monkeypatch.setattr(lq, "FORCE_REFS_N", np.geomspace(3e2, 3e4, 3))


def _dominates(a, b):
    return all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b))


def _check_front(vehicle, study, front):
    """Non-dominated, each point full_lqr's exact value (a fresh context: the same evaluation again, so the front
    keeps its designs' own values; the independent route is the next test's), and every swept design left out
    dominated by a point kept."""
    assert front, "no LQ front on the bus"
    fresh = BusContext.of(load_config(None, [f"run.vehicle={vehicle}"]), vehicle)
    spec = FAMILIES["full_lqr"]
    points = [[r["objectives"][o] for o in OBJECTIVES] for r in front]
    for i, a in enumerate(points):
        assert not any(_dominates(b, a) for j, b in enumerate(points) if j != i), a
    for row in front:
        assert set(row["parameters"]) == set(spec.parameters)
        again = fresh.evaluate(spec, row["parameters"], [ROAD], tuple(ex.OBJECTIVES))[0]
        for name in OBJECTIVES:
            assert row["objectives"][name] == pytest.approx(again[name], rel=1e-12, abs=0.0), (row["parameters"], name)
    kept = {tuple(sorted(r["parameters"].items())) for r in front}
    left_out = 0
    for values in lq.lq_designs(fresh, "full_lqr"):
        if tuple(sorted(values.items())) in kept:
            continue
        result = fresh.evaluate(spec, values, [ROAD], tuple(ex.OBJECTIVES))
        if result is None:
            continue
        point = [result[0][o] for o in OBJECTIVES]
        assert any(_dominates(p, point) or p == point for p in points), values
        left_out += 1
    return left_out


@pytest.mark.parametrize("vehicle", ["full_bus", "half_bus"])
def test_the_bus_lq_front_is_full_lqrs_exact_non_dominated_designs(vehicle, monkeypatch):
    _small_sweep(monkeypatch)
    study = _study(vehicle)
    front = lq.lq_front(BusContext.of(study.config, vehicle), study)
    left_out = _check_front(vehicle, study, front)
    assert 2 <= len(front) and left_out >= 1  # a front that drops designs: the dominance check has work to do


@pytest.mark.slow  # ~20 s of CPU loaded: three full-bus designs' per-line solves on a 1 200-s road
def test_the_bus_lq_front_points_are_the_stationary_modules_values(monkeypatch, one_two_track_setup):
    """An independent route (tests/test_design_bus.py's): sim.analysis.stationary's per-line solve of M, C, K on a
    road's lines, summed k / L, the 1 kHz digital Wk, against the design's eigendecomposition with the analogue
    Wk. Three points of the line (its ends and middle): the worst seat's Wk and the worst corner's travel within
    1e-3 on a 1 200-s road. Measured: the soft end (travel_ref 0.3 m, force_ref 30 kN) differs in travel by
    1.14e-3 with a 600-s road, 5.7e-4 with 1 200 s, 2.9e-4 with 2 400 s (the line sum's spacing 1 / L; its Wk
    1.5e-5 to 1.1e-5): so 1 200 s, where docs/design.md's defaults hold 1e-3 with 600 s."""
    from sim.analysis.stationary import exact_corner_rms, exact_seat_rms

    _small_sweep(monkeypatch)
    study = _study("full_bus")
    front = lq.lq_front(BusContext.of(study.config, "full_bus"), study)
    spec = FAMILIES["full_lqr"]
    for row in (front[0], front[len(front) // 2], front[-1]):
        changes = [f"{k}={v!r}" for k, v in spec.config_changes(row["parameters"]).items()]
        config = load_config(None, ["run.road=iso", "actuator.force_limit_n=null", "simulation.duration_s=1200",
                                    "run.vehicle=full_bus", *changes])
        seats = exact_seat_rms(config, controller=spec.controller)
        corners = exact_corner_rms(config, controller=spec.controller)
        wk = max(s["expected_wk_rms_m_s2"] for s in seats.values())
        travel = max(c["expected_rms_suspension_travel_m"] for c in corners.values())
        assert row["objectives"]["wk_rms_body_acc_m_s2"] == pytest.approx(wk, rel=1e-3), row["parameters"]
        assert row["objectives"]["rms_suspension_travel_m"] == pytest.approx(travel, rel=1e-3), row["parameters"]


def test_the_bus_lq_front_is_not_the_per_corner_lqr():
    """The check can fail: the per-corner lqr with the same references scores otherwise on the bus."""
    study = _study("full_bus")
    context = BusContext.of(study.config, "full_bus")
    values = next(iter(lq.lq_designs(context, "full_lqr")))
    whole = context.evaluate(FAMILIES["full_lqr"], values, [ROAD])[0]
    corner = context.evaluate(FAMILIES["lqr"], values, [ROAD])[0]
    assert abs(whole["wk_rms_body_acc_m_s2"] / corner["wk_rms_body_acc_m_s2"] - 1.0) > 1e-3


_STUDY = """
name: tinybus
vehicle: full_bus
roads: [{road_class: C, speed_m_s: 20.0}]
objectives: [wk_rms_body_acc_m_s2, rms_suspension_travel_m, rms_force_n]
families:
  skyhook: {c_sky: [1000.0, 100000.0]}
search: {trials: 6, population: 6, seed: 1}
verify: {points: 0}
"""


@pytest.mark.parametrize("vehicle", ["full_bus", "half_bus"])
def test_the_bus_study_writes_and_draws_its_lq_front(vehicle, tmp_path, monkeypatch, capsys):
    """The CLI writes the line and its figures plot it: matplotlib's Axes.plot spied, the dashed line's label
    and points those of lq_front (a PNG's size alone passes with no line drawn)."""
    import matplotlib.axes
    import pandas as pd

    _small_sweep(monkeypatch)
    drawn = []
    plot = matplotlib.axes.Axes.plot

    def spy(axes, *args, **kwargs):
        drawn.append((kwargs.get("label"), list(np.atleast_1d(args[0])) if args else []))
        return plot(axes, *args, **kwargs)

    monkeypatch.setattr(matplotlib.axes.Axes, "plot", spy)
    study = tmp_path / "study.yaml"
    study.write_text(textwrap.dedent(_STUDY).replace("vehicle: full_bus", f"vehicle: {vehicle}"))
    out = tmp_path / "out"
    assert design.main([str(study), "--out", str(out), "--quiet", "--workers", "1"]) == 0
    written = pd.read_parquet(out / "lq_front.parquet")
    assert len(written) >= 2 and set(written["family"]) == {"full_lqr"} and set(written["kind"]) == {"lq_front"}
    assert pd.read_csv(out / "lq_front.csv").shape == written.shape
    context = BusContext.of(load_config(None, [f"run.vehicle={vehicle}"]), vehicle)
    for _, row in written.iterrows():
        values = {p: row[f"param_{p}"] for p in FAMILIES["full_lqr"].parameters}
        again = context.evaluate(FAMILIES["full_lqr"], values, [ROAD])[0]
        assert row["wk_rms_body_acc_m_s2"] == pytest.approx(again["wk_rms_body_acc_m_s2"], rel=1e-11)
    summary = (out / "summary.md").read_text()
    assert f"LQ front: {len(written)} non-dominated of the swept whole-vehicle LQR (full_lqr)" in summary
    assert "not a bound" in summary
    assert f"The line: {len(written)} points, " in summary
    assert (out / "figures" / "wk_rms_body_acc_m_s2__rms_suspension_travel_m.png").stat().st_size > 0
    lines = [xs for label, xs in drawn if label == "swept full_lqr (a reference, not a bound)"]
    assert len(lines) == 3 and all(len(xs) >= 2 for xs in lines)  # one a plane of the three objectives
    wk, travel = set(written["wk_rms_body_acc_m_s2"]), set(written["rms_suspension_travel_m"])
    assert [set(xs) <= wk for xs in lines] == [True, True, False] and set(lines[2]) <= travel  # the line's points


@pytest.mark.slow  # ~10 s of CPU loaded: the whole sweep, 480 full-bus designs, each evaluated twice
def test_the_whole_sweep_on_the_full_bus():
    study = _study("full_bus")
    front = lq.lq_front(BusContext.of(study.config, "full_bus"), study)
    _check_front("full_bus", study, front)
    assert len(front) >= 50
