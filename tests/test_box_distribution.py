"""The modal skyhook's redistribution after saturation (controllers/box_distribution.py, the ``saturation`` option)."""

import numpy as np
import pytest
from scipy import optimize

from controllers import coupled
from controllers.box_distribution import BoxDistribution
from controllers.coupled_base import corner_to_modal_map
from sim import run
from sim.config import load_config
from sim.suite.fast_episode import run_fast_bus_episode
from sim.suite.vehicles import bus_parameters


def _bus(vehicle="full_bus", *overrides):
    return bus_parameters(load_config(None, [f"run.vehicle={vehicle}", *overrides]), vehicle)


def test_a_saturated_corner_is_made_up_by_the_warp_by_hand():
    # Default bus: x = (3, 3, -3, -3), y = (1.05, -1.05, 1.05, -1.05); the warp n = (1, -1, -1, 1) has T n = 0.
    # F0 = (1500, 500, 500, -500) is orthogonal to n, so pinv(T) T F0 = F0: Q = T F0 = (2000, -6000, 2100).
    # With 1000 N the clip gives (1000, 500, 500, -500) and loses Q; F0 + t n stays in the box only at
    # t = -500: (1000, 1000, 1000, -1000), which gives Q exactly.
    t = corner_to_modal_map(_bus())
    q = np.array([2000.0, -6000.0, 2100.0])
    assert np.allclose(t @ [1500.0, 500, 500, -500], q)
    box = BoxDistribution(t, 1000.0)
    assert np.allclose(box(q), [1000.0, 1000.0, 1000.0, -1000.0], rtol=0, atol=1e-9)
    assert np.allclose(t @ box(q), q, rtol=0, atol=1e-9)
    clipped = np.clip(np.linalg.pinv(t) @ q, -1000, 1000)
    assert np.allclose(clipped, [1000.0, 500, 500, -500]) and not np.allclose(t @ clipped, q)


def test_of_the_forces_that_give_q_the_least_norm_is_taken_by_hand():
    # F0 = (1200, 400, 400, -400), orthogonal to the warp n: F0 + t n is in the 1000-N box for t in
    # [-600, -200], every one of them giving Q exactly; the least norm is t = -200: (1000, 600, 600, -600)
    # (|F|^2 2.08e6 against 3.36e6 at the other end, (600, 1000, 1000, -1000)).
    t = corner_to_modal_map(_bus())
    q = t @ np.array([1200.0, 400.0, 400.0, -400.0])
    assert np.allclose(BoxDistribution(t, 1000.0)(q), [1000.0, 600.0, 600.0, -600.0], rtol=0, atol=1e-9)


def test_a_heave_beyond_the_limits_gives_every_corner_its_limit_by_hand():
    t = corner_to_modal_map(_bus())
    assert np.array_equal(BoxDistribution(t, 1000.0)([6000.0, 0.0, 0.0]), [1000.0] * 4)  # heave 4000 of 6000


def test_inside_the_box_it_is_the_default_distribution_exactly():
    t = corner_to_modal_map(_bus("full_bus", "bus.cg_x_m=-0.5"))
    q = np.array([1200.0, 300.0, -800.0])
    assert np.array_equal(BoxDistribution(t, 20000.0)(q), np.linalg.pinv(t) @ q)


def test_the_weights_decide_between_the_modes_by_hand():
    # Half bus, T = [[1, 1], [-3, 3]], 1000 N, Q = (2000 N, 6000 N m): pinv gives (0, 2000). With the rear
    # corner at its limit, the front's F1 minimises a^2 (F1 + 1000 - 2000)^2 + b^2 (-3 F1 + 3000 - 6000)^2:
    # F1 = 1000 (a^2 - 9 b^2) / (a^2 + 9 b^2), -800 N with a = b = 1 (forces), 895.08 N with a = 1/M, b = 1/Iyy
    # (accelerations; M = 5000 kg, Iyy = 63 750 kg m^2). Both keep the rear at its limit (the gradient there < 0).
    bus = _bus("half_bus")
    t = corner_to_modal_map(bus)
    q = np.array([2000.0, 6000.0])
    assert np.allclose(np.linalg.pinv(t) @ q, [0.0, 2000.0])
    assert np.allclose(BoxDistribution(t, 1000.0)(q), [-800.0, 1000.0], rtol=0, atol=1e-9)
    a2, b2 = 1 / bus.mass_kg**2, 1 / bus.pitch_inertia_kg_m2**2
    assert (bus.mass_kg, bus.pitch_inertia_kg_m2) == (5000.0, 63750.0)
    front = 1000 * (a2 - 9 * b2) / (a2 + 9 * b2)
    assert abs(front - 895.082) < 0.001
    weighted = BoxDistribution(t, 1000.0, [1 / bus.mass_kg, 1 / bus.pitch_inertia_kg_m2])
    assert np.allclose(weighted(q), [front, 1000.0], rtol=0, atol=1e-9)
    controller = coupled.make_coupled("modal_skyhook", bus, 1e-3, {"saturation": "accelerations"}, 1000.0)
    assert np.allclose(controller.box(q), [front, 1000.0], rtol=0, atol=1e-9)


@pytest.mark.parametrize("vehicle,overrides,weighted", [
    ("full_bus", (), False), ("full_bus", ("bus.cg_x_m=-0.5", "bus.cg_y_m=0.2"), False),
    ("full_bus", ("bus.cg_x_m=-0.5", "bus.cg_y_m=0.2"), True), ("half_bus", ("bus.cg_x_m=0.7",), True)])
def test_against_scipy_least_squares_and_least_norm(vehicle, overrides, weighted):
    bus = _bus(vehicle, *overrides)
    t = corner_to_modal_map(bus)
    limit = 1000.0
    w = 1 / np.array([bus.mass_kg, bus.pitch_inertia_kg_m2, bus.roll_inertia_kg_m2][: t.shape[0]]) if weighted \
        else np.ones(t.shape[0])
    box = BoxDistribution(t, limit, w if weighted else None)
    rng = np.random.default_rng(7)
    levers = np.abs(t).sum(axis=1) * limit  # each mode's reach: draws of up to 2x it saturate often
    saturated = 0
    for draw in range(60):  # half within reach (ties of zero residual: the least norm decides), half beyond
        q = rng.uniform(-1, 1, size=t.shape[0]) * levers * (0.7 if draw % 2 else 2.0)
        force = box(q)
        assert np.abs(force).max() <= limit
        reference = optimize.lsq_linear(w[:, None] * t, w * q, bounds=(-limit, limit), method="bvls", tol=1e-14)
        best = float(np.square(w * (t @ reference.x - q)).sum())
        ours = float(np.square(w * (t @ force - q)).sum())
        assert ours <= best * (1 + 1e-9) + 1e-12 * float(np.square(w * q).sum())
        saturated += np.abs(np.linalg.pinv(t) @ q).max() > limit
        # Least norm among the minimisers: they all give the same T F (the residual is strictly convex in
        # T F), i.e. F = pinv(T) T F + s n along T's null space n (the warp; none on the half bus), s in the
        # interval the box leaves: the least norm is the s of that interval nearest 0.
        particular = np.linalg.pinv(t) @ (t @ force)
        if t.shape[0] == t.shape[1]:
            assert np.allclose(force, particular, rtol=0, atol=1e-9 * limit)
            continue
        n = np.linalg.svd(t)[2][-1]
        ends = np.sort(np.stack([(-limit - particular) / n, (limit - particular) / n]), axis=0)
        low, high = ends[0].max(), ends[1].min()
        assert low <= high + 1e-9
        assert np.allclose(force, particular + np.clip(0.0, low, high) * n, rtol=0, atol=1e-9 * limit)
    assert saturated >= 30


def test_modal_skyhook_redistributes_only_when_asked():
    bus = _bus()
    observation = {"heave_velocity": 0.1, "pitch_rate": -0.02, "roll_rate": 0.05, "roll": 0.0}
    plain = coupled.make_coupled("modal_skyhook", bus, 1e-3, {}, 1000.0)
    spread = coupled.make_coupled("modal_skyhook", bus, 1e-3, {"saturation": "forces"}, 1000.0)
    q = plain.modal_forces(observation)
    assert np.array_equal(plain(observation), np.clip(plain.distribution @ q, -1000, 1000))
    assert np.array_equal(spread(observation), BoxDistribution(corner_to_modal_map(bus), 1000.0)(q))
    assert not np.allclose(plain(observation), spread(observation))  # this case saturates


def test_redistribution_changes_nothing_when_no_corner_saturates_and_acts_when_one_does():
    def trace(*overrides):
        config = load_config(None, ["run.vehicle=full_bus", "simulation.duration_s=1.0", *overrides])
        # The Python loop both times: the box modes run there only, and the compiled episode the default takes
        # agrees with it to rounding (a linear law's sums in another order), not bit for bit.
        return run_fast_bus_episode(config, "roll_skyhook", "kerb", seed=0, compiled=False).trace.to_array()

    on = "controllers.roll_skyhook.saturation=accelerations"
    assert np.array_equal(trace(), trace(on))  # 20 kN: the kerb's 3.5 kN peak never saturates
    low = "actuator.force_limit_n=1000.0"
    assert not np.array_equal(trace(low), trace(low, on))


def test_a_bad_value_is_one_line(tmp_path, capsys):
    assert run.main(["--vehicle", "full_bus", "--ctrl", "modal_skyhook", "--road", "pothole", "--duration", "0.1",
                     "--set", "controllers.modal_skyhook.saturation=spread", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and \
        "controllers.modal_skyhook.saturation: 'spread' must be one of clip, forces, accelerations" in err
