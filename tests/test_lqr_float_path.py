"""The LQR's float path (one bus, a bus's corners) against its numpy path, bit for bit, and the cached designs."""

import numpy as np
import pytest

from controllers.hinf import H2
from controllers.lqr import LQR, LQRParams
from controllers.preview_lqr import PreviewLQR
from controllers.robust_design import RobustParams

KEYS = ("suspension_deflection", "suspension_velocity", "body_acceleration", "body_velocity",
        "wheel_acceleration", "wheel_velocity")
SCALES = (0.05, 0.5, 20.0, 0.5, 200.0, 2.0)  # magnitudes of a hard step response


def _observations(steps: int, buses: int, seed: int = 0) -> list[np.ndarray]:
    """Random observations, one (6, buses) array per step."""
    random = np.random.default_rng(seed)
    return [np.array(SCALES)[:, None] * random.standard_normal((6, buses)) for _ in range(steps)]


@pytest.mark.parametrize("kind", [LQR, PreviewLQR])
@pytest.mark.parametrize("buses", [1, 4])
@pytest.mark.parametrize("limit", [None, 3000.0])
def test_float_path_is_the_numpy_path_bit_for_bit(kind, buses, limit):
    """0-d values (one bus) or (n,) arrays (corners) take the float path; (1, n) arrays take numpy's:
    the same forces and tyre estimates to the last bit, over 200 calls (the clip active half the time)."""
    floats, arrays = kind(LQRParams(), 1e-3, limit), kind(LQRParams(), 1e-3, limit)
    for values in _observations(200, buses):
        fast = {key: (v[0] if buses == 1 else v) for key, v in zip(KEYS, values)}
        if buses == 1:
            fast = {key: np.array(v) for key, v in fast.items()}  # 0-d, as the quarter bus's reader gives
        slow = {key: v[None, :] for key, v in zip(KEYS, values)}  # 2-d: never the float path
        force, reference = floats(fast), arrays(slow)
        assert (type(force) is float) == (buses == 1)
        np.testing.assert_array_equal(np.ravel(force), np.ravel(reference), strict=False)
        assert np.array_equal(np.ravel(floats.tyre_deflection_estimate), np.ravel(arrays.tyre_deflection_estimate))
    if limit is not None:
        assert np.abs(np.ravel(reference)).max() == limit  # the clip was exercised


def test_a_subclass_estimate_is_called():
    """A subclass that changes ``state_estimate`` keeps it: the float path does not go around it."""
    class Halved(LQR):
        def state_estimate(self, observation):
            return tuple(0.5 * np.asarray(x) for x in super().state_estimate(observation))

    values = _observations(1, 1)[0]
    observation = {key: np.array(v[0]) for key, v in zip(KEYS, values)}
    full, halved = LQR(LQRParams(), 1e-3)(observation), Halved(LQRParams(), 1e-3)(observation)
    assert halved == pytest.approx(0.5 * full, rel=1e-12) and halved != full


def test_cached_designs_are_each_controllers_own():
    """The second controller of the same parameters gets the same gain, and changing one's gain or
    matrices changes neither the other's nor the cache."""
    first, second = LQR(LQRParams(), 1e-3), LQR(LQRParams(), 1e-3)
    np.testing.assert_array_equal(first.gain, second.gain)
    first.gain[0] = 0.0
    assert second.gain[0] != 0.0 and LQR(LQRParams(), 1e-3).gain[0] != 0.0
    assert LQR(LQRParams(tyre_ref_m=0.01), 1e-3).gain[2] != second.gain[2]  # keyed on the parameters
    robust = H2(RobustParams(), 1e-3)
    original = robust._a.copy()
    robust._a[0, 0] += 1.0
    np.testing.assert_array_equal(H2(RobustParams(), 1e-3)._a, original)


@pytest.mark.parametrize("limit", [None, 2000.0])
def test_robust_one_bus_path_is_the_numpy_law_bit_for_bit(limit):
    """One bus's float path against the numpy law it replaced (still the path of 0-d values it cannot
    read as floats: here the same numbers as object arrays), 300 calls, force and state to the last bit."""
    fast, reference = H2(RobustParams(), 1e-3, limit), H2(RobustParams(), 1e-3, limit)
    forces = []
    for values in _observations(300, 1, seed=2):
        observation = {key: np.array(v[0]) for key, v in zip(KEYS, values)}
        force = fast(observation)
        assert type(force) is float
        assert force == reference({key: np.array(v[0], dtype=object) for key, v in zip(KEYS, values)})
        forces.append(force)
    np.testing.assert_array_equal(fast._state, reference._state)
    if limit is not None:
        assert max(abs(f) for f in forces) == limit
