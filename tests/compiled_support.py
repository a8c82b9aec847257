"""What the compiled-loop tests share: a batch run through the compiled loop (checked) and the Python loop, and the
comparison of two runs' traces and metrics to a tolerance (rounding: another order of the same sums)."""

from __future__ import annotations

import numpy as np
import pytest

from sim.batch import compiled_loop

TOLERANCE = 1e-12  # relative: of each trace column's peak, of each metric


def compiled_and_python(monkeypatch, vehicle: str, run):
    """(``run(True)``, ``run(False)``): the batch of ``vehicle`` run compiled, checked to have gone through
    its compiled loop (the quarter bus's ``run_heave``, the bus's ``run_body``), and through the Python loop."""
    loop = "run_heave" if vehicle == "quarter_bus" else "run_body"
    ran = []
    real = getattr(compiled_loop, loop)
    monkeypatch.setattr(compiled_loop, loop, lambda *args: ran.append(1) or real(*args))
    compiled = run(True)
    assert ran == [1]  # the compiled loop ran, not the Python one
    return compiled, run(False)


def column_error(a, b) -> float:
    """Largest difference of each trace column (``a`` against ``b``), relative to that column's largest value in ``b``."""
    a, b = a.to_array(), b.to_array()
    assert a.shape == b.shape
    scale = np.abs(b).max(axis=0)
    scale[scale == 0] = 1.0
    return float((np.abs(a - b) / scale).max())


def assert_close(results, references, tolerance=TOLERANCE):
    """Each result has its reference's status and message, its trace within ``tolerance`` of each column's peak
    (``column_error``), the same metrics to ``tolerance`` relative (None and NaN where the reference has them)."""
    for a, b in zip(results, references, strict=True):
        assert (a.status, a.message) == (b.status, b.message)
        assert column_error(a.trace, b.trace) <= tolerance
        assert list(a.metrics) == list(b.metrics)
        for name, value in b.metrics.items():
            if value is None or value != value:
                assert a.metrics[name] is None if value is None else a.metrics[name] != a.metrics[name], name
            else:
                assert a.metrics[name] == pytest.approx(value, rel=tolerance, abs=1e-300), name
