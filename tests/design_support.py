"""What several tests of sim.design studies share."""


def use_small_lq_sweep(patcher) -> None:
    """sim.design's LQ sweep (every design study writes lq_front.csv: 10 x 6 x 8 references, the bus's full_lqr
    designs each a large Riccati solve, most of a bus study's CPU) cut to 3 x 2 x 3 within the same ranges, for the
    tests of a study that are not about that line: its own are tests/test_design_lq.py and
    tests/test_design_bus_lq_front.py (the whole sweep too), and docs/checks runs every shipped study whole."""
    import numpy as np

    from sim.design import lq

    patcher.setattr(lq, "TRAVEL_REFS_M", np.geomspace(3e-3, 0.3, 3))
    patcher.setattr(lq, "TYRE_REFS_M", np.geomspace(1e-3, 1e-2, 2))
    patcher.setattr(lq, "FORCE_REFS_N", np.geomspace(3e2, 3e4, 3))
