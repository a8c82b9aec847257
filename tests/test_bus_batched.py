"""The batched bus (sim.batch.batched): N perturbed buses in one MjModel give, copy by copy, the
trace and metrics of run_fast_bus_episode to the last bit; a sweep's chunks of vectorised decoupled
controllers go to it, and give the rows the runs alone give."""

import dataclasses
import math
import textwrap

import numpy as np
import pytest

from sim.batch import execute, sweep
from sim.batch.batched import BatchedEpisodes
from sim.batch.eligibility import can_batch
from sim.config import load_config
from sim.suite.episode import build_bus_controller
from sim.suite.fast_episode import run_fast_bus_episode


def _plant(base, mass=1.0, cg_x=0.0, cg_y=0.0, roll=1.0, corner=None):
    """``base`` with its bus perturbed: mass and roll inertia factors, a centre of mass, one corner's values."""
    bus = base.bus
    corners = bus.corners
    if corner is not None:
        name, values = corner
        corners = dataclasses.replace(corners, **{name: dataclasses.replace(getattr(corners, name), **values)})
    fields = dict(mass_kg=bus.mass_kg * mass, cg_x_m=cg_x, roll_inertia_kg_m2=bus.roll_inertia_kg_m2 * roll,
                  corners=corners)
    if base.run.vehicle == "half_bus":
        fields.pop("cg_y_m", None)
        fields.pop("roll_inertia_kg_m2")
    else:
        fields["cg_y_m"] = cg_y
    return base.replace(bus=dataclasses.replace(bus, **fields))


def _assert_same_as_alone(vehicle, controller, configs, design, roads, seeds):
    episodes = BatchedEpisodes(configs, design, controller, roads, seeds, vehicle)
    results = episodes.run()
    assert not episodes.fell_back  # the batched model itself gave them, not the runs alone
    for config, road, seed, batched in zip(configs, roads, seeds, results):
        alone = run_fast_bus_episode(config, build_bus_controller(design, controller, vehicle), road, seed, vehicle,
                                     compiled=False)  # the Python loop, not the batch's own kernel
        assert alone.ok and batched.ok
        np.testing.assert_array_equal(batched.trace.to_array(), alone.trace.to_array())  # bit for bit
        assert batched.metrics.keys() == alone.metrics.keys()
        for key, value in alone.metrics.items():
            assert batched.metrics[key] == value or (math.isnan(value) and math.isnan(batched.metrics[key])), key


@pytest.mark.parametrize("controller", ["pid", "skyhook", "nn"])
def test_every_copy_of_a_batched_full_bus_is_the_run_alone_bit_for_bit(controller):
    base = load_config(None, ["run.vehicle=full_bus", "simulation.duration_s=0.6"])
    configs = [base, _plant(base, 1.2, -0.5, 0.0), _plant(base, 1.15, 0.0, 0.2, 0.8),
               _plant(base, 0.9, 0.3, -0.1, corner=("fl", {"c1": 800.0, "k2": 2.0e5, "m2": 900.0}))]
    roads, seeds = ["step", "pothole", "pothole", "step"], [0, 0, 0, 2]  # copies 1 and 2 share one road
    _assert_same_as_alone("full_bus", controller, configs, base, roads, seeds)


def test_every_copy_of_a_batched_half_bus_is_the_run_alone_bit_for_bit():
    base = load_config(None, ["run.vehicle=half_bus", "simulation.duration_s=0.5"])
    configs = [base, _plant(base, 1.2, -0.4), _plant(base, 0.8, 0.2, corner=("rl", {"k1": 2.0e5}))]
    _assert_same_as_alone("half_bus", "groundhook", configs, base, ["pothole", "step", "bump"], [0, 1, 2])


def test_only_vectorised_decoupled_controllers_on_the_linear_noiseless_bus_run_batched():
    base = load_config(None, ["run.vehicle=full_bus"])
    assert all(can_batch(base, name) for name in ("passive", "pid", "skyhook", "groundhook", "lqr", "nn"))
    # the whole-vehicle ones with a linear law (sim.batch.vehicle_law), nn_coupled (sim.batch.nn_coupled_law) and
    # rl_coupled (sim.batch.rl_law): compiled only; the others not at all
    assert all(can_batch(base, name) for name in ("modal_skyhook", "roll_skyhook", "full_lqr", "nn_coupled",
                                                  "rl_coupled"))
    assert not can_batch(base, "full_mpc")
    for switch in ("tyre_liftoff", "bump_stops", "spring_hardening", "damper_asymmetric", "damper_quadratic",
                   "semi_active"):  # every nonlinear element: the batched copies would run the linear bus
        assert not can_batch(base.replace(nonlinear=dataclasses.replace(base.nonlinear, **{switch: True})),
                                        "pid"), switch


_SWEEP = """
vehicle: full_bus
duration_s: 0.4
controllers: [pid, skyhook, nn]
roads: {pothole: {}, step: {}}
plants:
  - name: nominal
  - name: loaded rear
    mass_kg: {values: [0.2]}
    cg_x_m: {values: [-0.5]}
  - name: worn damper fl
    fl.c1: {values: [-0.8]}
"""


def test_a_sweeps_vectorised_bus_chunks_run_batched_and_give_the_rows_of_the_runs_alone(tmp_path, monkeypatch):
    path = tmp_path / "sweep.yaml"
    path.write_text(textwrap.dedent(_SWEEP))
    runs = sweep.load_sweep(path).runs
    chunks = sweep.chunks(runs, 64, 4)
    batched = [c for c in chunks if c[0].controller in ("pid", "skyhook")]
    assert all(len(c) == 3 and len({r.batch_key() for r in c}) == 1 for c in batched) and len(batched) == 4
    assert all(len(c) <= 4 for c in chunks if c[0].controller == "nn")
    calls = []
    original = BatchedEpisodes.run_batched
    def counted(self):
        results = original(self)
        calls.append(len(results))  # only once the batched model has given every copy's result
        return results

    monkeypatch.setattr(BatchedEpisodes, "run_batched", counted)
    for chunk in batched:
        rows = execute.run_chunk(chunk)
        alone = [row for run in chunk for row in execute.run_chunk((run,))]  # a chunk of one: the lean loop
        for row, expected in zip(rows, alone):
            for key, value in expected.items():
                if key in ("wall_time_s",):
                    continue
                same = row[key] == value or (isinstance(value, float) and math.isnan(value) and math.isnan(row[key]))
                assert same, (chunk[0].controller, key, row[key], value)
    assert calls == [3, 3, 3, 3]  # every batched chunk through the batched model, no chunk of one


def test_a_plant_finds_its_nominal_run_whether_a_missing_road_value_reads_none_or_nan():
    # Chunk files of one road and of mixed roads give an absent road parameter as NaN or None (pd.concat);
    # the summary's ratio must not depend on how the runs were chunked (found comparing the batched sweep).
    import pandas as pd

    from sim.batch import summary

    table = pd.DataFrame({"status": ["ok", "ok"], "road": ["iso", "iso"], "seed": [0, 0], "controller": ["nn", "nn"],
                          "road.length_m": pd.Series([None, math.nan], dtype=object), "nominal_plant": [True, False],
                          "rms_heave_acc_m_s2": [0.5, 0.6]})
    assert summary.ratios(table, ["rms_heave_acc_m_s2"])["rms_heave_acc_m_s2"].tolist() == [1.0, 0.6 / 0.5]
