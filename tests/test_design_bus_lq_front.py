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
    """Non-dominated, each point full_lqr's exact value (a fresh context: an independent call), and every swept
    design left out dominated by a point kept."""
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


def test_the_bus_study_writes_and_draws_its_lq_front(tmp_path, monkeypatch, capsys):
    import pandas as pd

    _small_sweep(monkeypatch)
    study = tmp_path / "study.yaml"
    study.write_text(textwrap.dedent(_STUDY))
    out = tmp_path / "out"
    assert design.main([str(study), "--out", str(out), "--quiet", "--workers", "1"]) == 0
    written = pd.read_parquet(out / "lq_front.parquet")
    assert len(written) >= 2 and set(written["family"]) == {"full_lqr"} and set(written["kind"]) == {"lq_front"}
    assert pd.read_csv(out / "lq_front.csv").shape == written.shape
    context = BusContext.of(load_config(None, ["run.vehicle=full_bus"]), "full_bus")
    for _, row in written.iterrows():
        values = {p: row[f"param_{p}"] for p in FAMILIES["full_lqr"].parameters}
        again = context.evaluate(FAMILIES["full_lqr"], values, [ROAD])[0]
        assert row["wk_rms_body_acc_m_s2"] == pytest.approx(again["wk_rms_body_acc_m_s2"], rel=1e-11)
    summary = (out / "summary.md").read_text()
    assert f"LQ front: {len(written)} non-dominated of the swept whole-vehicle LQR (full_lqr)" in summary
    assert "not a bound" in summary
    assert (out / "figures" / "wk_rms_body_acc_m_s2__rms_suspension_travel_m.png").stat().st_size > 0


@pytest.mark.slow  # ~10 s of CPU loaded: the whole sweep, 480 full-bus designs, each evaluated twice
def test_the_whole_sweep_on_the_full_bus():
    study = _study("full_bus")
    front = lq.lq_front(BusContext.of(study.config, "full_bus"), study)
    _check_front("full_bus", study, front)
    assert len(front) >= 50
