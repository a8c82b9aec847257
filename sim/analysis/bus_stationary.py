"""Exact stationary RMS of each seat's vertical acceleration on the two-track ISO 8608 road.

From the linear equations of ``sim.analysis.bus_reference`` (written without MuJoCo),
M q'' + C q' + K q = K_W W + C_W W' (passive: F = 0; decoupled skyhook adds
c_sky to the damping of every body point, ``corner_responses``), each corner's road W_c gives
q(jw) = (K - w^2 M + jw C)^-1 (K_W + jw C_W) W(jw), and a seat at (x_s, y_s) from
the centre of mass has the acceleration -w^2 (Z - x_s theta + y_s phi).

The road (``sim.roads.two_track``): the lines n_k = k / L, crossed at speed v, are
sinusoids of w_k = 2 pi n_k v, of mean square Gd(n_k) / L on each track; the front
wheels meet each track's line with its phase, the rear ones wheelbase / v later
(the factor exp(-j w_k d)), the right track's line has the phase of the left's
plus delta_k = s_k arccos(rho(n_k)). With h_L = H_fl + H_rl exp(-j w d) and
h_R = H_fr + H_rr exp(-j w d) a seat's mean square is

    generator (this seed's delta_k):  sum_k Gd(n_k) / L (|h_L|^2 + |h_R|^2 + 2 Re(h_L conj(h_R) exp(-j delta_k)))
    expected (over the signs s_k):    sum_k Gd(n_k) / L (|h_L|^2 + |h_R|^2 + 2 rho(n_k) Re(h_L conj(h_R)))

each exact over one period L / v of the road (the lines are orthogonal over it). The
Wk-weighted value multiplies by the digital Wk filter the metrics run at the trace's
rate (``sim.analysis.frequency.wk_gain``), so that it is the value of ``seat_<s>_wk_rms_m_s2``.
The half bus runs on the left track only (h_R = 0).

A finite episode starts at rest and drives its road once (a period of the road is the
distance driven plus the fade-in): its mean square falls short of the stationary one by
the start-up's share, which ``tests/test_bus_stationary.py`` bounds for a long run.
"""

from __future__ import annotations

import numpy as np

from sim.analysis import bus_reference
from sim.analysis import frequency as fr
from sim.roads.iso8608 import iso_psd_m3, road_length_m
from sim.roads.two_track import band_lines, coherence, line_phases


def corner_responses(params, frequency_hz, c_sky_n_s_m: float = 0.0) -> np.ndarray:
    """q per unit road height under each corner: shape (frequencies, coordinates, corners), complex.

    ``c_sky_n_s_m`` > 0 closes the decoupled skyhook loop, F_c = -c_sky Y1_c' at every corner
    (continuous: the 1 kHz sampling is left out), a damper from each body point to the sky.
    """
    eq = bus_reference.equations(params)
    damping = eq.damping.copy()
    nb = eq.body_coordinates
    for i in range(len(eq.corners)):
        lever = eq.force_input[:, i]          # where F_c acts: +1 Z, -x theta, +y phi, -1 on the wheel
        body = lever.copy()
        body[nb:] = 0.0                       # Y1_c' = Z' - x theta' + y phi'
        damping += c_sky_n_s_m * np.outer(lever, body)
    out = []
    for omega in 2.0 * np.pi * np.asarray(frequency_hz, dtype=float):
        dynamic = eq.stiffness - omega**2 * eq.mass + 1j * omega * damping
        out.append(np.linalg.solve(dynamic, eq.road_stiffness + 1j * omega * eq.road_damping))
    return np.array(out)


def exact_seat_rms(config, seed: int | None = None, controller: str = "passive") -> dict[str, dict[str, float]]:
    """{seat: {"rms_m_s2", "wk_rms_m_s2", "expected_rms_m_s2", "expected_wk_rms_m_s2"}} (module text).

    Args:
        config: the run's config (``run.vehicle`` a bus; ``roads.iso``, ``bus.seats``).
        seed: the road's seed (default ``run.seed``): the generator values are that road's.
        controller: ``passive`` or ``skyhook`` (decoupled, ``controllers.skyhook.c_sky``; unlimited force).
    """
    if controller not in ("passive", "skyhook"):
        raise ValueError(f"controller {controller!r}: the exact values are for passive and skyhook")
    c_sky = float(config.controllers["skyhook"]["c_sky"]) if controller == "skyhook" else 0.0
    from sim.analysis.seats import seat_positions_m
    from sim.suite.bus_tasks import bus_parameters

    params = bus_parameters(config)
    road = config.roads.iso
    length = road_length_m(road.speed_m_s, config.simulation.duration_s, road.fade_in_m, road.n_min_cycles_m,
                           road.length_m)
    n = band_lines((road.n_min_cycles_m, road.n_max_cycles_m), length)
    separation = road.coherence_separation_m if road.coherence_separation_m is not None else params.track_m
    rho = coherence(n, road.coherence_model, separation, road.waviness)
    left, right = line_phases(np.random.RandomState(config.run.seed if seed is None else seed), rho)
    delta = right - left
    weight = iso_psd_m3(n, road.road_class, road.waviness) / length
    f = n * road.speed_m_s
    omega = 2.0 * np.pi * f
    h = corner_responses(params, f, c_sky)
    corners = list(bus_parameters(config).corners)
    late = np.exp(-1j * omega * params.wheelbase_m / road.speed_m_s)
    wk = fr.wk_gain(f, 1.0 / config.simulation.control_period_s) ** 2
    full = params.vehicle == "full_bus"
    out = {}
    for seat, (x, y) in seat_positions_m(config).items():
        row = np.zeros(h.shape[1])
        row[0], row[1] = 1.0, -x
        if full:
            row[2] = y
        g = -(omega**2)[:, None] * np.einsum("j,fjc->fc", row, h)  # seat acceleration per corner road
        h_left = g[:, corners.index("fl")] + g[:, corners.index("rl")] * late
        h_right = (g[:, corners.index("fr")] + g[:, corners.index("rr")] * late) if full else np.zeros_like(h_left)
        base = np.abs(h_left) ** 2 + np.abs(h_right) ** 2
        cross = h_left * np.conj(h_right)
        generator = weight * (base + 2.0 * np.real(cross * np.exp(-1j * delta)))
        expected = weight * (base + 2.0 * rho * np.real(cross))
        out[seat] = {"rms_m_s2": float(np.sqrt(generator.sum())), "wk_rms_m_s2": float(np.sqrt((generator * wk).sum())),
                     "expected_rms_m_s2": float(np.sqrt(expected.sum())),
                     "expected_wk_rms_m_s2": float(np.sqrt((expected * wk).sum()))}
    return out
