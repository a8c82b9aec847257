"""sim.batch.metrics: every copy's metrics equal sim.analysis.metrics.compute's, bit for bit."""

import numpy as np
import pytest

from sim.analysis import metrics
from sim.batch.metrics import compute_rows
from sim.suite.trace import Trace


def _rows(steps, copies, seed):
    """Random traces, with the cases the metrics branch on: settled at once, still outside at the
    end, settled in between, the tyre in flight once and several times."""
    rng = np.random.default_rng(seed)
    t = np.arange(steps) * 1e-3
    W, W_dot = 0.05 * (t > 0.01), rng.normal(0, 0.1, steps)
    Y1, Y1_dot, Y2, Y2_dot, F, body_acc = (rng.normal(0, scale, (copies, steps))
                                           for scale in (0.02, 0.2, 0.02, 0.3, 3000.0, 5.0))
    Y1[0] = Y2[0]  # never outside the band: settles at t = 0
    if steps > 3:
        Y1[1, : steps // 2] += 0.05
        Y1[1, steps // 2:] = Y2[1, steps // 2:]  # settles half way
    Y2[2] += 1.0  # the wheel far above the road: the tyre would pull, in flight at every row
    Y2[3, ::3] += 1.0  # many flights
    return t, W, W_dot, Y1, Y1_dot, Y2, Y2_dot, F, body_acc


@pytest.mark.parametrize("steps", [1, 2, 7, 1500])
def test_each_copy_equals_compute_bit_for_bit(steps):
    copies = 5
    t, W, W_dot, *per_copy = _rows(steps, copies, seed=steps)
    k2 = np.linspace(8e5, 1.2e6, copies)
    c2 = np.linspace(1e3, 3e3, copies)
    static = np.linspace(9e4, 1.1e5, copies)
    batched = compute_rows(t, W, W_dot, *per_copy, 0.05, k2, c2, static)
    for i in range(copies):
        trace = Trace(t, W, W_dot, *(column[i].copy() for column in per_copy))
        alone = metrics.compute(trace, 0.05, float(k2[i]), float(c2[i]), float(static[i]))
        assert batched[i].keys() == alone.keys() == metrics.METRICS.keys()
        for name, value in alone.items():
            assert batched[i][name] == value or (value != value and batched[i][name] != batched[i][name]), name
    if steps == 1500:  # the cases _rows sets up did occur
        assert batched[0]["settling_time_s"] == 0.0 and batched[4]["settling_time_s"] is None
        assert 0 < batched[1]["settling_time_s"] < t[-1]
        assert batched[2]["airborne_count"] == 1 and batched[3]["airborne_count"] > 100


def test_bad_input_is_refused_as_compute_refuses_it():
    t, W, W_dot, *per_copy = _rows(4, 5, seed=0)
    with pytest.raises(ValueError, match="road_height_m must be > 0"):
        compute_rows(t, W, W_dot, *per_copy, 0.0, [1.0] * 5, [1.0] * 5, [1.0] * 5)
    with pytest.raises(ValueError, match="trace has no rows"):
        compute_rows(t[:0], W[:0], W_dot[:0], *(c[:, :0] for c in per_copy), 0.05, [1.0] * 5, [1.0] * 5, [1.0] * 5)
