"""The preview LQR's feed-forward at every corner of a bus on the 1 kHz loop, each rear wheel's scan as
``preview.rear`` gives it (``sim.suite.preview``): its own sensor, the front wheel's record, or both fused.

On a line of angular frequency w the track's road at its front wheel is W = e^(jwt); station s meets it
D_s = (x_front - x_s) / v later, weight g_s = e^(-jw D_s) (``sim.analysis.frequency.track_weights``). With
q = e^(jwT) and the scan of N + 1 samples taken at step k - o, its sample i is g q^(k - o + i) e^0 (times e^(jwTk)
dropped below), and the controller re-registers a scan of age a to now, reading sample min(j + a, N) as the road j
periods ahead (``controllers.preview_lqr.scan_rates``). The sources of a corner's scan, as (weight, o, a):

    own sensor, d = round(delay / T):          (g_s,      d,           d)
    front's record (rear: wheelbase or both):  (g_front,  max(m, d),   max(d - m, 0)),   m = round(L / (v T))

(the front's latest delivered scan taken at least m periods ago: it exists m >= d periods late, else d). The
record's sample j is the front road at T(k - m + j), the rear road at T(k + j) + e with e = L / v - m T the
rounding's residual (|e| <= T / 2: 1.7e-13 s at 20 m/s for the 6-m bus, m = 300; up to 0.5 ms where L / (v T)
is a half-integer): the rear corner previews its road e late-or-early, which enters here as its record's weight
q^(-m) instead of its own road's e^(-jw L / v). That is exact on the sampled loop: the scan's samples are point
values of the front road, one period apart. ``both`` fuses the two parts as ``RoadPreview._fused`` does (both
re-registered, averaged where both reach, the one that reaches where the other does not, beyond both the farther
end held): fixed index sets, so linear and time-invariant without noise and dropouts, and exact here too.

F_ff = -sum_j Kf_j (s_(j+1) - s_j) / T on the corner's scan s (age 0 after re-registering), Kf of N samples.
"""

from __future__ import annotations

import numpy as np

REARS = ("own", "wheelbase", "both")


def rear_lag(wheelbase_m: float, speed_m_s: float, period_s: float) -> int:
    """m = round(wheelbase / (v T)): how many periods old a front scan is when a rear wheel reads it."""
    return round(wheelbase_m / (speed_m_s * period_s))


class BusFeedforward:
    """Every corner's F_ff per m of its track's road at the front wheel (module text).

    Args:
        controller: the built ``controllers.preview_lqr.PreviewLQR`` every corner runs.
        vehicle: the ``models.vehicle.Vehicle`` (its stations' names and places).
        samples: N, the scan's samples ahead (> 0).
        delay_periods: d.
        rear: ``preview.rear``: own | wheelbase | both.
        lag: m (``rear_lag``), read only when ``rear`` is not own.
    """

    def __init__(self, controller, vehicle, samples: int, delay_periods: int, rear: str, lag: int):
        if rear not in REARS:
            raise ValueError(f"rear {rear!r}: choose one of {', '.join(REARS)}")
        self.controller, self.samples, self.delay, self.rear, self.lag = controller, int(samples), int(delay_periods), rear, int(lag)
        names = [s.name for s in vehicle.stations]
        # rear station index -> its track's front station index, as sim.suite.preview.for_bus pairs them
        self.fronts = {i: names.index("f" + n[1:]) for i, n in enumerate(names) if n.startswith("r")} \
            if rear != "own" else {}

    def forces(self, frequency_hz, weights) -> np.ndarray:
        """(K, stations) F_ff per m of the road at the track's front wheel, ``weights`` the track's (K, stations)
        ``track_weights`` (0 off the track)."""
        period = self.controller.control_period_s
        q = np.exp(2j * np.pi * np.atleast_1d(np.asarray(frequency_hz, dtype=float)) * period)
        gains = self.controller.preview_gains(self.samples)
        n, d, m = self.samples, self.delay, self.lag
        out = np.zeros(weights.shape, dtype=complex)
        for i in range(weights.shape[1]):
            own = (weights[:, i], d, d)
            if i not in self.fronts:
                parts = [own]
            else:
                record = (weights[:, self.fronts[i]], max(m, d), max(d - m, 0))
                parts = [record, own] if self.rear == "both" else [record]
            scan = _fused(q, n, parts)
            out[:, i] = -(np.diff(scan, axis=1) / period) @ gains
        return out


def _aligned(q, n: int, part):
    """(K, N + 1) the part's scan re-registered to now, and which of its samples it reaches (module text)."""
    weight, taken, age = part
    index = np.arange(n + 1)
    read = np.minimum(index + age, n)
    return weight[:, None] * q[:, None] ** (read - taken)[None, :], index + age <= n


def _fused(q, n: int, parts) -> np.ndarray:
    """A corner's scan from one part, or two fused as ``sim.suite.preview.RoadPreview._fused`` fuses them."""
    if len(parts) == 1:
        return _aligned(q, n, parts[0])[0]
    (a, va), (b, vb) = (_aligned(q, n, p) for p in parts)
    farther = a if parts[0][2] <= parts[1][2] else b
    return np.where(va & vb, 0.5 * (a + b), np.where(va, a, np.where(vb, b, farther)))
