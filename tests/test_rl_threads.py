"""A policy call of a few rows runs on one torch thread: the same forces as torch's own threads, the count restored."""

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="the rl controller needs torch")

from controllers.rl import DEFAULT_WEIGHTS, PolicyRunner, load_policy  # noqa: E402
from sim.suite.tasks import OBSERVATIONS  # noqa: E402


@pytest.mark.parametrize("threads", [2, 4])
def test_few_rows_on_one_thread_give_the_same_forces(threads):
    """The shipped policy on 1-16 rows of random frames: bit for bit the network under ``threads`` threads."""
    network, data = load_policy(DEFAULT_WEIGHTS, OBSERVATIONS)
    runner = PolicyRunner(network, data, 1e-3, DEFAULT_WEIGHTS)
    random = np.random.default_rng(1)
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        for rows in (1, 2, 4, 8, 16, 17):
            inputs = torch.from_numpy(random.standard_normal((rows, network[0].in_features)) * 3.0)
            with torch.no_grad():
                reference = network(inputs).numpy()
            np.testing.assert_array_equal(runner.evaluate(inputs), reference)
            assert torch.get_num_threads() == threads
    finally:
        torch.set_num_threads(before)
