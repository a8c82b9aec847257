"""Appendix A of the paper, solved without MuJoCo: the independent reference of the model.

    m1 Y1'' = -c1 (Y1' - Y2') - k1 (Y1 - Y2) + F
    m2 Y2'' =  c1 (Y1' - Y2') + k1 (Y1 - Y2) + c2 (W' - Y2') + k2 (W - Y2) - F

State x = (Y1, Y1', Y2, Y2'). The force is held constant over each control
period (zero-order hold), as the simulator applies it; each period is
integrated by scipy's DOP853 at tight tolerance.
"""

from __future__ import annotations

import collections
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from models.quarter_bus import PlantParameters
from sim.roads.base import Road

RTOL = 1e-12
ATOL = 1e-14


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

    x = np.zeros(4)
    previous_acc = np.zeros(2)
    rows = np.zeros((steps, 7))
    for k in range(steps):
        t = k * control_period_s
        force = 0.0
        if controller is not None:
            force = float(controller(observation(x, previous_acc)))
        if force_limit_n is not None:
            force = min(max(force, -force_limit_n), force_limit_n)
        rows[k] = (t, *x, force, derivative(t, x, force)[1])
        end = (k + 1) * control_period_s
        solution = solve_ivp(derivative, (t, end), x, method="DOP853", rtol=RTOL, atol=ATOL, args=(force,))
        x = solution.y[:, -1]
        rate = derivative(end, x, force)
        previous_acc = rate[[1, 3]]
    return dict(zip(("t", "Y1", "Y1_dot", "Y2", "Y2_dot", "F", "body_acc"), rows.T))
