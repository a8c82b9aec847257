"""``sim.compare --vehicle V``: the paper's comparison on every vehicle, with the bus's own rows and figures."""

import dataclasses

import numpy as np
import pytest

from sim import compare
from sim.config import load_config
from sim.suite.fast_episode import run_fast_bus_episode
from sim.suite.fast_episode import run_fast_episode

BUSES = ("half_bus", "full_bus")


def _tables(text: str) -> dict[str, dict[str, list[str]]]:
    """{section title: {row label: cells}} of comparison.md's claims tables."""
    tables, title = {}, None
    for line in text.splitlines():
        if line.startswith("## "):
            title = line[3:]
            tables[title] = {}
        elif title and line.startswith("| ") and not line.startswith("| controller"):
            cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
            tables[title][cells[0]] = cells
    return tables


@pytest.mark.parametrize("vehicle", BUSES)
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_the_bus_comparison_has_its_rows_and_figures(tmp_path, capsys, vehicle):
    out = tmp_path / "cmp"
    assert compare.main(["--vehicle", vehicle, "--duration", "0.6", "--no-robustness", "--out", str(out)]) == 0
    text = (out / "comparison.md").read_text()
    assert (out / "compare_paper.png").exists() and (out / "compare_default.png").exists()
    header = next(line for line in text.splitlines() if line.startswith("| controller"))
    assert "overshoot % (worst corner)" in header and "worst seat Wk RMS m/s2" in header
    assert ("RMS roll rad" in header) == (vehicle == "full_bus")  # the half bus has no roll
    tables = _tables(text)
    default = tables["step road, default config (|F| <= 20000 N)"]
    assert set(compare.TABLE_CONTROLLERS[:2] + compare.BUS_CONTROLLERS) <= set(default)
    # pid's worst-corner overshoot, from the trace of its own run: max |Y1 - Y2| / road height over the corners
    config = load_config(None, [f"run.vehicle={vehicle}", "simulation.duration_s=0.6"])
    trace = run_fast_bus_episode(config, "pid", "step", seed=0).trace
    worst = max(np.abs(trace.station(c).deflection).max() for c in trace.corners) / config.roads.step.height_m
    assert float(default["pid"][1]) == pytest.approx(100 * worst, rel=5e-4)  # the table rounds to 4 digits
    assert default["passive"][-2:] == ["-", "-"] and default["nn"][-1] != "-"  # claims: the nn's, not passive's


def test_the_quarter_bus_rows_are_the_quarter_bus_episode(tmp_path):
    out = tmp_path / "cmp"
    assert compare.main(["--duration", "0.6", "--no-robustness", "--out", str(out)]) == 0
    default = _tables((out / "comparison.md").read_text())["step road, default config (|F| <= 20000 N)"]
    assert "nn-quarter" not in default and "nn_coupled" not in default  # the bus's rows only on the bus
    config = load_config(None, ["simulation.duration_s=0.6"])
    trace = run_fast_episode(config, "pd", "step", seed=0).trace
    assert float(default["pd"][1]) == pytest.approx(100 * np.abs(trace.deflection).max() / 0.1, rel=5e-4)


def test_the_bus_robustness_changes_the_body_and_every_corner():
    config = load_config(None, ["run.vehicle=full_bus", "bus.corners.rl.k1=90000.0"])
    changed = compare.changed_plant(config, {"m1": 1.4, "k1": 1.2})
    bus = changed.bus
    assert bus.mass_kg == pytest.approx(1.4 * config.bus.mass_kg, rel=1e-15)
    for key in ("pitch_inertia_kg_m2", "roll_inertia_kg_m2", "yaw_inertia_kg_m2"):  # a uniform load
        assert getattr(bus, key) == pytest.approx(1.4 * getattr(config.bus, key), rel=1e-15)
    assert changed.plant == dataclasses.replace(config.plant, k1=1.2 * config.plant.k1)  # plant.m1 not the bus's
    assert bus.corners.rl.k1 == pytest.approx(1.2 * 90000.0) and bus.corners.fl.k1 is None  # null: plant.k1
    quarter = compare.changed_plant(load_config(None, []), {"m1": 1.4})
    assert quarter.plant.m1 == pytest.approx(1.4 * 2500.0) and quarter.bus == load_config(None, []).bus


@pytest.mark.parametrize("argv,words", [
    (["--vehicle", "truck"], "--vehicle 'truck': choose one of quarter_bus, half_bus, full_bus"),
    (["--road", "rig"], "--road 'rig': not a road of the quarter_bus"),
    (["--vehicle", "full_bus", "--ctrl", "nope"], "nope"),
])
def test_what_does_not_apply_is_one_line_and_exit_2(tmp_path, capsys, argv, words):
    out = tmp_path / "cmp"
    assert compare.main([*argv, "--duration", "0.3", "--no-robustness", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err
    assert not out.exists()
