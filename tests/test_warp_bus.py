"""``--backend warp`` on the half and the full bus (sim.batch.warp_body_loop) against the C float64 bus loop.

The reference is the C batched loop of the bus (``BatchedEpisodes``, bit for bit the episode loop:
tests/test_bus_batched.py) on the same buses, roads and controller. One Warp chunk holds three
copies, each its own bus and road (the step, the bump or the pothole, an ISO road), so that the
per-world fields and the per-copy road tables are exercised at once. Every trace column's error,
as a fraction of that column's peak in the C trace, is held to ``TOLERANCE``: measured on Warp's
CPU device in these chunks at most 1.1e-5 (half bus, Y1_rl) and 4.0e-5 (full bus, Y1_rl: a rear corner, which
moves little in the 0.35 s before the rear wheels meet the step); in bench/warp_agreement.py's 1.2-s table at most 1.3e-4, a small roll rate (docs/warp.md). The Warp
runs are slow (tens of ms per control step on the CPU device, and a first-use compilation of the
bus's kernels); they skip, saying why, without mujoco_warp.
"""

import numpy as np
import pytest

from sim.batch.__main__ import main
from tests.test_warp_backend import SWEEP, _refused, needs_warp

TOLERANCE = 2e-4  # of each column's peak: float32 state and kernels against float64 (measured here: up to 4.0e-5)
# Each copy's bus (the full bus's third has its centre of mass off to the left: a roll coupling).
PLANTS = {"half_bus": ([], ["bus.mass_kg=12000", "bus.cg_x_m=-0.5"], ["bus.mass_kg=8500", "bus.corners.rl.k1=70000"]),
          "full_bus": ([], ["bus.mass_kg=12000", "bus.cg_x_m=-0.5"], ["bus.cg_y_m=0.2", "bus.corners.rl.k1=70000"])}
ROADS = {"half_bus": ("step", "bump", "iso"), "full_bus": ("step", "pothole", "iso")}


def _copies(vehicle, overrides):
    from sim.config import load_config

    configs = [load_config("configs/default.yaml", [f"run.vehicle={vehicle}", *overrides, *plant])
               for plant in PLANTS[vehicle]]
    return configs, list(ROADS[vehicle]), [0] * len(configs)


# Shorter lead-ins, the same events (tens of ms of CPU a control step on Warp's CPU device): the bump and the
# pothole start 0.5 m ahead of the front wheels (the default 2 m: 0.15 s more of the bus at rest on level road),
# the ISO road's amplitude ramps in over 2 m (the default 5 m), and the window is 0.15 s shorter than 0.5 s: the
# bump still ends at its end, the pothole 0.2 s before it, the ISO road still 0.25 s whole within it.
NEAR = ["simulation.duration_s=0.35", "roads.bump.start_m=0.5", "roads.pothole.start_m=0.5", "roads.iso.fade_in_m=2.0"]


@needs_warp
@pytest.mark.slow
@pytest.mark.parametrize("vehicle, controller, overrides", [
    ("half_bus", "pid", NEAR),
    # two physics steps per control step: the loop's other physics steps (drive and mujoco_warp.step)
    ("full_bus", "skyhook", [*NEAR, "simulation.control_period_s=0.002"]),
], ids=["half_bus-pid", "full_bus-skyhook-2-physics-steps"])
def test_bus_traces_match_the_c_float64_loop_to_float32_rounding(vehicle, controller, overrides):
    from sim.batch import warp_body_loop
    from sim.batch.batched import BatchedEpisodes

    configs, roads, seeds = _copies(vehicle, overrides)
    reference = BatchedEpisodes(configs, configs[0], controller, roads, seeds, vehicle).run_batched()
    warp = warp_body_loop.run(configs, configs[0], controller, roads, seeds, vehicle)
    worst = {}
    for column in reference[0].trace.columns:
        pairs = [(np.asarray(c.trace[column]), np.asarray(w.trace[column])) for c, w in zip(reference, warp)]
        if column == "t" or column.startswith("W"):  # the times and the plates: the road table's float64
            assert all(np.array_equal(a, b) for a, b in pairs), column
            continue
        scale = max(np.abs(a).max() for a, _ in pairs)
        assert scale > 0, column  # every column moved in some copy: roll too (the off-centre bus, the ISO road)
        for a, b in pairs:  # a copy's own peak; one that stays at 0 in C (roll on the step) against the others'
            peak = np.abs(a).max() or scale
            worst[column] = max(worst.get(column, 0.0), np.abs(a - b).max() / peak)
    assert max(worst.values()) < TOLERANCE, sorted(worst.items(), key=lambda kv: -kv[1])[:5]
    assert max(worst.values()) > 1e-9, worst  # float32: were it bit for bit, the C loop ran twice
    assert all(w.status == "ok" for w in warp)
    assert np.abs(np.asarray(warp[0].trace["Y1_fl"])).max() > 0.005  # the step moved the bus within the window
    assert np.abs(np.asarray(warp[2].trace["Y1_rl"])).max() > 1e-4  # and the ISO road its rear
    for c, w in zip(reference, warp):  # the figures: the C loop's metric code on the converted trace
        assert set(w.metrics) == set(c.metrics)
        for name in ("rms_heave_acc_m_s2", "rms_pitch_rad", "fl_rms_body_acc_m_s2", "rl_rms_suspension_travel_m"):
            assert w.metrics[name] == pytest.approx(c.metrics[name], rel=1e-4), name


@needs_warp
@pytest.mark.slow  # Warp's kernels run (their first use compiles them)
def test_each_world_runs_its_own_bus():
    """The copies' models differ in fields MuJoCo Warp holds per world (masses, where the centre of mass
    sits, a corner's spring): each gets a row per world, the first copy's values are the host's."""
    from sim.batch.warp_body import WarpBodies

    configs, roads, seeds = _copies("full_bus", ["simulation.duration_s=0.3"])  # the pothole starts at 0.2 s
    bodies = WarpBodies(configs, roads, seeds, "full_bus")
    singles = [env.physics.model.ptr for env in bodies.envs]
    for name in ("body_mass", "body_pos", "tendon_stiffness", "wrap_prm"):
        rows = getattr(bodies.model, name).numpy()
        assert rows.shape[0] == len(configs), name
        for i, single in enumerate(singles):
            np.testing.assert_allclose(rows[i], getattr(single, name), rtol=1e-6, err_msg=name)
    assert not np.array_equal(bodies.lever[0], bodies.lever[2])  # the lever arms are each copy's own


@needs_warp
@pytest.mark.slow  # Warp's kernels run (their first use compiles them)
def test_a_bus_copy_past_the_divergence_bound_is_run_alone_by_the_c_episode_loop(monkeypatch):
    from sim.batch import warp_body_loop
    from sim.batch.eligibility import ALONE, TAKEN

    configs, roads, seeds = _copies("half_bus", ["simulation.duration_s=0.03"])
    monkeypatch.setattr(warp_body_loop, "DIVERGED_LIMIT", 1e-3)  # the step's 0.1 m lifts every copy past it
    before = TAKEN[("pid", ALONE)]
    results = warp_body_loop.run(configs[:1], configs[0], "pid", roads[:1], seeds[:1], "half_bus")
    assert TAKEN[("pid", ALONE)] - before == 1
    alone = warp_body_loop.run_alone(configs[0], configs[0], "pid", roads[0], seeds[0], "half_bus")
    assert np.array_equal(results[0].trace.to_array(), alone.trace.to_array())
    assert results[0].metrics == alone.metrics


@needs_warp
def test_the_bus_memory_estimate_is_the_worlds_data_and_its_rows():
    from sim.batch import warp_body

    configs, roads, seeds = _copies("full_bus", ["simulation.duration_s=0.05"])
    env = warp_body.load_envs(configs[:1], roads[:1], seeds[:1], "full_bus")[0]
    host = warp_body.host_model(env)
    assert host.nq == 11  # heave, pitch, roll and each corner's wheel and road plate
    (device, _), (device_long, host_long) = (warp_body.bytes_per_world(host, 4, 41, s) for s in (0, 5000))
    assert device_long - device == 5000 * (3 * 11 + 4) * 4  # qpos, qvel, qacc and the forces, float32
    assert host_long == 5000 * (41 + 10 + (3 * 11 + 4) // 2) * 8


# The quarter bus's sweep of tests/test_warp_backend.py on a bus: its plants the bus's mass.
BUS_SWEEP = SWEEP.replace("base_config:", "vehicle: {vehicle}\nbase_config:").replace(
    "m1 +/-20 %\n    m1: {{values: [-0.2, 0.2]}}", "mass +20 %\n    mass_kg: {{values: [0.2]}}")


def _bus_sweep(tmp_path, controllers, vehicle="full_bus"):
    path = tmp_path / "bus.yaml"
    path.write_text(BUS_SWEEP.format(controllers=controllers, vehicle=vehicle, duration=0.05))
    return path


@needs_warp
@pytest.mark.parametrize("controller, reason", [
    ("lqr", "its law (a linear state-space one) has no Warp kernel"),
    # a whole-vehicle law: the C loop compiles it (sim.batch.vehicle_law), Warp has no kernel for it
    ("full_lqr", "its law (a linear state-space one) has no Warp kernel"),
    ("nn", "its law (the nn's) has no Warp kernel"),  # the C loop compiles it (sim.batch.nn_law)
    ("nn_coupled", "its law (nn_coupled's network) has no Warp kernel"),  # the C loop compiles it (nn_coupled_law)
])
def test_a_bus_controller_the_warp_loop_cannot_run_is_refused(capsys, tmp_path, controller, reason):
    line = _refused(capsys, tmp_path, [str(_bus_sweep(tmp_path, f"pid, {controller}")), "--backend", "warp"],
                    f"--backend warp: {controller} on full_bus: {reason}")
    assert line.endswith("use --backend c (the default), which runs every controller and vehicle"), line


@needs_warp
@pytest.mark.slow  # Warp's kernels run (their first use compiles them)
def test_the_bus_sweep_through_warp_gives_the_c_sweep_s_metrics(tmp_path, capsys):
    import pandas as pd

    sweep = _bus_sweep(tmp_path, "pid", "half_bus")
    assert main([str(sweep), "--backend", "warp", "--out", str(tmp_path / "w"), "--quiet", "--no-plots"]) == 0
    err = capsys.readouterr().err
    assert "  pid on half_bus, 2 runs: warp batched loop on cpu" in err or "on cuda" in err, err
    assert main([str(sweep), "--out", str(tmp_path / "c"), "--quiet", "--no-plots", "--workers", "1"]) == 0
    warp = pd.read_parquet(tmp_path / "w" / "results.parquet").set_index("run_id").sort_index()
    c = pd.read_parquet(tmp_path / "c" / "results.parquet").set_index("run_id").sort_index()
    assert list(warp.index) == list(c.index) and len(c) == 2 and (warp["status"] == "ok").all()
    for column in ("rms_heave_acc_m_s2", "fl_peak_deflection_m", "rl_rms_force_n"):
        np.testing.assert_allclose(warp[column], c[column], rtol=1e-4, err_msg=column)

