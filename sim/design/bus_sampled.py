"""A bus design's exact stationary statistics on the 1 kHz sampled loop the simulator runs, over the ideal band.

``sim.design.bus.BusContext.evaluate`` integrates the continuous loop; with ``sampled`` it comes here: the
same two-track road (the wheelbase delay, the coherence rho(n): the "expected" value) and the same Simpson
rule on ``sim.design.bus.POINTS`` log-spaced frequencies, but each track's response is the sampled loop's
(``sim.analysis.stationary_sampled.track_responses``: the plant held over each period, the controller's
own recurrence, exact at the samples) and the seats' Wk is the digital filter at the control rate (the
metrics' own, as the quarter bus's sampled values have it). A solve per frequency: about 3 times the
continuous form's cost.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import simpson

from sim.analysis import frequency as fr
from sim.analysis.stationary_sampled import corner_power, track_responses
from sim.design import exact as ex


def preview_values(context, plant, controller, range_m: float, roads, objectives,
                   rear: str = "own") -> list[dict[str, float]] | None:
    """``road_values`` of a built ``controllers.preview_lqr.PreviewLQR`` at every corner with a scan of ``range_m``:
    the feedback the LQR's form with its discrete gain, the feed-forward each corner's
    ``sim.analysis.preview.ahead_force`` on its own road (``rear`` own), N = round(range / (v T)) samples on each
    road, the scan's delay d periods off (as ``sim.design.preview``); with ``rear`` wheelbase or both the rear
    corners read the front's record, m = round(wheelbase / (v T)) periods old (``sim.analysis.preview_bus``);
    None when the loop is unstable."""
    from sim.analysis.frequency_forms import lqr_form
    from sim.analysis.preview import ahead_force
    from sim.analysis.preview_bus import BusFeedforward, rear_lag
    from sim.design.preview import road_samples

    law = fr.decoupled_law([lqr_form(controller, sampled=True)] * len(plant.vehicle.stations), plant.vehicle)
    if not fr.sampled_loop_stable(plant, law):
        return None
    period = controller.control_period_s
    delay = round(context.config.preview.delay_s / period)
    out = []
    for road in roads:
        samples = road_samples(range_m, road.speed_m_s, period)
        used = max(samples - delay, 0)
        if rear != "own" and samples:
            lag = rear_lag(context.params.wheelbase_m, road.speed_m_s, period)
            ahead = BusFeedforward(controller, plant.vehicle, samples, delay, rear, lag)
        else:
            ahead = (lambda f, n=samples, m=used: ahead_force(controller, n, m, f)) if used else None
        out += road_values(context, plant, law, [road], objectives, ahead)
    return out


def road_values(context, plant, law, roads, objectives, ahead=None) -> list[dict[str, float]]:
    """[{objective: value, worst seat or corner (power: summed over the corners)} per road] of the sampled ``law``
    on ``plant`` (a ``BusContext`` design's), its loop already found stable; ``ahead``: a preview's force per m of
    a corner's own road (``sim.analysis.stationary_sampled.track_responses``)."""
    from sim.design.bus import CORNER_OUTPUTS, SEAT_OBJECTIVES

    seated = plant.with_seats(context.seats)
    stations = [s.name for s in plant.vehicle.stations]
    rate = 1.0 / plant.control_period_s
    out = []
    for road in roads:
        if road.band_cycles_m is None:
            raise ValueError("the bus is evaluated on band-limited roads only")
        grid = context.grid(road)
        frequency = grid.omega / (2.0 * np.pi)
        left, right = track_responses(seated, law, frequency, road.speed_m_s, ahead)
        wk2 = fr.wk_gain(frequency, rate) ** 2

        def moment(i, k, weight=1.0):  # E[y_i y_k] over the band, i and k (h_L, h_R) pairs
            same = np.real(i[0] * np.conj(k[0]) + i[1] * np.conj(k[1]))
            between = np.real(i[0] * np.conj(k[1]) + i[1] * np.conj(k[0]))
            return float(simpson((same + grid.rho * between) * weight * grid.weight, x=np.log(grid.n)))

        pair = lambda name: (left[name], right[name])  # noqa: E731
        column = lambda base, s: plant.vehicle.column(base, s)  # noqa: E731
        values = {}
        for objective in objectives:
            if objective in SEAT_OBJECTIVES:
                weight = wk2 if objective == "wk_rms_body_acc_m_s2" else 1.0
                squares = [moment(pair(f"seat_{seat}_acc"), pair(f"seat_{seat}_acc"), weight) for seat in context.seats]
            elif objective == ex.POWER:
                values[objective] = sum(corner_power(moment, pair(column("force", s)),
                                                     pair(column("suspension_travel", s)), grid.omega) for s in stations)
                continue
            else:
                squares = [moment(pair(column(CORNER_OUTPUTS[objective], s)), pair(column(CORNER_OUTPUTS[objective], s)))
                           / (context.static_load_n[s] ** 2 if objective == "rms_tyre_load_ratio" else 1.0)
                           for s in stations]
            values[objective] = float(np.sqrt(max(max(squares), 0.0)))
        out.append(values)
    return out

