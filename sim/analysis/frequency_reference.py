"""The frequency responses' independent references: Appendix A with python-control, and the reference's plant.

``reference_response`` is the quarter bus's continuous closed loop written from Appendix A
(``sim.analysis.reference``, one station) and the controllers' laws as the papers state them,
solved with python-control; ``vehicle_reference_difference`` compares any vehicle's loop on the
linearised MuJoCo plant with the same law on ``sim.analysis.frequency_plant.reference_plant``,
the state matrices written from the equations of motion without MuJoCo.
"""

from __future__ import annotations

import math

import numpy as np

from sim.analysis.frequency import NotLinearError, linear_form, reference_plant, response
from sim.analysis.frequency_plant import OUTPUTS, LinearPlant


def reference_response(plant_parameters, controller, frequency_hz) -> dict[str, np.ndarray]:
    """The continuous closed loop from Appendix A (``sim.analysis.reference``, one station) with python-control.

    Written from the equations, not from MuJoCo or ``linear_form``: the controllers' laws as
    the papers state them, the LQR with the true tyre deflection (its estimator obeys the tyre's
    own ODE, so in steady state it equals x3), a road displacement input.
    """
    import control  # python-control: a dependency (the hinf and h2 synthesis need it too)

    from controllers.lqr import LQR
    from controllers.passive import Passive
    from controllers.pid import PID
    from controllers.skyhook import Dampers
    from models.vehicle import from_plant
    from sim.analysis.reference import paired_state_matrices

    p = plant_parameters
    a, b = paired_state_matrices(from_plant(p))  # x = (Y1, Y1', Y2, Y2'), u = (F, W, W')
    # measured: defl, defl rate, Y1', Y2', Y2 - W; outputs: Y1'', defl, Ft, Y2 - W
    c_meas = np.array([[1, 0, -1, 0], [0, 1, 0, -1], [0, 1, 0, 0], [0, 0, 0, 1], [0, 0, 1, 0]], dtype=float)
    d_meas = np.zeros((5, 3))
    d_meas[4, 1] = -1.0
    c_out = np.vstack([a[1], [1, 0, -1, 0], [0, 0, -p.k2, -p.c2], [0, 0, 1, 0]])
    d_out = np.vstack([b[1], [0, 0, 0], [0, p.k2, p.c2], [0, -1, 0]])
    plant_ss = control.ss(a, b, np.vstack([c_out, c_meas]), np.vstack([d_out, d_meas]))
    # controller: F from (defl, defl rate, Y1', Y2', x3)
    if isinstance(controller, Passive):
        gains, integral = np.zeros(5), 0.0
    elif isinstance(controller, Dampers):
        gains = np.array([0, 0, -getattr(controller.params, "c_sky", 0.0),
                          getattr(controller.params, "c_ground", 0.0), 0.0])
        integral = 0.0
    elif isinstance(controller, PID):
        gains, integral = np.array([-controller.kp, -controller.kd, 0, 0, 0]), controller.ki
    elif isinstance(controller, LQR):
        k = controller.gain
        gains, integral = np.array([-k[0], 0, -k[1], -k[3], -k[2]]), 0.0
    else:
        raise NotLinearError(f"no reference law for {type(controller).__name__}")
    if integral:
        law = control.ss([[0.0]], [[-1.0, 0, 0, 0, 0]], [[integral]], [gains])
    else:
        law = control.ss(np.zeros((0, 0)), np.zeros((0, 5)), np.zeros((1, 0)), [gains])
    # feedback from the measured outputs (rows 4..8) into F (input 0)
    route_in = np.zeros((9, 5))
    route_in[4:, :] = np.eye(5)
    route_out = np.zeros((3, 1))
    route_out[0, 0] = 1.0
    loop = control.feedback(plant_ss, control.ss([], [], [], route_out) * law * control.ss([], [], [], route_in.T),
                            sign=+1)
    omega = 2 * math.pi * np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    values = np.array([loop(1j * w) for w in omega])  # (K, 9, 3)
    displacement = values[:, :4, 1] + 1j * omega[:, None] * values[:, :4, 2]
    return dict(zip(OUTPUTS, displacement.T))


def reference_difference(plant_parameters, controller, linear: LinearPlant, frequency_hz) -> float:
    """Max relative difference of MuJoCo's continuous loop from the Appendix A reference, all outputs."""
    ours = response(linear, linear_form(controller, sampled=False), frequency_hz)
    theirs = reference_response(plant_parameters, controller, frequency_hz)
    return _largest_difference(ours, theirs, OUTPUTS)


def vehicle_reference_difference(linear: LinearPlant, law, frequency_hz) -> float:
    """Max relative difference of the continuous loop of ``law`` (a ``VehicleLaw``) on the linearised MuJoCo
    plant from the same law on ``reference_plant``, over every station's road and every output."""
    reference = reference_plant(linear.vehicle, linear.control_period_s)
    worst = 0.0
    for station in range(len(linear.vehicle.stations)):
        ours = response(linear, law, frequency_hz, road_input=station)
        theirs = response(reference, law, frequency_hz, road_input=station)
        worst = max(worst, _largest_difference(ours, theirs, reference.outputs))
    return worst


def _largest_difference(ours, theirs, names) -> float:
    """max over ``names`` and frequencies of |ours - theirs| / |theirs| (floored at 1e-300)."""
    return max(float(np.max(np.abs(ours[k] - theirs[k]) / np.maximum(np.abs(theirs[k]), 1e-300))) for k in names)
