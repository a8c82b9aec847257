"""H-infinity and H2 synthesis of a quarter-bus station controller from weighted performance channels.

Design plant: the quarter bus of ``controllers.lqr.design_model`` (Appendix A in Hrovat's road-relative
states x = (Y1 - Y2, Y1', Y2 - W, Y2'), input F, disturbance W'), with the generalised plant

    inputs   w = (d, n1, n2, n3), u = F               W' = v_r d (the road-input weight, m/s)
    outputs  z = (q_a Wk(s) Y1'', x1 / s_ref, x3 / t_ref, F / F_ref)
    measured y = (x1 + e1 n1, Y1'' + e2 n2, Y2'' + e3 n3)

where y are the sensors every other controller gets (``suspension_deflection``,
``body_acceleration``, ``wheel_acceleration``) with their noise levels e_i. A velocity road
weight is a constant because a random road's velocity is white (ISO 8608: displacement PSD ~ n^-2).

Wk(s) is the rational approximation of ISO 2631-1's Wk that keeps the weighting proper and drops
its band limiting: the a-v transition times the upward step, H_t(s) H_s(s) (4 states), from the
standard's parameters ``sim.analysis.comfort.WK_PARAMETERS``. Against the standard's whole filter
(``comfort.wk_analog_gain``, band limits included) its gain is within 1.3 % from 1 to 20 Hz, 3.1 % from
0.8 to 50 Hz and 19 % from 0.5 to 80 Hz (tests/test_robust.py prints and holds these figures); beyond,
it over-weights (the band limits it drops), where a bus body's response is small.

The robust presets (``ROBUST_PRESETS``, hinf's and h2's) add the uncertainty channel of docs/robust.md: the spring's
and damper's error, k1 r_k d_k (Y1 - Y2) + c1 r_c d_c (Y1' - Y2') with real |d| <= 1, is a force between body
and wheel as F is, so it leaves the plant as z_D = alpha (r_k k1 x1 + r_c c1 (Y1' - Y2')) and comes back as
w_D = Delta z_D / alpha where F enters (body, wheel, accelerometers). For real d_k, d_c the error is W(s) times
a stable operator of gain <= 1, W(s) = r_k k1 + r_c c1 s, so by small gain the loop is stable for every k1
and c1 within the radii when the closed loop's H-infinity norm w_D -> z_D (``Synthesis.delta_norm``) is below
1; the synthesis refuses a design where it is not. alpha (``delta_scale``) is a constant D-scale: it leaves
w_D -> z_D unchanged and balances the cross terms (``controllers.robust_dscale`` finds the gamma-minimising one).
H2 on the same augmented plant minimises the 2-norm of every channel, w_D -> z_D among them, which bounds no
loop gain: its design is robustly stable only where the bound, computed on its closed loop after the synthesis
(the same H-infinity norm), is below 1, and it is refused where not; it takes hinf's alpha, which there weighs
the channel's input against its output in the cost (docs/robust.md, "A robust h2").

The accelerations feel F directly (D22 = (0, 1/m1, -1/m2)): the synthesis is done for y0 = y - D22 F
(D22 = 0, as ``h2syn`` needs) and the controller forms y0 from its own force (``controllers.hinf``).
Synthesis: ``control.hinfsyn`` (slycot SB10AD) or ``control.h2syn`` (SB10HD).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from controllers.lqr import LQRParams, design_model
from sim.analysis.comfort import WK_PARAMETERS
from sim.errors import ConfigError

# The three shipped designs (after MathWorks' "Robust Control of an Active Suspension"): the weight on
# Wk-weighted body acceleration (per m/s^2), the travel and tyre references (m), the force reference (N).
PRESETS = {
    "comfort": dict(acc_weight=1.0, travel_ref_m=0.08, tyre_ref_m=0.02, force_ref_n=4000.0),
    "balanced": dict(acc_weight=1.0, travel_ref_m=0.05, tyre_ref_m=0.005, force_ref_n=5000.0),
    "road_holding": dict(acc_weight=0.3, travel_ref_m=0.05, tyre_ref_m=0.002, force_ref_n=5000.0),
}
for _name in PRESETS:  # the nominal designs: no uncertainty channel
    PRESETS[_name].update(k1_radius=0.0, c1_radius=0.0, delta_scale=1.0)
# The robust designs (hinf and h2): each nominal design's weights with the spring's and damper's uncertainty
# pulled out as Delta, k1 within +/-20 % and c1 within +/-80 % (the robustness sweeps' widest: k1 +/-20 %, a
# worn damper at a fifth), and the D-scale that minimises hinf's gamma (``controllers.robust_dscale``, 3 digits).
ROBUST_PRESETS = {"robust_comfort": 0.000859, "robust_balanced": 0.000603, "robust_road_holding": 0.000439}
for _name, _scale in ROBUST_PRESETS.items():
    PRESETS[_name] = {**PRESETS[_name.removeprefix("robust_")], "k1_radius": 0.2, "c1_radius": 0.8,
                      "delta_scale": _scale}

UNCERTAIN = ("k1_radius", "c1_radius")  # the relative uncertainty of the spring and the damper (Delta)
MEASUREMENTS = ("suspension_deflection", "body_acceleration", "wheel_acceleration")


class SynthesisError(ConfigError):
    """The weights admit no controller (no stabilising solution, a norm or small-gain bound not met): a design
    study counts such a design as infeasible, where a command refuses it in one line."""


@dataclasses.dataclass(frozen=True)
class RobustParams:
    """Weights of the generalised plant (module text) and the design model.

    Attributes:
        preset: comfort, balanced or road_holding: the defaults of the four weights below.
        acc_weight, travel_ref_m, tyre_ref_m, force_ref_n: q_a (per m/s^2), s_ref (m), t_ref (m), F_ref (N);
            None: the preset's.
        acc_weight_num, acc_weight_den: a rational weight on the body acceleration in place of Wk(s)
            (polynomials in s, highest power first, proper); None: the Wk approximation.
        road_velocity_m_s: v_r, the road-input weight, m/s.
        deflection_noise_m, body_acc_noise_m_s2, wheel_acc_noise_m_s2: e1, e2, e3, the sensors' noise weights.
        norm_max: the synthesis fails unless the closed loop's norm (gamma of H-infinity, or the H2 norm)
            is at most this; None: any.
        k1_radius, c1_radius: r_k, r_c, the relative uncertainty of k1 and c1 pulled out as Delta (0 and 0: no
            uncertainty channel, the nominal design); None: the preset's.
        delta_scale: alpha, the uncertainty channel's D-scale (module text); None: the preset's.
        m1, m2, k1, k2, c1, c2: the design model (Table 1), kg, N/m, N s/m.
    """

    preset: str = "balanced"
    acc_weight: float | None = None
    travel_ref_m: float | None = None
    tyre_ref_m: float | None = None
    force_ref_n: float | None = None
    acc_weight_num: tuple[float, ...] | None = None
    acc_weight_den: tuple[float, ...] | None = None
    road_velocity_m_s: float = 0.1
    deflection_noise_m: float = 1e-4
    body_acc_noise_m_s2: float = 0.01
    wheel_acc_noise_m_s2: float = 0.1
    norm_max: float | None = None
    k1_radius: float | None = None
    c1_radius: float | None = None
    delta_scale: float | None = None
    m1: float = 2500.0
    m2: float = 320.0
    k1: float = 80000.0
    k2: float = 500000.0
    c1: float = 350.0
    c2: float = 15020.0

    def __post_init__(self):
        if self.preset not in PRESETS:
            raise ValueError(f"preset: {self.preset!r} is not a design; choose one of: {', '.join(PRESETS)}")
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if field.name in ("preset", "acc_weight_num", "acc_weight_den") or value is None:
                continue
            if field.name in UNCERTAIN:
                if not 0.0 <= value < 1.0:
                    raise ValueError(f"{field.name}: {value!r} must be in [0, 1): the relative change of "
                                     f"{field.name[:2]} that the small-gain guarantee covers (0: none)")
                continue
            if not value > 0:
                raise ValueError(f"{field.name}: {value!r} must be > 0")
        given = (self.acc_weight_num is None, self.acc_weight_den is None)
        if given[0] != given[1]:
            raise ValueError("acc_weight_num: give acc_weight_num and acc_weight_den together, or neither")
        if self.acc_weight_num is not None:
            num = _polynomial("acc_weight_num", self.acc_weight_num)
            den = _polynomial("acc_weight_den", self.acc_weight_den)
            if den[0] == 0.0:
                raise ValueError(f"acc_weight_den: {list(den)} must have a nonzero leading coefficient")
            if len(np.trim_zeros(num, "f")) > len(den):
                raise ValueError(f"acc_weight_num: {list(num)} over {list(den)} is improper (a numerator of "
                                 "higher degree than the denominator); allowed: a proper weight")
            if np.roots(den).real.max(initial=-1.0) >= 0.0:
                raise ValueError(f"acc_weight_den: {list(den)} has a pole in the closed right half-plane; "
                                 "allowed: a stable weight")
            object.__setattr__(self, "acc_weight_num", tuple(num))
            object.__setattr__(self, "acc_weight_den", tuple(den))

    def weight(self, name: str) -> float:
        """acc_weight, travel_ref_m, tyre_ref_m, force_ref_n, k1_radius or c1_radius: the value given, else
        the preset's."""
        value = getattr(self, name)
        return PRESETS[self.preset][name] if value is None else value


def _polynomial(name: str, value) -> np.ndarray:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) == 0:
        raise ValueError(f"{name}: {value!r} must be a non-empty list of numbers (a polynomial in s)")
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value):
        raise ValueError(f"{name}: {list(value)!r} must be a list of finite numbers (one per power of s)")
    return np.asarray(value, dtype=float)


def wk_rational() -> tuple[np.ndarray, np.ndarray]:
    """(num, den) in s of H_t(s) H_s(s), the Wk approximation of the module text."""
    p = WK_PARAMETERS
    w3, w4, w5, w6 = (2.0 * math.pi * p[f] for f in ("f3", "f4", "f5", "f6"))
    transition = ([1.0 / w3, 1.0], [1.0 / w4**2, 1.0 / (p["q4"] * w4), 1.0])
    step = ([(w5 / w6) ** 2 / w5**2, (w5 / w6) ** 2 / (p["q5"] * w5), (w5 / w6) ** 2],
            [1.0 / w6**2, 1.0 / (p["q6"] * w6), 1.0])
    return np.polymul(transition[0], step[0]), np.polymul(transition[1], step[1])


def _weight_ss(params: RobustParams):
    from scipy import signal

    if params.acc_weight_num is None:
        num, den = wk_rational()
    else:
        num, den = np.asarray(params.acc_weight_num), np.asarray(params.acc_weight_den)
    a, b, c, d = signal.tf2ss(num, den)
    return a, b.ravel(), c.ravel(), float(d.ravel()[0]) if d.size else 0.0


def design_lqr_params(params: RobustParams) -> LQRParams:
    return LQRParams(m1=params.m1, m2=params.m2, k1=params.k1, k2=params.k2, c1=params.c1, c2=params.c2)


def uncertain(params: RobustParams) -> bool:
    """Whether the generalised plant has the uncertainty channel (a radius of k1 or c1 above 0)."""
    return any(params.weight(name) > 0.0 for name in UNCERTAIN)


def generalised_plant(params: RobustParams):
    """``control.StateSpace`` P: inputs (d, n1, n2, n3, [w_D], F), outputs (z, [z_D], y0) of the module text
    (D22 = 0); the uncertainty channel (w_D, z_D) only when ``uncertain(params)``."""
    import control

    a_p, b_p, e_p, c_acc, d_acc = design_model(design_lqr_params(params))
    a_w, b_w, c_w, d_w = _weight_ss(params)
    n_p, n_w = len(a_p), len(a_w)
    q_a = params.weight("acc_weight")
    v_r = params.road_velocity_m_s
    robust = uncertain(params)
    n_in, n_out = 6 if robust else 5, 8 if robust else 7
    y_row, f_col = n_out - 3, n_in - 1
    a = np.zeros((n_p + n_w, n_p + n_w))
    a[:n_p, :n_p] = a_p
    a[n_p:, :n_p] = np.outer(b_w, c_acc)
    a[n_p:, n_p:] = a_w
    b = np.zeros((n_p + n_w, n_in))
    c = np.zeros((n_out, n_p + n_w))
    d = np.zeros((n_out, n_in))
    b[:n_p, 0] = e_p * v_r
    # F, and w_D: the spring's and damper's error, a force between body and wheel as F is
    forces = (f_col, 4) if robust else (f_col,)
    for col in forces:
        b[:n_p, col] = b_p
        b[n_p:, col] = b_w * d_acc
        d[0, col] = q_a * d_w * d_acc
    c[0, :n_p], c[0, n_p:] = q_a * d_w * c_acc, q_a * c_w
    c[1, 0] = 1.0 / params.weight("travel_ref_m")
    c[2, 2] = 1.0 / params.weight("tyre_ref_m")
    d[3, f_col] = 1.0 / params.weight("force_ref_n")
    if robust:  # z_D = r_k k1 (Y1 - Y2) + r_c c1 (Y1' - Y2'): what the spring and damper may be off by
        alpha = params.weight("delta_scale")
        c[4, 0] = alpha * params.weight("k1_radius") * params.k1
        c[4, 1] = alpha * params.weight("c1_radius") * params.c1
        c[4, 3] = -c[4, 1]
        b[:, 4] /= alpha
        d[:, 4] /= alpha
        d[y_row + 1, 4], d[y_row + 2, 4] = d_acc / alpha, b_p[3] / alpha  # the accelerometers feel w_D
    c[y_row, 0] = 1.0                                        # suspension deflection
    c[y_row + 1, :n_p] = c_acc                               # body acceleration less F / m1
    c[y_row + 2, :n_p] = a_p[3]                              # wheel acceleration less -F / m2
    d[y_row, 1], d[y_row + 1, 2] = params.deflection_noise_m, params.body_acc_noise_m_s2
    d[y_row + 2, 0], d[y_row + 2, 3] = e_p[3] * v_r, params.wheel_acc_noise_m_s2
    return control.ss(a, b, c, d)


def force_feedthrough(params: RobustParams) -> np.ndarray:
    """D22: how F enters the measured (deflection, body acceleration, wheel acceleration), per N."""
    _, b_p, _, _, d_acc = design_model(design_lqr_params(params))
    return np.array([0.0, d_acc, b_p[3]])


@dataclasses.dataclass(frozen=True)
class Synthesis:
    """A synthesised controller y0 -> F (continuous) and what the synthesis reports.

    Attributes:
        a, b, c, d: the controller on y0 = y - D22 F (z' = a z + b y0, F = c z + d y0).
        closed_loop: the synthesis's closed loop w -> z (``control.StateSpace``).
        gamma: hinfsyn's gamma (its bound on the H-infinity norm), or the H2 norm for h2.
        norm: the closed loop's norm from every input (H-infinity or H2, as synthesised).
        road_norm: the same norm from the road input d to the performance channels z alone.
        delta_norm: the H-infinity norm of the closed loop from w_D to z_D, the small-gain bound: below 1, the
            loop is stable for every spring and damper within the radii (None: no uncertainty channel).
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    closed_loop: object
    gamma: float
    norm: float
    road_norm: float
    delta_norm: float | None = None


def synthesise(kind: str, params: RobustParams, name: str) -> Synthesis:
    """``kind`` "hinf" or "h2" on ``generalised_plant(params)``, F scaled by F_ref for conditioning.

    H2: ``control.h2syn`` (slycot SB10HD). H-infinity: slycot's SB10AD at a given gamma (``control.hinfsyn``
    always starts its search at gamma = 1e100 and, for the comfort weights, returns a controller whose
    closed loop exceeds the gamma it reports). A gamma counts as achieved only when the closed loop is
    stable and its norm, computed anew (``control.norm``), is at most gamma: the bisection (1 %) keeps
    the smallest achieved one and the design is the central controller at 1.05 times it.

    Raises:
        ConfigError: one line naming ``controllers.<name>``, when the synthesis finds no stabilising
        controller, or none with a norm below ``norm_max``.
    """
    import control

    robust = uncertain(params)
    plant = generalised_plant(params)
    scale = params.weight("force_ref_n")
    a, b, c, d = (np.array(m, dtype=float) for m in (plant.A, plant.B, plant.C, plant.D))
    b[:, -1] *= scale
    d[:, -1] *= scale
    scaled = control.ss(a, b, c, d)
    try:
        with np.errstate(all="ignore"):
            if kind == "h2":
                controller = control.h2syn(scaled, 3, 1)
            else:
                controller = _hinf_central(scaled, params.norm_max)
    except Exception as error:  # slycot's ValueError / ArithmeticError: no stabilising solution
        text = " ".join(str(error).split())[:120]
        raise SynthesisError(f"controllers.{name}: the {kind} synthesis finds no stabilising controller for "
                          f"these weights ({text}); allowed: weights and a design model that leave the "
                          "plant stabilisable from F and every sensor noisy") from None
    if controller is None:
        raise SynthesisError(f"controllers.{name}.norm_max: {params.norm_max!r} is infeasible: no stabilising "
                          f"{kind} controller has a closed-loop norm below it for these weights; allowed: a "
                          "larger norm_max, or other weights")
    closed = scaled.lft(controller, nu=1, ny=3)
    p = 2 if kind == "h2" else "inf"
    norm = float(control.norm(closed, p))
    if not np.all(np.linalg.eigvals(closed.A).real < 0) or not math.isfinite(norm):
        raise SynthesisError(f"controllers.{name}: the {kind} synthesis returned a closed loop that is not stable; "
                          "allowed: weights that leave the plant stabilisable from F")
    if params.norm_max is not None and norm > params.norm_max:
        raise SynthesisError(f"controllers.{name}.norm_max: {params.norm_max!r} is infeasible: the {kind} synthesis's "
                          f"closed-loop norm is {norm:.6g} for these weights; allowed: norm_max >= {norm:.6g}, "
                          "or other weights")
    gamma = getattr(controller, "gamma", norm)
    delta_norm = float(control.norm(closed[4, 4], "inf")) if robust else None
    if robust and not delta_norm < 1.0:
        raise SynthesisError(f"controllers.{name}: no {'H-infinity' if kind == 'hinf' else 'H2'} controller for these "
                          "weights keeps the small-gain "
                          f"bound below 1 on k1_radius {params.weight('k1_radius'):g}, c1_radius "
                          f"{params.weight('c1_radius'):g} (it is {delta_norm:.4g}); allowed: smaller radii, or "
                          "weights that leave the actuator more force (a larger force_ref_n)")
    return Synthesis(np.asarray(controller.A), np.asarray(controller.B), scale * np.asarray(controller.C).ravel(),
                     scale * np.asarray(controller.D).ravel(), closed, float(gamma), norm,
                     float(control.norm(closed[:4, 0], p)), delta_norm)


def _hinf_central(plant, gamma_max: float | None):
    """The central H-infinity controller at 1.05 x the smallest verified gamma (``synthesise``), or None
    when no gamma up to ``gamma_max`` is achieved."""
    import control
    import slycot

    def achieved(gamma):
        try:
            out = slycot.sb10ad(plant.nstates, plant.ninputs, plant.noutputs, 1, 3, gamma, plant.A, plant.B,
                                plant.C, plant.D, job=4)
        except (ValueError, ArithmeticError):
            return None
        closed = control.ss(*out[5:9])
        if np.linalg.eigvals(closed.A).real.max() >= 0 or control.norm(closed, "inf") > gamma * (1 + 1e-9):
            return None
        controller = control.ss(*out[1:5])
        controller.gamma = gamma
        return controller

    high = 1e2 if gamma_max is None else gamma_max
    if achieved(high) is None:
        return None
    low = 1e-4 * high
    while high / low > 1.01:
        middle = math.sqrt(low * high)
        low, high = (low, middle) if achieved(middle) is not None else (middle, high)
    return achieved(min(1.05 * high, gamma_max or math.inf)) or achieved(high)

