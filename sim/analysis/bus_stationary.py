"""Exact stationary RMS of each seat's vertical acceleration on the two-track ISO 8608 road.

From the linear equations of ``sim.analysis.reference`` (written without MuJoCo),
M q'' + C q' + K q = K_W W + C_W W' + B_F F, with a decoupled controller at every corner
(``decoupled_responses``: any with a linear form, ``sim.analysis.frequency.linear_form``, in
continuous time, the 1 kHz sampling left out; F_c = K(jw) y_c on the corner's observations, so
that F = G q), each corner's road W_c gives q(jw) = (K - w^2 M + jw C - B_F G)^-1 (K_W + jw C_W) W(jw), and a seat at (x_s, y_s) from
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

Each corner's suspension travel, dynamic tyre load and force (``exact_corner_rms``) are
summed the same way, from that output's response to each corner's road: the tyre load
k2 (W_c - Y2_c) + c2 (W_c' - Y2_c') holds the corner's own road directly.

A finite episode starts at rest and drives its road once (a period of the road is the
distance driven plus the fade-in): its mean square falls short of the stationary one by
the start-up's share, which ``tests/test_bus_stationary.py`` bounds for a long run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models.vehicle import from_bus
from sim.analysis import reference
from sim.analysis import frequency as fr
from sim.roads.iso8608 import iso_psd_m3, road_length_m
from sim.roads.two_track import band_lines, coherence, line_phases


# Each corner's observation (sim.suite.tasks.OBSERVATIONS) as (power of jw, body point or wheel or both):
# Y1_c the body point above the corner, Y2_c its wheel (the quarter bus's sensors, per corner).
_OBSERVATION_ROWS = {"suspension_deflection": (0, 1, -1), "suspension_velocity": (1, 1, -1),
                     "body_acceleration": (2, 1, 0), "body_velocity": (1, 1, 0),
                     "wheel_acceleration": (2, 0, 1), "wheel_velocity": (1, 0, 1)}


def decoupled_responses(params, frequency_hz, form=None) -> tuple[np.ndarray, np.ndarray]:
    """(h, g): q per unit road height under each corner, shape (frequencies, coordinates, corners), and
    each corner's force per unit q, shape (frequencies, corners, coordinates); complex.

    ``form`` (``sim.analysis.frequency.LinearController``, continuous; None: passive) is the controller
    at every corner, on that corner's observations: F_c = K(jw) y_c, K = D + C (jw - A)^-1 B, y_c
    the corner's observations of its body point Y1_c = Z - x_c theta + y_c phi and its wheel Y2_c.
    The closed loop is (K - w^2 M + jw C - B_F G) q = (K_W + jw C_W) W, G the corners' force rows.
    """
    eq = reference.equations(from_bus(params))
    nb, corners = eq.body_coordinates, len(eq.stations)
    points = np.zeros((corners, 2, len(eq.coordinates)))   # (corner, body point | wheel, coordinate)
    for i in range(corners):
        points[i, 0] = eq.force_input[:, i]
        points[i, 0, nb:] = 0.0
        points[i, 1, nb + i] = 1.0
    h_out, g_out = [], []
    for omega in 2.0 * np.pi * np.asarray(frequency_hz, dtype=float):
        jw = 1j * omega
        g = np.zeros((corners, len(eq.coordinates)), dtype=complex)
        if form is not None:
            gain = form.d.astype(complex)
            if len(form.a):
                gain = gain + form.c @ np.linalg.solve(jw * np.eye(len(form.a)) - form.a, form.b)
            for k, name in enumerate(form.inputs):
                power, body, wheel = _OBSERVATION_ROWS[name]
                g += gain[k] * jw**power * (body * points[:, 0] + wheel * points[:, 1])
        dynamic = eq.stiffness - omega**2 * eq.mass + 1j * omega * eq.damping - eq.force_input @ g
        h_out.append(np.linalg.solve(dynamic, eq.road_stiffness + 1j * omega * eq.road_damping))
        g_out.append(g)
    return np.array(h_out), np.array(g_out)


def corner_responses(params, frequency_hz, c_sky_n_s_m: float = 0.0) -> np.ndarray:
    """q per unit road height under each corner with decoupled skyhook F_c = -c_sky Y1_c' (0: passive)."""
    from sim.analysis.frequency import LinearController

    form = LinearController.static({"body_velocity": -c_sky_n_s_m}) if c_sky_n_s_m else None
    return decoupled_responses(params, frequency_hz, form)[0]


@dataclass(frozen=True)
class _Lines:
    """The road's lines as one run drives them (module text): what every exact value sums over."""

    omega: np.ndarray       # w_k = 2 pi n_k v, rad/s
    weight: np.ndarray      # Gd(n_k) / L: each track's mean square on the line, m^2
    rho: np.ndarray         # the coherence model's rho(n_k)
    delta: np.ndarray       # this seed's right-minus-left phase on the line
    late: np.ndarray        # exp(-j w_k wheelbase / v): the rear wheels' delay
    wk: np.ndarray          # |Wk|^2 of the digital filter at the trace's rate


def linear_controller(config, controller: str):
    """The continuous linear form of decoupled controller ``controller`` of ``config`` (NotLinearError if none)."""
    from sim.analysis import frequency
    from sim.suite.episode import build_controller

    return frequency.linear_form(build_controller(config, controller), sampled=False)


def _setup(config, seed, controller):
    from sim.suite.vehicles import bus_parameters

    form = linear_controller(config, controller)
    params = bus_parameters(config)
    road = config.roads.iso
    length = road_length_m(road.speed_m_s, config.simulation.duration_s, road.fade_in_m, road.n_min_cycles_m,
                           road.length_m)
    n = band_lines((road.n_min_cycles_m, road.n_max_cycles_m), length)
    separation = road.coherence_separation_m if road.coherence_separation_m is not None else params.track_m
    rho = coherence(n, road.coherence_model, separation, road.waviness)
    left, right = line_phases(np.random.RandomState(config.run.seed if seed is None else seed), rho)
    f = n * road.speed_m_s
    omega = 2.0 * np.pi * f
    lines = _Lines(omega, iso_psd_m3(n, road.road_class, road.waviness) / length, rho, right - left,
                   np.exp(-1j * omega * params.wheelbase_m / road.speed_m_s),
                   fr.wk_gain(f, 1.0 / config.simulation.control_period_s) ** 2)
    h, g = decoupled_responses(params, f, form)
    return params, g, lines, h


def _mean_squares(g: np.ndarray, corners, lines: _Lines) -> tuple[np.ndarray, np.ndarray]:
    """(generator, expected) mean square per line of an output whose response to corner c's road is g[:, c]."""
    h_left = g[:, corners.index("fl")] + g[:, corners.index("rl")] * lines.late
    h_right = (g[:, corners.index("fr")] + g[:, corners.index("rr")] * lines.late) if "fr" in corners \
        else np.zeros_like(h_left)
    base = np.abs(h_left) ** 2 + np.abs(h_right) ** 2
    cross = h_left * np.conj(h_right)
    return (lines.weight * (base + 2.0 * np.real(cross * np.exp(-1j * lines.delta))),
            lines.weight * (base + 2.0 * lines.rho * np.real(cross)))


def _rms(mean_square: np.ndarray) -> float:
    return float(np.sqrt(mean_square.sum()))


def exact_seat_rms(config, seed: int | None = None, controller: str = "passive") -> dict[str, dict[str, float]]:
    """{seat: {"rms_m_s2", "wk_rms_m_s2", "expected_rms_m_s2", "expected_wk_rms_m_s2"}} (module text).

    Args:
        config: the run's config (``run.vehicle`` a bus; ``roads.iso``, ``bus.seats``).
        seed: the road's seed (default ``run.seed``): the generator values are that road's.
        controller: a decoupled controller with a linear form (passive, p, pi, pd, pid, skyhook, groundhook,
            hybrid, lqr; ``config.controllers``), unlimited force.

    Raises:
        sim.analysis.frequency.NotLinearError: ``controller`` has no linear form (nn, rl).
    """
    from sim.analysis.seats import seat_positions_m

    params, _, lines, h = _setup(config, seed, controller)
    corners = list(params.corners)
    out = {}
    for seat, (x, y) in seat_positions_m(config).items():
        row = np.zeros(h.shape[1])
        row[0], row[1] = 1.0, -x
        if params.vehicle == "full_bus":
            row[2] = y
        g = -(lines.omega**2)[:, None] * np.einsum("j,fjc->fc", row, h)  # seat acceleration per corner road
        generator, expected = _mean_squares(g, corners, lines)
        out[seat] = {"rms_m_s2": _rms(generator), "wk_rms_m_s2": _rms(generator * lines.wk),
                     "expected_rms_m_s2": _rms(expected), "expected_wk_rms_m_s2": _rms(expected * lines.wk)}
    return out


CORNER_METRICS = ("rms_suspension_travel_m", "rms_tyre_load_ratio", "rms_force_n")


def exact_corner_rms(config, seed: int | None = None, controller: str = "passive") -> dict[str, dict[str, float]]:
    """{corner: {metric: RMS, "expected_" + metric: RMS}} for ``CORNER_METRICS`` (the names of ``bus_metrics``).

    At corner c (x_c, y_c from the centre of mass): the suspension travel Y1_c - Y2_c,
    Y1_c = Z - x_c theta + y_c phi; the dynamic tyre load k2 (W_c - Y2_c) + c2 (W_c' - Y2_c')
    over the corner's static tyre load (``models.bus.static_spring_forces_n``), the road W_c
    entering directly; the active force F_c = G_c q (0 for passive). Arguments as
    ``exact_seat_rms``.
    """
    from models import bus as mb

    params, force_rows, lines, h = _setup(config, seed, controller)
    eq = reference.equations(from_bus(params))
    corners, nb = list(eq.stations), eq.body_coordinates
    static = mb.static_spring_forces_n(params)
    jw = 1j * lines.omega
    out = {}
    for i, corner in enumerate(corners):
        body = eq.force_input[:, i].copy()
        body[nb:] = 0.0                                 # Y1_c
        y1 = np.einsum("j,fjc->fc", body, h)
        y2 = h[:, nb + i, :]
        station = params.corners[corner]
        tyre = (station.k2 + jw * station.c2)[:, None]
        own_road = np.zeros(len(corners))
        own_road[i] = 1.0
        outputs = {"rms_suspension_travel_m": y1 - y2,
                   "rms_tyre_load_ratio": tyre * (own_road[None, :] - y2) / static[corner][1],
                   "rms_force_n": np.einsum("fj,fjc->fc", force_rows[:, i, :], h)}
        out[corner] = {}
        for name, g in outputs.items():
            generator, expected = _mean_squares(g, corners, lines)
            out[corner][name], out[corner][f"expected_{name}"] = _rms(generator), _rms(expected)
    return out
