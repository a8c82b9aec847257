"""``hinf`` and ``h2``: output-feedback station controllers synthesised on the weighted quarter bus.

The synthesis (``controllers.robust_design``) gives a continuous controller K0: y0 -> F on the sensors
y = (suspension deflection, body acceleration, wheel acceleration) less the force's direct part,
y0 = y - D22 F. It is discretised for the control period T by the bilinear (Tustin) transform
(``scipy.signal.cont2discrete``) and run as one linear state-space update per call:

    y0_k = y_k - D22 F_(k-1),   F_k = C_d z_k + D_d y0_k,   z_(k+1) = A_d z_k + B_d y0_k,

F_(k-1) being the force the controller last gave, clipped. That subtraction is exact in the sampled
loop: the simulator's accelerometers at t_k read the accelerations under the force held over the
period before (``sim.analysis.frequency``), so y0_k is the design plant's C x_k.
``linear_form`` gives the continuous loop (the algebraic loop of y0 solved) and the sampled one (state
(z, F_(k-1))), so ``sim.frequency`` and the exact stationary statistics take both. Synthesis costs a
few seconds (the H-infinity bisection); it is done once per parameter set in a process.
"""

from __future__ import annotations

import functools

import numpy as np

from controllers.base import Controller
from controllers.lqr import float_inputs
from controllers.robust_design import MEASUREMENTS, RobustParams, Synthesis, force_feedthrough, synthesise


@functools.lru_cache(maxsize=16)
def _design(kind: str, params: RobustParams, name: str) -> Synthesis:
    return synthesise(kind, params, name)


@functools.lru_cache(maxsize=16)
def _discrete(kind: str, params: RobustParams, period_s: float) -> tuple[np.ndarray, ...]:
    """(A_d, B_d, C_d, D_d) of the module text, once per design and period in a process (a few small
    solves, ~10 ms on a busy machine: more than an episode's control law); read-only, copied by each controller."""
    from scipy import signal

    s = _design(kind, params, kind)
    a_d, b_d, c_d, d_d, _ = signal.cont2discrete((s.a, s.b, s.c.reshape(1, -1), s.d.reshape(1, -1)), period_s,
                                                 method="bilinear")
    matrices = (a_d, b_d, c_d.ravel(), d_d.ravel())
    for matrix in matrices:
        matrix.flags.writeable = False
    return matrices


class RobustController(Controller):
    """The synthesised controller of the module text. Vectorised over buses."""

    Params = RobustParams
    vectorised = True
    kind = ""  # "hinf" or "h2"

    def __init__(self, params, control_period_s, force_limit_n=None):
        super().__init__(params, control_period_s, force_limit_n)
        self.synthesis = _design(self.kind, params, self.kind)
        self._a, self._b, self._c, self._d = (m.copy() for m in _discrete(self.kind, params, self.control_period_s))
        self._feedthrough = force_feedthrough(params)
        self._feedthrough_floats = self._feedthrough.tolist()
        self.reset()

    def reset(self) -> None:
        self._state = None  # z_k: (n_z,) or (n_z, buses)
        self._force = 0.0  # F_(k-1), N

    def __call__(self, observation):
        inputs = float_inputs(observation, MEASUREMENTS)
        if inputs is not None and inputs[1] and (self._state is None or self._state.ndim == 1):
            return self._call_one(*(values[0] for values in inputs[0]))
        y = [np.asarray(observation[key], dtype=float) for key in MEASUREMENTS]
        g = self._feedthrough
        y0 = np.array([y[0], y[1] - g[1] * self._force, y[2] - g[2] * self._force])
        if self._state is None:
            self._state = np.zeros((len(self._a),) + y0.shape[1:])
        force = self._c @ self._state + self._d @ y0
        self._state = self._a @ self._state + self._b @ y0
        force = self.clip(force[()] if np.ndim(force) == 0 else force)
        self._force = force
        return force

    def _call_one(self, deflection: float, body_acceleration: float, wheel_acceleration: float) -> float:
        """``__call__`` of one bus from its measurements as Python floats: y0 built from floats (the same
        numbers), then the same four products on the same arrays (numpy's BLAS calls, so bit for bit)."""
        g, previous = self._feedthrough_floats, self._force
        y0 = np.array([deflection, body_acceleration - g[1] * previous, wheel_acceleration - g[2] * previous])
        if self._state is None:
            self._state = np.zeros(len(self._a))
        force = self._c @ self._state + self._d @ y0
        self._state = self._a @ self._state + self._b @ y0
        self._force = force = self.clip(float(force))
        return force

    def linear_form(self, sampled: bool = False):
        """The ``sim.analysis.frequency_forms.LinearController`` of the module text (force unlimited)."""
        from sim.analysis.frequency_forms import LinearController

        g = -self._feedthrough
        if sampled:
            a, b, c, d = self._a, self._b, self._c, self._d
            n = len(a)
            big_a = np.zeros((n + 1, n + 1))
            big_a[:n, :n], big_a[:n, n] = a, b @ g
            big_a[n, :n], big_a[n, n] = c, d @ g
            return LinearController(MEASUREMENTS, big_a, np.vstack([b, d]), np.append(c, d @ g), d, sampled=True)
        s = self.synthesis
        m = np.linalg.inv(np.eye(3) - np.outer(g, s.d))  # y0 = m (y + g Ck z)
        return LinearController(MEASUREMENTS, s.a + s.b @ m @ np.outer(g, s.c), s.b @ m,
                                s.c + s.d @ m @ np.outer(g, s.c), s.d @ m, sampled=False)


class HInf(RobustController):
    """H-infinity output feedback (``controllers.robust_design``: SB10AD, verified gamma bisection)."""

    kind = "hinf"


class H2(RobustController):
    """H2 (LQG-like) output feedback (``control.h2syn``)."""

    kind = "h2"
