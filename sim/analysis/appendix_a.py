"""Appendix A of the paper, solved without MuJoCo: the independent reference of the model.

    m1 Y1'' = -c1 (Y1' - Y2') - k1 (Y1 - Y2) + F
    m2 Y2'' =  c1 (Y1' - Y2') + k1 (Y1 - Y2) + c2 (W' - Y2') + k2 (W - Y2) - F

State x = (Y1, Y1', Y2, Y2'). The force is held constant over each control
period (zero-order hold), as the simulator applies it. The equations are
linear, so the motion is the sum of two parts, each solved its own way: the
response to the road from rest, integrated once over the whole run by scipy's
DOP853 at tight tolerance (``road_response``), and the response to the held
forces, exact per period from the matrix exponential (``held_input_matrices``).
"""

from __future__ import annotations

import collections
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from models.quarter_bus import PlantParameters
from sim.roads.base import Road

# Tolerances of the road's response, one integration over the whole run (m, m/s; scipy takes no
# rtol under 100 machine epsilons). The half bus's step, PD, 5 s: 3.8e-14 m from the same run
# integrated period by period from rest at rtol 1e-12 or 1e-13 (which agree to 3e-16 m); at
# rtol 1e-13 the single integration was 1.3e-12 m off (the road's kinks).
RTOL = 3e-14
ATOL = 3e-16


def state_matrices(plant: PlantParameters) -> tuple[np.ndarray, np.ndarray]:
    """Returns (A, B) of x' = A x + B u with u = (F, W, W')."""
    m1, m2, k1, k2, c1, c2 = plant.m1, plant.m2, plant.k1, plant.k2, plant.c1, plant.c2
    a = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [-k1 / m1, -c1 / m1, k1 / m1, c1 / m1],
        [0.0, 0.0, 0.0, 1.0],
        [k1 / m2, c1 / m2, -(k1 + k2) / m2, -(c1 + c2) / m2],
    ])
    b = np.array([
        [0.0, 0.0, 0.0],
        [1.0 / m1, 0.0, 0.0],
        [0.0, 0.0, 0.0],
        [-1.0 / m2, k2 / m2, c2 / m2],
    ])
    return a, b


def held_input_matrices(a: np.ndarray, b: np.ndarray, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, Gamma) with x(t + T) = Phi x(t) + Gamma u for x' = A x + B u, u held over T = ``period_s``.

    Exact (to rounding): both are blocks of expm([[A, B], [0, 0]] T).
    """
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = a, b
    exponential = expm(block * period_s)
    return exponential[:n, :n], exponential[:n, n:]


def road_response(derivative: Callable, size: int, times: np.ndarray) -> np.ndarray:
    """The solution of x' = ``derivative(t, x)`` from x(0) = 0 at ``times`` (from 0, increasing):
    (len(times), size), by one DOP853 integration at ``RTOL``, ``ATOL``."""
    solution = solve_ivp(derivative, (0.0, float(times[-1])), np.zeros(size), method="DOP853", rtol=RTOL,
                         atol=ATOL, t_eval=times)
    if solution.status != 0:
        raise RuntimeError(f"the reference's road response failed: {solution.message}")
    return solution.y.T


def open_loop_poles(plant: PlantParameters) -> np.ndarray:
    """Eigenvalues of A, sorted by real part (most damped first), rad/s."""
    poles = np.linalg.eigvals(state_matrices(plant)[0])
    return poles[np.lexsort((poles.imag, poles.real))]


def observation(x: np.ndarray, acceleration: np.ndarray) -> collections.OrderedDict:
    """The task's observation computed from a reference state, for closed-loop runs."""
    return collections.OrderedDict(
        suspension_deflection=np.array(x[0] - x[2]),
        suspension_velocity=np.array(x[1] - x[3]),
        body_acceleration=np.array(acceleration[0]),
        body_velocity=np.array(x[1]),
        wheel_acceleration=np.array(acceleration[1]),
        wheel_velocity=np.array(x[3]),
    )


def simulate(
    plant: PlantParameters,
    road: Road,
    control_period_s: float,
    steps: int,
    controller: Callable | None = None,
    force_limit_n: float | None = None,
) -> dict[str, np.ndarray]:
    """Integrates Appendix A over ``steps`` control periods from rest.

    Args:
        plant: Table 1 parameters.
        road: the road profile.
        control_period_s: the hold period of F, s.
        steps: number of periods.
        controller: maps an observation to F (None: F = 0, open loop).
        force_limit_n: bound on |F|, N (None: unlimited).

    Returns:
        Arrays at the period starts t_k (length ``steps``): t, Y1, Y1_dot, Y2,
        Y2_dot, F (held over [t_k, t_k+1)) and body_acc (Y1'' at t_k with F_k).
    """
    a, b = state_matrices(plant)

    def derivative(t, x, force):
        return a @ x + b @ (force, road.height(t), road.rate(t))

    times = np.arange(steps + 1) * control_period_s
    free = road_response(lambda t, x: derivative(t, x, 0.0), 4, times)  # F = 0: the road's part
    phi, gamma = held_input_matrices(a, b[:, :1], control_period_s)
    held = np.zeros(4)  # the part the forces held so far add
    previous_acc = np.zeros(2)
    rows = np.zeros((steps, 7))
    for k in range(steps):
        x = free[k] + held
        force = 0.0
        if controller is not None:
            force = float(controller(observation(x, previous_acc)))
        if force_limit_n is not None:
            force = min(max(force, -force_limit_n), force_limit_n)
        rows[k] = (times[k], *x, force, derivative(times[k], x, force)[1])
        held = phi @ held + gamma[:, 0] * force
        previous_acc = derivative(times[k + 1], free[k + 1] + held, force)[[1, 3]]
    return dict(zip(("t", "Y1", "Y1_dot", "Y2", "Y2_dot", "F", "body_acc"), rows.T))
