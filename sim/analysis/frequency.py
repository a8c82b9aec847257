"""Closed-loop frequency response of any vehicle with a linear time-invariant controller.

The plant (``sim.analysis.frequency_plant``) is the MuJoCo model itself linearised about rest,
or the reference's equations; the controller is a linear form (``sim.analysis.frequency_forms``):
a station law at every station, or a whole-vehicle law. The road enters as each station's two
inputs (W_s, W_s'), so a displacement input W = e^(jwt) is the pair (1, jw) and a velocity input
is (1/(jw), 1). A track is the stations that meet one road (``tracks``: the quarter bus's one
road; the half bus's left track; the full bus's left and right), each station at its own delay
behind the front axle, x offset / speed (``track_weights``).

Sampling. Every controller runs once per control period T (1 kHz) with its forces held, and the
acceleration observations are read with the forces of the previous period. Two responses:

- ``continuous``: the continuous-time loop, the usual approximation (PID integral as 1/s, an
  estimator as its ODE);
- ``sampled``: the discrete loop the simulator really runs: the plant's exact zero-order-hold
  discretisation over T, the road's sinusoid integrated exactly within the period, the
  controller's own discrete recurrence, the accelerometers one period late. The sampled outputs
  of a sine road are then exactly O e^(jw k T): the response at t_k of the trace
  (tests/test_frequency.py holds the simulator to it).

Outputs (``frequency_plant.row_names``): per station the body acceleration Y1'' (m/s^2), the
suspension travel Y1 - Y2 (m), the dynamic tyre force Ft = k2 (W - Y2) + c2 (W' - Y2') (N,
positive when the tyre is more compressed than at rest) and the tyre deflection Y2 - W (m);
a body that pitches adds Z'', theta'', phi'' (and ``LinearPlant.with_seats`` each seat's
acceleration); ``response`` also gives each station's force F (N; ``force`` on the quarter bus),
each per metre of road (displacement input) or per m/s of road rate (velocity input).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import linalg, signal

from sim.analysis.frequency_forms import (OBSERVATION_NAMES, LinearController, NotLinearError,  # noqa: F401
                                          VehicleLaw, decoupled_law, linear_form, vehicle_law)
from sim.analysis.frequency_plant import (OUTPUT_UNITS, OUTPUTS, LinearPlant, linearise,  # noqa: F401
                                          linearise_config, modes_of, reference_plant, resonances_hz)


def as_law(plant: LinearPlant, form) -> VehicleLaw:
    """``form`` (a station law on a one-station plant, or a ``VehicleLaw``) on the plant's observations."""
    if isinstance(form, LinearController):
        if len(plant.vehicle.stations) != 1:
            raise ValueError(f"a station law on the {plant.vehicle.name}: give vehicle_law's form, one per station")
        form = decoupled_law([form], plant.vehicle)
    return form.on(plant.observations)


def force_names(plant: LinearPlant) -> tuple[str, ...]:
    """The keys of each station's force in a response: ``force`` on one station, else ``force_<s>``."""
    return plant.vehicle.columns("force")


# -- tracks -------------------------------------------------------------------------------
def tracks(vehicle) -> dict[str, tuple[int, ...]]:
    """{track: station indices}: one road for one station (``road``), else the left track (a name ending
    in l) and the right (the rest), as ``sim.analysis.reference.station_roads`` assigns them."""
    if len(vehicle.stations) == 1:
        return {"road": (0,)}
    found = {"left": tuple(i for i, s in enumerate(vehicle.stations) if s.name.endswith("l")),
             "right": tuple(i for i, s in enumerate(vehicle.stations) if not s.name.endswith("l"))}
    return {name: stations for name, stations in found.items() if stations}


def track_weights(vehicle, stations: Sequence[int], frequency_hz, speed_m_s: float) -> np.ndarray:
    """(K, m): exp(-j w (x_front - x_s) / v) at each station of the track (0 off it): one road met by
    the front wheels at t and by each other wheel its distance behind them over the speed later."""
    frequency = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    front = max(s.x_m for s in vehicle.stations)
    weights = np.zeros((len(frequency), len(vehicle.stations)), dtype=complex)
    for i in stations:
        weights[:, i] = np.exp(-2j * math.pi * frequency * (front - vehicle.stations[i].x_m) / speed_m_s)
    return weights


# -- closed-loop responses ------------------------------------------------------------------
def _road_columns(omega: np.ndarray, kind: str, weights: np.ndarray) -> np.ndarray:
    """(K, 2m): the (W_s, W_s') of a unit displacement or velocity input at each omega, station s's
    input times ``weights[:, s]``."""
    s = 1j * omega
    if kind == "displacement":
        pair = np.stack([np.ones_like(s), s], axis=1)
    elif kind == "velocity":
        pair = np.stack([1.0 / s, np.ones_like(s)], axis=1)
    else:
        raise ValueError(f"input kind {kind!r}: choose displacement or velocity")
    if weights is None:
        return pair
    return (weights[:, :, None] * pair[:, None, :]).reshape(len(omega), -1)


def continuous_loop(plant: LinearPlant, law: VehicleLaw):
    """(A, B_r, C, D_r) of the continuous closed loop, state (x, z), and (kx, kz, kr) of F = kx x + kz z + kr r
    (the algebraic loop of the accelerations solved)."""
    dy = law.d @ plant.d_obs_force
    if abs(np.linalg.det(np.eye(len(dy)) - dy)) < 1e-12:
        raise ValueError("the controller's feedthrough of the accelerations makes an algebraic loop with no solution")
    s = np.linalg.inv(np.eye(len(dy)) - dy)
    kx = s @ (law.d @ plant.c_obs)
    kz = s @ law.c
    kr = s @ (law.d @ plant.d_obs_road)
    n, m = len(plant.a), len(law.a)
    a = np.zeros((n + m, n + m))
    a[:n, :n] = plant.a + plant.b_force @ kx
    a[:n, n:] = plant.b_force @ kz
    a[n:, :n] = law.b @ (plant.c_obs + plant.d_obs_force @ kx)
    a[n:, n:] = law.a + law.b @ (plant.d_obs_force @ kz)
    b = np.vstack([plant.b_road + plant.b_force @ kr, law.b @ (plant.d_obs_road + plant.d_obs_force @ kr)])
    c = np.hstack([plant.c_out + plant.d_out_force @ kx, plant.d_out_force @ kz])
    d = plant.d_out_road + plant.d_out_force @ kr
    return (a, b, c, d), (kx, kz, kr)


def closed_loop_poles(plant: LinearPlant, form) -> np.ndarray:
    """Eigenvalues of the continuous closed loop, rad/s."""
    if form.sampled:
        raise ValueError("closed_loop_poles takes the continuous form")
    return np.linalg.eigvals(continuous_loop(plant, as_law(plant, form))[0][0])


def closed_loop_modes(plant: LinearPlant, form) -> list[tuple[float, float]]:
    """(natural frequency Hz, damping ratio) of the continuous closed loop's modes, lowest first."""
    return modes_of(continuous_loop(plant, as_law(plant, form))[0][0])


def _zoh_road(eig, b_road: np.ndarray, period: float, omega: np.ndarray) -> np.ndarray:
    """(K, n, 2m): integral over [0, T] of e^(A (T - t)) B_r e^(j w t) dt for each omega; ``eig`` that of A."""
    eigenvalues, vectors = eig
    projected = np.linalg.solve(vectors, b_road.astype(complex))
    s = 1j * omega[:, None]
    lam = eigenvalues[None, :]
    difference = lam - s
    near = np.abs(difference * period) < 1e-8
    safe = np.where(near, 1.0, difference)
    weights = np.where(near, period * np.exp(lam * period), (np.exp(lam * period) - np.exp(s * period)) / safe)
    return np.einsum("ij,kj,jl->kil", vectors, weights, projected)


def response(plant: LinearPlant, form, frequency_hz: Sequence[float], kind: str = "displacement",
             road_input: int = 0, weights: np.ndarray | None = None,
             force_ahead: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Complex response of every output of ``plant.outputs`` (and each station's force) per frequency.

    Args:
        plant: ``frequency_plant.linearise_model`` (or ``reference_plant``).
        form: a ``LinearController`` (one station) or a ``VehicleLaw``: continuous gives the continuous
            loop, sampled the discrete loop the simulator runs (module text).
        frequency_hz: frequencies, Hz (> 0).
        kind: "displacement" (per m of W) or "velocity" (per m/s of W').
        road_input: the one station whose road is the input (``weights`` None).
        weights: (K, m) complex factor of each station's road (``track_weights``); None: ``road_input`` alone.
        force_ahead: (K,) or (K, forces) complex force F_k per unit of the input that the law adds from the road
            ahead (a preview feed-forward: ``sim.analysis.preview.sampled_loop``); the sampled loop only.
    """
    frequency = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    omega = 2.0 * math.pi * frequency
    law = as_law(plant, form)
    if weights is None and len(plant.vehicle.stations) > 1:
        weights = np.zeros((len(frequency), len(plant.vehicle.stations)), dtype=complex)
        weights[:, road_input] = 1.0
    road = _road_columns(omega, kind, weights)  # (K, 2m)
    if force_ahead is not None and not law.sampled:
        raise ValueError("force_ahead: a feed-forward of the road ahead is a term of the sampled loop only")
    if not law.sampled:
        (a, b, c, d), (kx, kz, kr) = continuous_loop(plant, law)
        n = len(a)
        rhs = np.einsum("ij,kj->ki", b, road)[..., None]
        states = np.linalg.solve(1j * omega[:, None, None] * np.eye(n) - a, rhs)[..., 0]
        values = states @ c.T + road @ d.T
        force = states[:, :len(plant.a)] @ kx.T + states[:, len(plant.a):] @ kz.T + road @ kr.T
    else:
        values, force = _sampled_response(plant, law, omega, road, force_ahead)
    return {**dict(zip(plant.outputs, values.T)), **dict(zip(force_names(plant), force.T))}


_HELD: list = []  # [(plant, (phi, gamma, eig))]: the last plants' discretisations (a peak search asks often)


def _held(plant: LinearPlant):
    """(Phi, Gamma, eig(A)) of the plant over its control period, the forces held: computed once per plant."""
    for known, values in _HELD:
        if known is plant:
            return values
    period = plant.control_period_s
    n, nf = len(plant.a), plant.b_force.shape[1]
    phi = linalg.expm(plant.a * period)
    augmented = np.zeros((n + nf, n + nf))
    augmented[:n, :n], augmented[:n, n:] = plant.a, plant.b_force
    values = (phi, linalg.expm(augmented * period)[:n, n:], np.linalg.eig(plant.a))
    _HELD[:] = [*_HELD[-7:], (plant, values)]
    return values


def _sampled_matrix(plant: LinearPlant, law: VehicleLaw):
    """(A_d, Gamma, (fx, fz, fp)) of the discrete loop, state (x_k, z_k, F_(k-1)), F_k = fx x + fz z + fp p + fr r_k."""
    n, m, nf = len(plant.a), len(law.a), plant.b_force.shape[1]
    phi, gamma, _ = _held(plant)
    fx, fz, fp = law.d @ plant.c_obs, law.c, law.d @ plant.d_obs_force
    size = n + m + nf
    ad = np.zeros((size, size))
    ad[:n, :n] = phi + gamma @ fx
    ad[:n, n:n + m] = gamma @ fz
    ad[:n, n + m:] = gamma @ fp
    ad[n:n + m, :n] = law.b @ plant.c_obs
    ad[n:n + m, n:n + m] = law.a
    ad[n:n + m, n + m:] = law.b @ plant.d_obs_force
    ad[n + m:, :n], ad[n + m:, n:n + m], ad[n + m:, n + m:] = fx, fz, fp
    return ad, gamma, (fx, fz, fp)


def _sampled_response(plant: LinearPlant, law: VehicleLaw, omega, road, force_ahead=None):
    """The discrete loop: state (x_k, z_k, F_(k-1)); outputs at t_k with F_k (module text); ``force_ahead``
    (``response``) enters F_k as the law's own road feedthrough does."""
    period = plant.control_period_s
    n, m = len(plant.a), len(law.a)
    ad, gamma, (fx, fz, fp) = _sampled_matrix(plant, law)
    psi = _zoh_road(_held(plant)[2], plant.b_road, period, omega) @ road[..., None]  # (K, n, 1)
    dyr = plant.d_obs_road @ road.T  # (n_obs, K)
    fr = law.d @ dyr  # (m_F, K)
    if force_ahead is not None:
        fr = fr + np.asarray(force_ahead, dtype=complex).reshape(len(omega), -1).T
    size = len(ad)
    bd = np.zeros((len(omega), size), dtype=complex)
    bd[:, :n] = psi[..., 0] + fr.T @ gamma.T
    bd[:, n:n + m] = (law.b @ dyr).T
    bd[:, n + m:] = fr.T
    q = np.exp(1j * omega * period)
    states = np.linalg.solve(q[:, None, None] * np.eye(size) - ad, bd[..., None])[..., 0]
    x, z, p = states[:, :n], states[:, n:n + m], states[:, n + m:]
    force = x @ fx.T + z @ fz.T + p @ fp.T + fr.T
    d_out_road = plant.d_out_road @ road.T  # (n_out, K)
    return x @ plant.c_out.T + force @ plant.d_out_force.T + d_out_road.T, force


def sampled_responses(plant: LinearPlant, form, frequency_hz, weights: Sequence[np.ndarray],
                      force_ahead: Sequence[np.ndarray] | None = None) -> list[dict]:
    """``response`` of the sampled loop (displacement input) for each road weighting of ``weights`` ((K, m) each,
    ``track_weights``), from one eigendecomposition of the discrete loop's matrix and one road integral for all:
    states = V (V^-1 b_d / (q - lambda)) (V of the balanced matrix), a few times faster than a solve per frequency
    (a loop without a well-conditioned eigenbasis is solved so); ``force_ahead``: each weighting's (K, forces) force
    from the road ahead (``response``'s)."""
    frequency = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    omega, law = 2.0 * math.pi * frequency, as_law(plant, form)
    if not law.sampled:
        raise ValueError("sampled_responses takes the sampled form")
    ad, gamma, (fx, fz, fp) = _sampled_matrix(plant, law)
    balanced, scale = linalg.matrix_balance(ad, permute=False)  # metres against newtons: an eigenbasis of this
    lam, vectors = np.linalg.eig(balanced)
    ahead = [None] * len(weights) if force_ahead is None else list(force_ahead)
    if np.linalg.cond(vectors) > 1e6:  # nearly defective (full_lqr's four like estimators): ~1e-10 lost at most
        return [response(plant, form, frequency, weights=w, force_ahead=f) for w, f in zip(weights, ahead)]
    inverse = np.linalg.solve(vectors, np.diag(1.0 / np.diag(scale)))  # V^-1 S^-1, ad = S V L V^-1 S^-1
    vectors = scale @ vectors
    zoh = _zoh_road(_held(plant)[2], plant.b_road, plant.control_period_s, omega)  # (K, n, 2m)
    n, m = len(plant.a), len(law.a)
    resolvent = 1.0 / (np.exp(1j * omega * plant.control_period_s)[:, None] - lam[None, :])
    out = []
    for w, extra in zip(weights, ahead):
        road = _road_columns(omega, "displacement", w)
        feed = (law.d @ plant.d_obs_road @ road.T).T  # (K, forces): F_k's road feedthrough
        if extra is not None:
            feed = feed + np.asarray(extra, dtype=complex).reshape(len(omega), -1)
        bd = np.hstack([np.einsum("kil,kl->ki", zoh, road) + feed @ gamma.T, (law.b @ plant.d_obs_road @ road.T).T,
                        feed])
        states = ((bd @ inverse.T) * resolvent) @ vectors.T
        x, z, p = states[:, :n], states[:, n:n + m], states[:, n + m:]
        force = x @ fx.T + z @ fz.T + p @ fp.T + feed
        values = x @ plant.c_out.T + force @ plant.d_out_force.T + road @ plant.d_out_road.T
        out.append({**dict(zip(plant.outputs, values.T)), **dict(zip(force_names(plant), force.T))})
    return out


def sampled_loop_radius(plant: LinearPlant, form) -> float:
    """The spectral radius of the discrete loop the simulator runs (the largest eigenvalue's modulus)."""
    probe = _sampled_matrix(plant, as_law(plant, form))[0]
    return float(np.max(np.abs(np.linalg.eigvals(probe))))


def sampled_loop_stable(plant: LinearPlant, form) -> bool:
    """Whether the discrete loop the simulator runs is stable (every eigenvalue inside the unit circle)."""
    return sampled_loop_radius(plant, form) < 1.0


class UnstableLoopError(ValueError):
    """The sampled loop the simulator runs is unstable: it has no stationary statistics (whatever the
    frequency response of the continuous loop, or of the unstable one, would integrate to)."""


def require_stable_sampled_loop(plant: LinearPlant, form, controller: str) -> None:
    """Raises ``UnstableLoopError`` naming ``controller`` where ``sampled_loop_stable`` is False."""
    if not sampled_loop_stable(plant, form):
        raise UnstableLoopError(f"{controller}: the 1 kHz sampled loop is unstable")


def track_response(plant: LinearPlant, form, frequency_hz, stations: Sequence[int], speed_m_s: float,
                   kind: str = "displacement") -> dict[str, np.ndarray]:
    """``response`` to one road under ``stations`` (a track of ``tracks``), each at its delay (``track_weights``)."""
    if len(plant.vehicle.stations) == 1:
        return response(plant, form, frequency_hz, kind)
    weights = track_weights(plant.vehicle, stations, frequency_hz, speed_m_s)
    return response(plant, form, frequency_hz, kind, weights=weights)


# -- figures of the responses ---------------------------------------------------------------
def wk_gain(frequency_hz, sample_rate_hz: float | None = None) -> np.ndarray:
    """|Wk| of ISO 2631-1 at ``frequency_hz``: the analogue filter, or the digital one the metrics run."""
    from sim.analysis.comfort import wk_analog_gain

    frequency = np.asarray(frequency_hz, dtype=float)
    if sample_rate_hz is None:
        return wk_analog_gain(frequency)
    return np.abs(wk_response(frequency, sample_rate_hz))


def wk_response(frequency_hz, sample_rate_hz: float) -> np.ndarray:
    """The complex response of the digital Wk filter the metrics run at ``sample_rate_hz``."""
    from sim.analysis.comfort import wk_filter

    _, h = signal.sosfreqz(wk_filter(sample_rate_hz), worN=np.asarray(frequency_hz, dtype=float), fs=sample_rate_hz)
    return h


def sine_fit(t: np.ndarray, values: np.ndarray, frequency_hz: float) -> complex:
    """The complex amplitude X of X e^(j 2 pi f t) fitted (least squares, with a constant) to real samples."""
    w = 2 * math.pi * frequency_hz
    basis = np.column_stack([np.cos(w * t), -np.sin(w * t), np.ones_like(t)])
    coefficients, *_ = np.linalg.lstsq(basis, values, rcond=None)
    return complex(coefficients[0], coefficients[1])


def body_transmissibility(plant: LinearPlant, form, frequency_hz) -> np.ndarray:
    """|Y1/W|, the quarter bus's body displacement per metre of road displacement: |Y1''/W| / omega^2."""
    frequency = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    return np.abs(response(plant, form, frequency)["body_acc"]) / (2.0 * math.pi * frequency) ** 2


def peak(magnitude, fmin_hz: float, fmax_hz: float) -> tuple[float, float]:
    """(frequency Hz, value) of the largest peak of ``magnitude(frequencies) -> array`` in [fmin_hz, fmax_hz].

    A fine log grid (2001 points) brackets the peak; scipy's bounded minimiser then locates it on
    the response itself to 1e-9 Hz, so the value is the peak's, not a grid point's (a 400-point grid
    misses the passive quarter bus's lightly damped body peak, 24.34 at 0.8355 Hz, by 5 %).
    """
    from scipy.optimize import minimize_scalar

    grid = np.logspace(math.log10(fmin_hz), math.log10(fmax_hz), 2001)
    values = magnitude(grid)
    k = int(np.argmax(values))
    low, high = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    found = minimize_scalar(lambda f: -magnitude([f])[0], bounds=(low, high), method="bounded",
                            options={"xatol": 1e-9})
    if -found.fun < values[k]:  # the peak at an end of the band: the grid point is the maximum
        return float(grid[k]), float(values[k])
    return float(found.x), float(-found.fun)


def transmissibility_peak(plant: LinearPlant, form, fmin_hz: float = 0.1,
                          fmax_hz: float = 100.0) -> tuple[float, float]:
    """(frequency Hz, |Y1/W|) of the quarter bus's body transmissibility's largest peak (``peak``)."""
    return peak(lambda f: body_transmissibility(plant, form, f), fmin_hz, fmax_hz)
