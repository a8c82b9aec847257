"""``python -m sim.benchmark --vehicle V``'s three-models table: the quarter, half and full bus on the same road.

Each row the exact Wk RMS of one controller on one ISO road: the quarter bus's (``sim.analysis.stationary``) and
the half and full bus's seats (``sim.analysis.stationary_sampled``, expected over the right track's phases), all
seed-free, the 1 kHz sampled loop, unlimited force (``sim.benchmark.tables.unlimited``).
"""

from __future__ import annotations

import math

from sim.analysis.report import pipe_table
from sim.benchmark.tables import UNSTABLE, exact_metrics, not_linear, percent_change, unlimited, worst_seats


def expected_seats(config, name: str) -> tuple[dict[str, float] | None, str]:
    """({seat: exact Wk RMS expected over the right track's phases} of ``name`` on the bus of ``config``, unlimited
    force; ``exact_metrics``' mark): the 1 kHz sampled loop's, seed-free; (None, ``UNSTABLE``) where it is."""
    metrics, mark = exact_metrics(unlimited(config), None, name, "expected")
    return (None if metrics is None else {s.name: metrics[f"seat_{s.name}_wk_rms_m_s2"] for s in config.bus.seats}), mark


def models_row(label: str, name: str, quarter_config, half_config, full_config) -> list[str]:
    """One road and controller: the exact Wk RMS of the quarter bus, the half bus's and the full bus's seats.

    Seed-free, unlimited force, the 1 kHz sampled loop the runs are: the quarter bus's value does not depend on
    the phases (``sim.analysis.stationary``); the buses' are the expected values over the right track's phases
    (``exact_metrics``' "expected": ``exact_bus_sampled``, or the continuous loop's marked ``CONTINUOUS``). A
    whole-vehicle controller has no quarter bus ("-"): on one station it is a decoupled law of its own row.
    """
    from controllers.coupled import is_coupled
    from sim.analysis import stationary
    from sim.analysis.frequency import UnstableLoopError

    note = not_linear(quarter_config, name)
    if note:
        return [label, name, note, *[""] * 8]
    quarter_wk, quarter_cell = None, "-"
    try:
        if not is_coupled(name):
            quarter_wk = stationary.exact_for_config(unlimited(quarter_config), name)["generator"]["wk_rms_body_acc_m_s2"]
            quarter_cell = f"{quarter_wk:.3f}"
    except UnstableLoopError:
        quarter_cell = UNSTABLE
    cells, worst = [label, name, quarter_cell], {}
    versus = lambda top: "-" if quarter_wk is None else percent_change(quarter_wk, top)  # noqa: E731
    for vehicle, config in (("half", half_config), ("full", full_config)):
        seats, mark = ({}, "") if config is None else expected_seats(config, name)
        if not seats:
            cells += [mark or "-", *["" if mark else "-"] * (2 if vehicle == "half" else 4)]
            continue
        worst[vehicle] = top = max(seats.values())
        everyone = math.sqrt(sum(v * v for v in seats.values()) / len(seats))
        cells += [f"{' = '.join(worst_seats({f'seat_{k}_wk_rms_m_s2': v for k, v in seats.items()}, list(seats)))} "
                  f"{top:.3f}{mark}", f"{everyone:.3f}", versus(top)]
        if vehicle == "full":
            cells += [versus(everyone), percent_change(worst["half"], top) if "half" in worst else "-"]
    return cells


def models_table(rows) -> list[str]:
    header = ["scenario", "controller", "quarter bus", "half bus: worst seat", "all seats", "quarter vs worst",
              "full bus: worst seat", "all seats", "quarter vs worst", "quarter vs all", "half vs full, worst"]
    return ["ISO roads, the three models on the same road, exact (seed-free, the 1 kHz sampled loop, unlimited "
            "force): the quarter bus's Wk RMS (sim.analysis.stationary), the half bus's and the full bus's seats "
            "(sim.analysis.stationary_sampled, expected over the right track's phases; a value marked '(continuous)': "
            "the continuous loop's, sim.analysis.stationary), m/s2; 'all seats': the RMS over the seats; "
            "'vs': one / the other - 1 (negative: the first understates the vibration); '-' under the quarter bus: "
            "a whole-vehicle controller (on one station a decoupled law of its own row).", "", *pipe_table(header, rows, 2)]
