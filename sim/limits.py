"""Bounds on every size a user can ask for: memory and time are estimated before any work,
and a request beyond a bound is refused with the estimate and the limit (``LimitError``, exit 2).

The estimates are deliberately simple and conservative (measured on the 2-core development
machine, under load): a physics step of an episode with its trace costs ``STEP_COST_S``,
a trace row ``ROW_BYTES`` (the float row and its CSV text), a run of a sweep
``SWEEP_RUN_BYTES`` while the sweep is expanded and held. They are there to turn a typo
(``--duration 1e9``) into one line instead of a MemoryError or a hang, not to plan a cluster.
"""

from __future__ import annotations

import math

from sim.errors import ConfigError

MEMORY_LIMIT_BYTES = 4 * 2**30          # what one command may hold
TIME_LIMIT_S = 6 * 3600.0               # what one command may run (simulation only)
SWEEP_TIME_LIMIT_S = 30 * 86400.0       # a sweep, on one core (it resumes, and runs on every core or a cluster)
STEP_COST_S = 100e-6                    # one physics step with the trace and a controller; docs/model.md measures 35-60 us quiet
ROW_BYTES = 600                         # one trace row: 9 float64 in memory and ~170 bytes of CSV, with peaks (tracemalloc)
SWEEP_RUN_BYTES = 40_000                # one run of an expanded sweep, its Config included (tracemalloc, robustness.yaml)
MAX_SWEEP_RUNS = 100_000                # ~4 GiB of expanded runs
MAX_BUMPS = 10_000                      # roads.bumps.count: each is a Python tuple entry scanned every step
MAX_ROAD_POINTS = 20_000_000            # ISO profile nodes (length / 1 cm grid): ~10 arrays of float64 each
# Peak bytes per profile node while the road is made (python bench/bench_road_memory.py, a 20 km
# road: quarter and half bus 194, full bus 282 with its second, coherent track)
ROAD_POINT_BYTES = 200
TWO_TRACK_POINT_BYTES = 290
MAX_CONFIG_BYTES = 1 << 20              # a config or sweep file (YAML): 1 MiB
MAX_CSV_BYTES = 64 << 20                # a CSV road profile: 64 MiB
MAX_NETWORK_NEURONS = 1_000             # nn: n_linear + n_nonlinear (RTRL costs grow with the cube)


class LimitError(ConfigError):
    """A request whose estimated memory or time is beyond a bound (bad input: exit code 2)."""


def format_bytes(count: float) -> str:
    if not math.isfinite(count):
        return "an unbounded amount"
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if count >= size:
            return f"{count / size:.3g} {unit}"
    return f"{count:.0f} bytes"


def format_seconds(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "for ever"
    for unit, size in (("years", 365.25 * 86400), ("days", 86400), ("h", 3600), ("min", 60)):
        if seconds >= size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.3g} s"


def check(what: str, memory_bytes: float, time_s: float, time_limit_s: float = TIME_LIMIT_S) -> None:
    """Refuses ``what`` when its estimated memory or time passes the limits.

    Raises:
        LimitError: one line with the estimate and the limit.
    """
    if not memory_bytes <= MEMORY_LIMIT_BYTES:
        raise LimitError(f"{what}: needs about {format_bytes(memory_bytes)} of memory; the limit is "
                         f"{format_bytes(MEMORY_LIMIT_BYTES)}")
    if not time_s <= time_limit_s:
        raise LimitError(f"{what}: would take about {format_seconds(time_s)}; the limit is "
                         f"{format_seconds(time_limit_s)}")


def episode_estimate(duration_s: float, timestep_s: float, control_period_s: float) -> tuple[float, float]:
    """(bytes, seconds) of one recorded episode."""
    steps = duration_s / timestep_s
    rows = duration_s / control_period_s
    return rows * ROW_BYTES, steps * STEP_COST_S


def check_episodes(simulation, count: int = 1, what: str | None = None, extra_steps_s: float = 0.0) -> None:
    """Refuses ``count`` episodes of ``simulation`` (a SimulationConfig) beyond the limits.

    Memory counts every episode's trace as held at once (``--ctrl all`` keeps them all).
    """
    memory, time_s = episode_estimate(simulation.duration_s + extra_steps_s, simulation.timestep_s,
                                      simulation.control_period_s)
    what = what or (f"{count:,} episode{'s' * (count != 1)} of {simulation.duration_s:g} s at a "
                    f"{simulation.timestep_s:g}-s time step")
    check(what, memory * count, time_s * count)


def check_count(what: str, count: float, limit: float, unit: str, memory_each: float = 0.0) -> None:
    """Refuses a count (bumps, runs, road points) beyond ``limit``."""
    if not (math.isfinite(count) and count <= limit):
        memory = f" (about {format_bytes(count * memory_each)} of memory)" if memory_each and math.isfinite(count) else ""
        raise LimitError(f"{what}: {count:,.0f} {unit}{memory}; the limit is {limit:,} {unit}")
