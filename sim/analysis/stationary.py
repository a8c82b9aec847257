"""Exact stationary statistics of the linear closed loop on the ISO 8608 road the simulator drives.

``sim.roads.iso8608.sinusoid_profile`` builds the road as the lines n_k = k / L
(k over the integers with n_min <= k / L <= n_max, ``sim.roads.two_track.band_lines``) of
amplitude A_k = sqrt(2 Gd(n_k) / L) and random phase. Crossed at speed v each line is a
sinusoid of angular frequency w_k = 2 pi n_k v, so an output with frequency response H has
the stationary mean square

    generator:  sum_k |H(j w_k)|^2 Gd(n_k) / L

whatever the phases: it is exact over one period L / v, and it is the expected mean square
of a long run. Every value here is such a sum; what differs is where H comes from.

One station (``exact_rms``): H is the 1 kHz sampled loop the simulator runs
(``sim.analysis.frequency``, exact at the samples). The ideal spectrum gives the integral

    ideal:      integral from n_min to n_max of |H(j 2 pi n v)|^2 Gd(n) dn

(Simpson's rule on 20 001 log-spaced points; the sum is its Riemann sum on the grid 1 / L).
Outside the band the standard's Gd(n) is not generated at all. The Wk-weighted body
acceleration multiplies H by the digital Wk filter the metrics run at the trace's rate
(``sim.analysis.comfort.wk_filter``), so its value is that of ``wk_rms_body_acc_m_s2``.
Keys are the names of ``sim.analysis.metrics.METRICS``.

Several stations on the two-track road (``exact_seat_rms``, ``exact_corner_rms``): H of each
station's road from the reference's equations (``sim.analysis.reference``, written without
MuJoCo), M q'' + C q' + K q = K_W W + C_W W' + B_F F, with a decoupled controller at every
station (``station_responses``: any with a linear form, ``sim.analysis.frequency.linear_form``,
in continuous time, the 1 kHz sampling left out; F_s = K(jw) y_s on the station's
observations) or a whole-vehicle linear one (full_lqr, modal_skyhook, roll_skyhook:
``sim.analysis.frequency.vehicle_law``, F = K(jw) y on every station's observations and the
body's), so that F = G q: each station's road W_s gives
q(jw) = (K - w^2 M + jw C - B_F G)^-1 (K_W + jw C_W) W(jw), and a seat at (x, y) from the centre
of mass has the acceleration -w^2 (Z - x theta + y phi). The front wheels meet each track's
line with its phase, the rear ones wheelbase / v later (the factor exp(-j w_k d)), the right
track's line has the phase of the left's plus delta_k = s_k arccos(rho(n_k)). With
h_L = H_fl + H_rl exp(-j w d) and h_R = H_fr + H_rr exp(-j w d) a seat's mean square is

    generator (this seed's delta_k):  sum_k Gd(n_k) / L (|h_L|^2 + |h_R|^2 + 2 Re(h_L conj(h_R) exp(-j delta_k)))
    expected (over the signs s_k):    sum_k Gd(n_k) / L (|h_L|^2 + |h_R|^2 + 2 rho(n_k) Re(h_L conj(h_R)))

each exact over one period L / v of the road (the lines are orthogonal over it). The
Wk-weighted value multiplies by the digital Wk filter at the trace's rate
(``sim.analysis.frequency.wk_gain``), so that it is the value of ``seat_<s>_wk_rms_m_s2``.
The half bus runs on the left track only (h_R = 0). Each corner's suspension travel, dynamic
tyre load and force (``exact_corner_rms``) are summed the same way, from that output's
response to each corner's road: the tyre load k2 (W_c - Y2_c) + c2 (W_c' - Y2_c') holds the
corner's own road directly.

A finite episode starts at rest: its mean square falls short of the stationary one by about
the start-up transient's share (the quarter bus's passive body mode decays with a 9.5 s time
constant), which tests/test_stationary.py bounds for 600-s quarter-bus runs and for long bus runs.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.integrate import simpson

from models.vehicle import Vehicle, from_bus
from sim.analysis import frequency as fr
from sim.analysis import reference
from sim.roads.iso8608 import ISO_BAND_CYCLES_M, iso_psd_m3, road_length_m
from sim.roads.two_track import band_lines, coherence, line_phases

METRIC_NAMES = ("rms_body_acc_m_s2", "wk_rms_body_acc_m_s2", "rms_suspension_travel_m", "rms_tyre_deflection_m",
                "rms_tyre_load_ratio", "rms_force_n")


@dataclasses.dataclass(frozen=True)
class IsoRoad:
    """The road of ``roads.iso``: class, speed (m/s), waviness, band (cycles/m) and length L (m)."""

    road_class: str
    speed_m_s: float
    length_m: float
    waviness: float = 2.0
    band_cycles_m: tuple[float, float] = ISO_BAND_CYCLES_M

    @classmethod
    def from_config(cls, config) -> "IsoRoad":
        """The road ``--road iso`` drives with ``config`` (its length as ``sim.suite.tasks.iso_road`` sets it)."""
        road = config.roads.iso
        length = road_length_m(road.speed_m_s, config.simulation.duration_s, road.fade_in_m, road.n_min_cycles_m,
                               road.length_m)
        return cls(road.road_class, road.speed_m_s, length, road.waviness, (road.n_min_cycles_m, road.n_max_cycles_m))

    def lines(self) -> tuple[np.ndarray, np.ndarray]:
        """(n_k, Gd(n_k)): the spatial frequencies the generator sums, cycles/m, and their PSD, m^3."""
        n = band_lines(self.band_cycles_m, self.length_m)
        return n, iso_psd_m3(n, self.road_class, self.waviness)


def _sampled_mean_squares(plant, form, frequency_hz, static_load_n, sample_rate_hz,
                          ahead=None) -> dict[str, np.ndarray]:
    """|H|^2 of each metric's signal at ``frequency_hz`` (per m of road displacement); ``ahead``: a preview's
    force per m of road at those frequencies, a function of them (``sim.analysis.preview.sampled_loop``)."""
    h = fr.response(plant, form, frequency_hz, force_ahead=None if ahead is None else ahead(frequency_hz))
    wk = fr.wk_gain(frequency_hz, sample_rate_hz)
    return {
        "rms_body_acc_m_s2": np.abs(h["body_acc"]) ** 2,
        "wk_rms_body_acc_m_s2": np.abs(h["body_acc"] * wk) ** 2,
        "rms_suspension_travel_m": np.abs(h["suspension_travel"]) ** 2,
        "rms_tyre_deflection_m": np.abs(h["tyre_deflection"]) ** 2,
        "rms_tyre_load_ratio": np.abs(h["dynamic_tyre_force"] / static_load_n) ** 2,
        "rms_force_n": np.abs(h["force"]) ** 2,
    }


def exact_rms(plant, form, road: IsoRoad, static_load_n: float, ahead=None) -> dict[str, dict[str, float]]:
    """{"generator": {metric: RMS}, "ideal": {metric: RMS}} (module text).

    Args:
        plant: ``sim.analysis.frequency.linearise`` (its control period is the trace's rate).
        form: ``sim.analysis.frequency.linear_form`` (sampled: the loop the simulator runs).
        road: the ISO road.
        static_load_n: (m1 + m2) g, N, for the tyre-load ratio.
        ahead: a preview feed-forward's force per m of road, a function of the frequency (``_sampled_mean_squares``).
    """
    rate = 1.0 / plant.control_period_s
    n, gd = road.lines()
    lines = _sampled_mean_squares(plant, form, n * road.speed_m_s, static_load_n, rate, ahead)
    generator = {name: float(math.sqrt(np.sum(value * gd) / road.length_m)) for name, value in lines.items()}
    n_min, n_max = road.band_cycles_m
    grid = np.geomspace(n_min, n_max, 20001)
    dense = _sampled_mean_squares(plant, form, grid * road.speed_m_s, static_load_n, rate, ahead)
    psd = iso_psd_m3(grid, road.road_class, road.waviness)
    ideal = {name: float(math.sqrt(simpson(value * psd * grid, x=np.log(grid)))) for name, value in dense.items()}
    return {"generator": generator, "ideal": ideal}


def exact_for_config(config, name: str) -> dict[str, dict[str, float]]:
    """``exact_rms`` of controller ``name`` on the ISO road of ``config`` (unlimited: the linear loop).

    Raises:
        sim.analysis.frequency.NotLinearError: ``name`` has no linear form.
        sim.analysis.frequency.UnstableLoopError: its sampled loop is unstable (no stationary values).
    """
    from sim.analysis.metrics import static_tyre_load_n
    from sim.analysis.preview import sampled_loop
    from sim.suite.episode import build_controller

    simulation = config.simulation
    plant = fr.linearise(config.plant, simulation.control_period_s, simulation.timestep_s, simulation.integrator)
    form, ahead = sampled_loop(config, build_controller(config, name))  # (a preview LQR's feed-forward too)
    fr.require_stable_sampled_loop(plant, form, name)
    return exact_rms(plant, form, IsoRoad.from_config(config), static_tyre_load_n(config.plant), ahead)


# -- several stations: the reference's equations on the two-track road --------------------
# Each corner's observation (sim.suite.tasks.OBSERVATIONS) as (power of jw, body point or wheel or both):
# Y1_c the body point above the corner, Y2_c its wheel (the quarter bus's sensors, per corner).
_OBSERVATION_ROWS = {"suspension_deflection": (0, 1, -1), "suspension_velocity": (1, 1, -1),
                     "body_acceleration": (2, 1, 0), "body_velocity": (1, 1, 0),
                     "wheel_acceleration": (2, 0, 1), "wheel_velocity": (1, 0, 1)}


def station_responses(vehicle: Vehicle, frequency_hz, form=None) -> tuple[np.ndarray, np.ndarray]:
    """(h, g): q per unit road height under each station, shape (frequencies, coordinates, stations), and
    each station's force per unit q, shape (frequencies, stations, coordinates); complex.

    ``form`` (``sim.analysis.frequency.LinearController``, continuous; None: passive) is the controller
    at every corner, on that corner's observations: F_c = K(jw) y_c, K = D + C (jw - A)^-1 B, y_c
    the corner's observations of its body point Y1_c = Z - x_c theta + y_c phi and its wheel Y2_c.
    A ``sim.analysis.frequency.VehicleLaw`` (continuous: full_lqr, modal_skyhook) is one law of the
    whole vehicle, F = K(jw) y on every corner's observations and the body's (``_observation_rows``).
    The closed loop is (K - w^2 M + jw C - B_F G) q = (K_W + jw C_W) W, G the corners' force rows.
    """
    eq = reference.equations(vehicle)
    nb, corners = eq.body_coordinates, len(eq.stations)
    points = np.zeros((corners, 2, len(eq.coordinates)))   # (corner, body point | wheel, coordinate)
    for i in range(corners):
        points[i, 0] = eq.body_point(i)
        points[i, 1, nb + i] = 1.0
    whole = form is not None and not isinstance(form, fr.LinearController)  # a VehicleLaw's
    rows = _observation_rows(vehicle, points, form.inputs) if whole else None
    # Every frequency at once, element by element the operations of one frequency (numpy's stacked solve and
    # matmul run LAPACK and BLAS on each frequency's matrices): a loop over the frequencies' values to the last
    # bit or so. Not always that bit: an array's jw**2 is the product jw * jw, the scalar's went through the
    # complex pow (up to 1.7e-16 relative on a 257-point grid; 1 line of 296 on the bus's two-track grid, 4e-17).
    omega = 2.0 * np.pi * np.asarray(frequency_hz, dtype=float)
    jw = 1j * omega
    g = np.zeros((len(omega), corners, len(eq.coordinates)), dtype=complex)
    if form is not None:
        gain = np.broadcast_to(form.d.astype(complex), (len(omega), *form.d.shape))
        if len(form.a):
            b = form.b if form.b.ndim == 2 else form.b[:, None]
            resolvent = np.linalg.solve(jw[:, None, None] * np.eye(len(form.a)) - form.a,
                                        np.broadcast_to(b, (len(omega), *b.shape)))
            gain = gain + (form.c @ resolvent if form.b.ndim == 2 else (form.c @ resolvent)[..., 0])
    if rows is not None:  # a whole-vehicle law: F = K(jw) y, y = sum over powers of (jw)^p rows_p q
        g = gain @ sum(jw[:, None, None]**power * rows[power] for power in range(3))
    elif form is not None:
        for k, name in enumerate(form.inputs):
            power, body, wheel = _OBSERVATION_ROWS[name]
            g += (gain[:, k] * jw**power)[:, None, None] * (body * points[:, 0] + wheel * points[:, 1])
    dynamic = (eq.stiffness - (omega**2)[:, None, None] * eq.mass + (1j * omega)[:, None, None] * eq.damping
               - eq.force_input @ g)
    h = np.linalg.solve(dynamic, eq.road_stiffness + (1j * omega)[:, None, None] * eq.road_damping)
    return h, g


def _observation_rows(vehicle: Vehicle, points: np.ndarray, names) -> np.ndarray:
    """(3, observations, coordinates): observation ``names[k]`` is sum_p (jw)^p rows[p, k] . q: a corner's
    (``_OBSERVATION_ROWS``, named by ``Vehicle.column``) or a body dof's value, rate or acceleration."""
    rows = np.zeros((3, len(names), points.shape[2]))
    corner = {vehicle.column(base, s.name): (base, i) for i, s in enumerate(vehicle.stations) for base in _OBSERVATION_ROWS}
    body = {}
    for j, dof in enumerate(vehicle.body_dofs):
        rate = "heave_velocity" if dof == "heave" else f"{dof}_rate"
        body.update({dof: (0, j), rate: (1, j), f"{dof}_acceleration": (2, j)})
    for k, name in enumerate(names):
        if name in corner:
            base, i = corner[name]
            power, on_body, on_wheel = _OBSERVATION_ROWS[base]
            rows[power, k] = on_body * points[i, 0] + on_wheel * points[i, 1]
        else:
            power, j = body[name]
            rows[power, k, j] = 1.0
    return rows


@dataclasses.dataclass(frozen=True)
class RoadLines:
    """The road's lines as one run drives them (module text): what every exact value sums over."""

    omega: np.ndarray       # w_k = 2 pi n_k v, rad/s
    weight: np.ndarray      # Gd(n_k) / L: each track's mean square on the line, m^2
    rho: np.ndarray         # the coherence model's rho(n_k)
    delta: np.ndarray       # this seed's right-minus-left phase on the line
    late: np.ndarray        # exp(-j w_k wheelbase / v): the rear wheels' delay
    wk: np.ndarray          # |Wk|^2 of the digital filter at the trace's rate
    frequency_hz: np.ndarray  # w_k / (2 pi) as the lines' n_k v


def linear_controller(config, controller: str):
    """The continuous linear form of controller ``controller`` of ``config``: a decoupled one's station law,
    or a whole-vehicle one's ``VehicleLaw`` on ``run.vehicle`` (full_lqr, modal_skyhook, roll_skyhook);
    NotLinearError if none."""
    from controllers.coupled import is_coupled
    from sim.suite.episode import build_bus_controller, build_controller
    from sim.suite.vehicles import vehicle_of

    if is_coupled(controller):
        return fr.vehicle_law(build_bus_controller(config, controller), vehicle_of(config), sampled=False)
    return fr.linear_form(build_controller(config, controller), sampled=False)


def two_track_setup(config, seed, controller):
    """(bus parameters, each corner's force rows, the road's ``RoadLines``, the stations' responses) of
    ``controller`` on the config's two-track ISO road with phases of ``seed``: what every exact bus value uses."""
    from sim.suite.vehicles import bus_parameters

    form = linear_controller(config, controller)
    params = bus_parameters(config)
    lines = road_lines(config, seed, params)
    h, g = station_responses(from_bus(params), lines.frequency_hz, form)
    return params, g, lines, h


def road_lines(config, seed, params) -> RoadLines:
    """The ``RoadLines`` of the config's two-track ISO road with phases of ``seed`` (None: ``run.seed``) on the bus
    of ``params`` (``sim.suite.vehicles.bus_parameters``: its wheelbase and track)."""
    road = config.roads.iso
    length = road_length_m(road.speed_m_s, config.simulation.duration_s, road.fade_in_m, road.n_min_cycles_m,
                           road.length_m)
    n = band_lines((road.n_min_cycles_m, road.n_max_cycles_m), length)
    separation = road.coherence_separation_m if road.coherence_separation_m is not None else params.track_m
    rho = coherence(n, road.coherence_model, separation, road.waviness)
    left, right = line_phases(np.random.RandomState(config.run.seed if seed is None else seed), rho)
    f = n * road.speed_m_s
    omega = 2.0 * np.pi * f
    return RoadLines(omega, iso_psd_m3(n, road.road_class, road.waviness) / length, rho, right - left,
                     np.exp(-1j * omega * params.wheelbase_m / road.speed_m_s),
                     fr.wk_gain(f, 1.0 / config.simulation.control_period_s) ** 2, f)


def track_sums(g: np.ndarray, corners, lines: RoadLines) -> tuple[np.ndarray, np.ndarray]:
    """(h_L, h_R) per line of an output whose response to corner c's road is g[:, c]: to each track's road, its
    rear corner's delayed (a vehicle without a right track: h_R = 0)."""
    left = g[:, corners.index("fl")] + g[:, corners.index("rl")] * lines.late
    right = (g[:, corners.index("fr")] + g[:, corners.index("rr")] * lines.late) if "fr" in corners \
        else np.zeros_like(left)
    return left, right


def line_cross(left_i, right_i, left_k, right_k, lines: RoadLines) -> tuple[np.ndarray, np.ndarray]:
    """(generator, expected) E[y_i y_k] per line of two outputs from their (h_L, h_R) (``stationary_power``'s
    module text)."""
    same = np.real(left_i * np.conj(left_k) + right_i * np.conj(right_k))
    out_of_phase = left_i * np.conj(right_k) * np.exp(-1j * lines.delta) \
        + right_i * np.conj(left_k) * np.exp(1j * lines.delta)
    between = left_i * np.conj(right_k) + right_i * np.conj(left_k)
    return lines.weight * (same + np.real(out_of_phase)), lines.weight * (same + lines.rho * np.real(between))


def two_track_cross(g_i: np.ndarray, g_k: np.ndarray, corners, lines: RoadLines) -> tuple[np.ndarray, np.ndarray]:
    """(generator, expected) E[y_i y_k] per line of two outputs whose responses to corner c's road are g[:, c];
    with g_k = g_i the output's mean square."""
    return line_cross(*track_sums(g_i, corners, lines), *track_sums(g_k, corners, lines), lines)


def _rms(mean_square: np.ndarray) -> float:
    return float(np.sqrt(mean_square.sum()))


def exact_seat_rms(config, seed: int | None = None, controller: str = "passive") -> dict[str, dict[str, float]]:
    """{seat: {"rms_m_s2", "wk_rms_m_s2", "expected_rms_m_s2", "expected_wk_rms_m_s2"}} (module text).

    Args:
        config: the run's config (``run.vehicle`` a bus; ``roads.iso``, ``bus.seats``).
        seed: the road's seed (default ``run.seed``): the generator values are that road's.
        controller: a decoupled controller with a linear form (passive, p, pi, pd, pid, skyhook, groundhook,
            hybrid, lqr) or a whole-vehicle linear one (full_lqr, modal_skyhook, roll_skyhook;
            ``config.controllers``), unlimited force.

    Raises:
        sim.analysis.frequency.NotLinearError: ``controller`` has no linear form (nn, rl, nn_coupled).
    """
    from sim.analysis.seats import seat_positions_m

    params, _, lines, h = two_track_setup(config, seed, controller)
    vehicle = from_bus(params)
    corners = list(params.corners)
    out = {}
    for seat, (x, y) in seat_positions_m(config).items():
        row = np.zeros(h.shape[1])
        for j, dof in enumerate(vehicle.body_dofs):
            row[j] = {"heave": 1.0, "pitch": -x, "roll": y}[dof]
        g = -(lines.omega**2)[:, None] * np.einsum("j,fjc->fc", row, h)  # seat acceleration per corner road
        generator, expected = two_track_cross(g, g, corners, lines)
        out[seat] = {"rms_m_s2": _rms(generator), "wk_rms_m_s2": _rms(generator * lines.wk),
                     "expected_rms_m_s2": _rms(expected), "expected_wk_rms_m_s2": _rms(expected * lines.wk)}
    return out


CORNER_METRICS = ("rms_suspension_travel_m", "rms_tyre_load_ratio", "rms_force_n")


def exact_corner_rms(config, seed: int | None = None, controller: str = "passive") -> dict[str, dict[str, float]]:
    """{corner: {metric: RMS, "expected_" + metric: RMS}} for ``CORNER_METRICS`` (the names of ``sim.analysis.metrics``).

    At corner c (x_c, y_c from the centre of mass): the suspension travel Y1_c - Y2_c,
    Y1_c = Z - x_c theta + y_c phi; the dynamic tyre load k2 (W_c - Y2_c) + c2 (W_c' - Y2_c')
    over the corner's static tyre load (``models.bus.static_spring_forces_n``), the road W_c
    entering directly; the active force F_c = G_c q (0 for passive). Arguments as
    ``exact_seat_rms``.
    """
    from models import bus as mb

    params, force_rows, lines, h = two_track_setup(config, seed, controller)
    eq = reference.equations(from_bus(params))
    corners, nb = list(eq.stations), eq.body_coordinates
    static = mb.static_spring_forces_n(params)
    jw = 1j * lines.omega
    out = {}
    for i, corner in enumerate(corners):
        y1 = np.einsum("j,fjc->fc", eq.body_point(i), h)  # Y1_c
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
            generator, expected = two_track_cross(g, g, corners, lines)
            out[corner][name], out[corner][f"expected_{name}"] = _rms(generator), _rms(expected)
    return out
