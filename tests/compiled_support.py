"""What the compiled-loop tests share: a batch run through the compiled loop (checked) and the Python loop."""

from __future__ import annotations

from sim.batch import compiled_loop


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
