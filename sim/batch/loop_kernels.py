"""The per-step bookkeeping of the quarter bus's batched loop (``sim.batch.heave_copies``) compiled with numba.

Between the controller call and ``mj_step`` the loop checks, clips, applies and
records N forces and records N states: a dozen small numpy calls per step, a
quarter of the loop's time beside ``mj_step`` at 256 copies. These loops do the
same element-wise operations (comparisons, copies, min/max of the force limit:
no arithmetic that rounds), so the results are bit for bit those of the numpy
code they replace. Compiled on first use and cached beside this file (``controllers.numba_cache``).
"""

from __future__ import annotations

from controllers.numba_cache import cached_njit

# A copy whose displacement (m) or velocity (m/s) leaves this bound is diverging. Well below
# MuJoCo's own 1e10, past which it resets the whole model, and far beyond any real bus.
DIVERGED_LIMIT = 1e6
# A force beyond this is a diverging controller (MuJoCo zeroes every control past 1e10 N).
DIVERGED_FORCE_N = 1e9


@cached_njit
def clip(value, limit):  # pragma: no cover - compiled
    """``np.minimum(np.maximum(value, -limit), limit)`` of one number: NaN passes, and a NaN limit
    (no limit) bounds nothing, as the comparisons are then false."""
    if value < -limit:
        value = -limit
    if value > limit:
        value = limit
    return value


@cached_njit
def apply_and_record(force, running, all_running, force_limit, diverged_force, ctrl, force_adr, k, qpos, qvel,
                     body_adr, wheel_adr, force_rows, Y1_rows, Y1_dot_rows, Y2_rows, Y2_dot_rows):  # pragma: no cover
    """Marks copies whose |force| is not below ``diverged_force`` (NaN included) as stopped, zeroes
    the force of every stopped copy, clips to +-``force_limit`` (NaN: no limit), writes the forces
    into ``ctrl`` and records column ``k`` of the force and state rows. Returns whether every copy
    still runs."""
    n = force.shape[0]
    for i in range(n):
        if not abs(force[i]) < diverged_force:
            running[i] = False
            all_running = False
    for i in range(n):
        f = force[i]
        if not all_running and not running[i]:
            f = 0.0
        f = clip(f, force_limit)
        force[i] = f
        ctrl[force_adr[i]] = f
        force_rows[i, k] = f
        Y1_rows[i, k] = qpos[body_adr[i]]
        Y1_dot_rows[i, k] = qvel[body_adr[i]]
        Y2_rows[i, k] = qpos[wheel_adr[i]]
        Y2_dot_rows[i, k] = qvel[wheel_adr[i]]
    return all_running


@cached_njit
def bounded(qpos, qvel, limit):  # pragma: no cover - compiled
    """Whether every |qpos| and |qvel| is below ``limit`` (NaN is not)."""
    for x in qpos:
        if not abs(x) < limit:
            return False
    for x in qvel:
        if not abs(x) < limit:
            return False
    return True


@cached_njit
def freeze_diverged(qpos, qvel, body_adr, wheel_adr, running, all_running, limit):  # pragma: no cover
    """Puts every copy whose body or wheel state left (-limit, limit) (NaN included) back at rest, for
    good, and keeps every stopped copy there; returns whether every copy still runs. The plates
    follow the road, so a bound on the whole state is every copy's (the quick check first)."""
    if all_running and bounded(qpos, qvel, limit):
        return True
    n = running.shape[0]
    every = True
    for i in range(n):
        b, w = body_adr[i], wheel_adr[i]
        if not (abs(qpos[b]) < limit and abs(qpos[w]) < limit and abs(qvel[b]) < limit and abs(qvel[w]) < limit):
            running[i] = False
        if not running[i]:
            qpos[b] = 0.0
            qpos[w] = 0.0
            qvel[b] = 0.0
            qvel[w] = 0.0
            every = False
    return every
