"""LQR from the linear quarter bus, with the tyre deflection estimated from the accelerometers.

Design model (Appendix A written in the road-relative states of Hrovat's
classic formulation, so no absolute position is needed):

    x = (x1, x2, x3, x4) = (Y1 - Y2, Y1', Y2 - W, Y2'),   u = F,   disturbance W'
    x1' = x2 - x4
    x2' = (-k1 x1 - c1 (x2 - x4) + F) / m1                      (= Y1'', the body acceleration)
    x3' = x4 - W'
    x4' = (k1 x1 + c1 (x2 - x4) - k2 x3 - c2 (x4 - W') - F) / m2

Cost, each term divided by the square of its reference value (Bryson's rule):

    J = integral of (Y1'' / a_ref)^2 + (x1 / s_ref)^2 + (x3 / t_ref)^2 + (F / F_ref)^2 dt

Y1'' = C x + D F holds F, so the cost has a cross term: Q = qa C'C + diag(qs, 0, qt, 0),
N = qa C' D, R = qa D^2 + qf. The gain is continuous-time, F = -K x with
K = R^-1 (B' P + N'), P from ``scipy.linalg.solve_continuous_are``; run at
1 kHz with the force held (ZOH) over each period, the sampled loop's poles
are those of the continuous design to within 0.3 % (tests/test_baselines.py).
The design model is the controller's own copy of Table 1 (``m1`` .. ``c2``
of its parameters), so changing ``plant.*`` alone tests robustness.

States a bus measures: x1 (displacement sensor across the suspension), x2
and x4 (integrated body and wheel accelerometers: the ``body_velocity`` and
``wheel_velocity`` observations). The tyre deflection x3 is not measured. It
is estimated without any road information: Newton's law for the whole quarter
bus gives the dynamic tyre force from the two accelerometers,
Ft = k2 (W - Y2) + c2 (W' - Y2') = m1 Y1'' + m2 Y2'' (the suspension and the
actuator are internal forces), and the tyre, a spring and damper in parallel,
obeys c2 x3' + k2 x3 = -Ft. The estimator integrates that first-order ODE
(pole -k2 / c2 = -33 rad/s for Table 1), exactly over each period with Ft
taken as the mean of its values at the period's ends:

    x3_k = e^(-a T) x3_(k-1) - (1 - e^(-a T)) (Ft_(k-1) + Ft_k) / (2 k2),   a = k2 / c2,

starting from the quasi-static x3_0 = -Ft_0 / k2. Its error decays with the
tyre's own time constant (30 ms) and does not depend on the actuator.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
from scipy import linalg

from controllers.base import Controller
from controllers.registry import register
from sim.errors import ConfigError


@dataclasses.dataclass(frozen=True)
class LQRParams:
    """Cost references (Bryson's rule) and the design model.

    Attributes:
        acc_ref_m_s2: body acceleration that costs as much as each other reference, m/s^2.
        travel_ref_m: suspension travel reference, m.
        tyre_ref_m: tyre deflection reference, m (the static deflection is 0.55 mm per kN).
        force_ref_n: actuator force reference, N.
        m1, m2, k1, k2, c1, c2: the design model (Table 1), kg, N/m, N s/m.
    """

    acc_ref_m_s2: float = 1.0
    travel_ref_m: float = 0.05
    tyre_ref_m: float = 0.005
    force_ref_n: float = 5000.0
    m1: float = 2500.0
    m2: float = 320.0
    k1: float = 80000.0
    k2: float = 500000.0
    c1: float = 350.0
    c2: float = 15020.0

    def __post_init__(self):
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if not value > 0:
                raise ValueError(f"{field.name}: {value!r} must be > 0")


def design_model(p: LQRParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """(A, B, E, C, D) of the module text: x' = A x + B F + E W', Y1'' = C x + D F."""
    m1, m2, k1, k2, c1, c2 = p.m1, p.m2, p.k1, p.k2, p.c1, p.c2
    a = np.array([
        [0.0, 1.0, 0.0, -1.0],
        [-k1 / m1, -c1 / m1, 0.0, c1 / m1],
        [0.0, 0.0, 0.0, 1.0],
        [k1 / m2, c1 / m2, -k2 / m2, -(c1 + c2) / m2],
    ])
    b = np.array([0.0, 1.0 / m1, 0.0, -1.0 / m2])
    e = np.array([0.0, 0.0, -1.0, c2 / m2])
    return a, b, e, a[1].copy(), 1.0 / m1


def cost_matrices(p: LQRParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Q, R, N) of J = integral x'Qx + 2 x'N F + F'RF (module text)."""
    _, _, _, c, d = design_model(p)
    qa, qs, qt, qf = (1.0 / p.acc_ref_m_s2**2, 1.0 / p.travel_ref_m**2, 1.0 / p.tyre_ref_m**2,
                      1.0 / p.force_ref_n**2)
    q = qa * np.outer(c, c) + np.diag([qs, 0.0, qt, 0.0])
    return q, np.array([[qa * d * d + qf]]), (qa * d * c).reshape(4, 1)


def lqr_gain(p: LQRParams) -> np.ndarray:
    """K (shape (4,)) of F = -K x, N per state unit (N/m, N s/m, N/m, N s/m)."""
    a, b, _, _, _ = design_model(p)
    q, r, n = cost_matrices(p)
    b = b.reshape(4, 1)
    riccati = linalg.solve_continuous_are(a, b, q, r, s=n)
    return np.linalg.solve(r, b.T @ riccati + n.T).ravel()


def checked_design(name: str, params, solve, discrete: bool = False):
    """``solve()`` -> (gain, closed-loop matrix), refused unless the gain is finite and the loop stable.

    Degenerate references or design models pass each their own check (``controllers.base``'s
    magnitudes, > 0) and still leave the Riccati equation without a finite stabilising solution
    (a weight matrix singular in floating point, an overflow): that is bad input, not a bug.

    Raises:
        ConfigError: one line naming ``controllers.<name>``, the values that differ from the
        defaults, and why the design fails.
    """
    try:
        with np.errstate(over="raise", divide="raise", invalid="raise"):
            gain, closed = solve()
            poles = np.linalg.eigvals(closed)
        if not np.isfinite(gain).all():
            reason = "the gain is not finite"
        elif (np.abs(poles).max() >= 1.0) if discrete else (poles.real.max() >= 0.0):
            reason = "the closed loop it gives is not stable"
        else:
            return gain
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as error:
        reason = f"the Riccati equation has no finite solution ({' '.join(str(error).split())[:80]})"
    changed = [f"{f.name}={getattr(params, f.name)!r}" for f in dataclasses.fields(params)
               if f.default is not dataclasses.MISSING and getattr(params, f.name) != f.default]
    raise ConfigError(f"controllers.{name}: the LQR design fails with "
                      f"{', '.join(changed) or 'these parameters'}: {reason}; allowed: references (and a design "
                      "model) within about 1e6 of the defaults, the cost's terms weighed against each other")


def tyre_deflection_step(previous_force, previous_estimate, tyre_force, decay, k2):
    """x3_hat of the module text after a period of tyre force ``tyre_force`` (full_lqr's t_hat: per corner)."""
    if previous_force is None:
        return -tyre_force / k2
    mean_force = 0.5 * (previous_force + tyre_force)
    return decay * previous_estimate - (1.0 - decay) * mean_force / k2


def _gain_and_loop(p: LQRParams) -> tuple[np.ndarray, np.ndarray]:
    a, b, *_ = design_model(p)
    gain = lqr_gain(p)
    return gain, a - np.outer(b, gain)


@functools.lru_cache(maxsize=32)
def cached_design(name: str, params, solve) -> np.ndarray:
    """``checked_design(name, params, lambda: solve(params))``, once per (name, parameters, design) in a
    process (a read-only gain: copy it): a Riccati solve and a pole check cost ~10 ms on a busy machine,
    more than a whole episode's control law. A refused design is not cached (it raises each time)."""
    gain = checked_design(name, params, lambda: solve(params))
    gain.flags.writeable = False
    return gain


# Up to this many buses (a bus's corners), the LQR runs on Python floats (``LQR.feedback_floats``).
_FLOAT_PATH_MAX = 8
# What the state estimate reads, in ``float_inputs``' order.
_ESTIMATOR_INPUTS = ("suspension_deflection", "body_velocity", "body_acceleration", "wheel_acceleration",
                     "wheel_velocity")


def float_inputs(observation, keys) -> tuple[list, bool] | None:
    """([each key's values as a list of Python floats], one bus) when every value is one float64 (a 0-d
    array, np.float64 or float) or every one an array of the same shape (n,), n <= ``_FLOAT_PATH_MAX``;
    else None (numpy's path: other shapes, dtypes, broadcasting)."""
    lists, shape = [], None
    for key in keys:
        value = observation[key]
        kind = type(value)
        if kind is np.ndarray and value.dtype.char == "d" and value.ndim <= 1 and value.size <= _FLOAT_PATH_MAX:
            items = value.tolist()
            value_shape = value.shape
        elif kind is float or kind is np.float64:
            items, value_shape = float(value), ()
        else:
            return None
        if shape is None:
            shape = value_shape
        elif value_shape != shape:
            return None
        lists.append([items] if value_shape == () else items)
    return lists, shape == ()


def _floats_of(value, n: int) -> list:
    """A state kept as a number (one bus) or an array, as ``n`` Python floats."""
    if type(value) is float:
        return [value] * n
    if type(value) is np.ndarray and value.shape == (n,):
        return value.tolist()
    return np.broadcast_to(np.asarray(value, dtype=float), (n,)).tolist()


@register("lqr")
class LQR(Controller):
    """F = -K (x1, x2, x3_hat, x4), clipped to the force limit; see the module text.

    After each call ``tyre_deflection_estimate`` holds x3_hat, m. Vectorised over buses.
    """

    Params = LQRParams
    vectorised = True
    design_name = "lqr"  # the config section its design errors name

    def __init__(self, params, control_period_s, force_limit_n=None):
        super().__init__(params, control_period_s, force_limit_n)
        self.gain = cached_design(self.design_name, params, _gain_and_loop).copy()
        rate = params.k2 / params.c2
        self._decay = math.exp(-rate * control_period_s)
        self.reset()

    def reset(self) -> None:
        self._tyre_force = None  # Ft at the previous call, N
        self.tyre_deflection_estimate = 0.0

    def __call__(self, observation):
        if type(self).state_estimate is LQR.state_estimate:  # a subclass's own estimate keeps the numpy path
            inputs = float_inputs(observation, _ESTIMATOR_INPUTS)
            if inputs is not None:
                return self.feedback_floats(*inputs)
        x1, x2, x3, x4 = self.state_estimate(observation)
        k1, k2, k3, k4 = self.gain
        force = -(k1 * x1 + k2 * x2 + k3 * x3 + k4 * x4)
        return self.clip(force[()])

    def feedback_floats(self, values: list, one: bool):
        """``__call__`` on ``float_inputs``' lists: the same operations in the same order on Python floats
        (IEEE doubles, so the same numbers), for a fraction of the cost of some fifteen numpy calls."""
        k1, k2, k3, k4 = self.gain.tolist()
        forces = [-(k1 * x1 + k2 * x2 + k3 * x3 + k4 * x4)
                  for x1, x2, x3, x4 in zip(*self._estimate_floats(values, one))]
        return self.clip(forces[0]) if one else self.clip(np.array(forces))

    def _estimate_floats(self, values: list, one: bool) -> tuple[list, list, list, list]:
        """``state_estimate``'s arithmetic per bus on ``float_inputs``' lists; the state kept as numbers for
        one bus, arrays for several."""
        p = self.params
        deflections, body_velocities, body_accelerations, wheel_accelerations, wheel_velocities = values
        m1, m2, k2, decay = p.m1, p.m2, p.k2, self._decay
        tyre_forces = [m1 * body + m2 * wheel for body, wheel in zip(body_accelerations, wheel_accelerations)]
        n = len(tyre_forces)
        previous = [None] * n if self._tyre_force is None else _floats_of(self._tyre_force, n)
        held = _floats_of(self.tyre_deflection_estimate, n)
        estimates = [tyre_deflection_step(before, estimate, force, decay, k2)
                     for estimate, before, force in zip(held, previous, tyre_forces)]
        if one:
            self._tyre_force, self.tyre_deflection_estimate = tyre_forces[0], estimates[0]
        else:
            self._tyre_force, self.tyre_deflection_estimate = np.array(tyre_forces), np.array(estimates)
        return deflections, body_velocities, estimates, wheel_velocities

    def state_estimate(self, observation) -> tuple:
        """(x1, x2, x3_hat, x4) of the module text from ``observation``; advances the x3 estimator."""
        inputs = float_inputs(observation, _ESTIMATOR_INPUTS)
        if inputs is not None:
            columns = self._estimate_floats(*inputs)
            return tuple(column[0] for column in columns) if inputs[1] else tuple(np.array(c) for c in columns)
        p = self.params
        tyre_force = (p.m1 * np.asarray(observation["body_acceleration"], dtype=float)
                      + p.m2 * np.asarray(observation["wheel_acceleration"], dtype=float))
        estimate = tyre_deflection_step(self._tyre_force, self.tyre_deflection_estimate, tyre_force, self._decay, p.k2)
        self._tyre_force, self.tyre_deflection_estimate = tyre_force, estimate
        return (np.asarray(observation["suspension_deflection"], dtype=float),
                np.asarray(observation["body_velocity"], dtype=float), estimate,
                np.asarray(observation["wheel_velocity"], dtype=float))
