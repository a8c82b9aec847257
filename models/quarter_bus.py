"""The quarter bus's Table 1 plant, the names of the station's elements, and its nonlinear mechanisms.

The model is ``models.builder``'s (one station "" under a body in heave, ``build_spec`` here);
the mechanisms below (one-sided tyre, bump stops, hardening spring, asymmetric and quadratic
damper, semi-active damper) are added to any station of it by prefix. Parameters reach the
model through ``mujoco.MjSpec``, never by editing XML text.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

STANDARD_GRAVITY_M_S2 = 9.81

# Element names used across the project (they repeat the MJCF names).
BODY_JOINT = "body_heave"
WHEEL_JOINT = "wheel_heave"
ROAD_JOINT = "road_heave"
SUSPENSION_TENDON = "suspension"
TYRE_TENDON = "tyre"
ACTIVE_FORCE = "active_force"
ROAD_DRIVE = "road_drive"
TYRE_FORCE = "tyre_force"  # the one-sided tyre (tyre_liftoff): an actuator on the tyre tendon

INTEGRATORS = {
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}
INTEGRATOR_NAMES = tuple(INTEGRATORS)


@dataclass(frozen=True)
class PlantParameters:
    """The six parameters of Table 1, in SI units.

    Attributes:
        m1: bus body mass, kg.
        m2: suspension (wheel) mass, kg.
        k1: suspension spring constant, N/m.
        k2: wheel and tyre spring constant, N/m.
        c1: suspension damping constant, N s/m.
        c2: wheel and tyre damping constant, N s/m.
    """

    m1: float
    m2: float
    k1: float
    k2: float
    c1: float
    c2: float


def static_deflections_m(plant: PlantParameters, gravity_m_s2: float) -> tuple[float, float]:
    """Returns how far the suspension and tyre springs are compressed at rest, m."""
    suspension = plant.m1 * gravity_m_s2 / plant.k1
    tyre = (plant.m1 + plant.m2) * gravity_m_s2 / plant.k2
    return suspension, tyre


def write_plant(model: mujoco.MjModel, prefix: str, plant: PlantParameters, gravity_m_s2: float) -> None:
    """Writes ``plant``'s masses, springs, dampers and spring preloads into the quarter bus ``prefix`` (""
    for a lone one, ``bus<i>/`` for a batched copy) of a compiled model, as ``build_spec`` sets them; the
    caller then runs ``mujoco.mj_setConst`` (once for all copies)."""
    model.body(prefix + "bus_body").mass[0] = plant.m1
    model.body(prefix + "wheel").mass[0] = plant.m2
    suspension_preload, tyre_preload = static_deflections_m(plant, gravity_m_s2)
    for name, stiffness, damping, preload in ((SUSPENSION_TENDON, plant.k1, plant.c1, suspension_preload),
                                              (TYRE_TENDON, plant.k2, plant.c2, tyre_preload)):
        tendon = model.tendon(prefix + name).id
        model.tendon_stiffness[tendon] = stiffness
        model.tendon_damping[tendon] = damping
        model.tendon_lengthspring[tendon] = (preload, preload)


def build_spec(plant: PlantParameters, timestep_s: float, integrator: str = "RK4",
               gravity_m_s2: float = STANDARD_GRAVITY_M_S2, **add_ons) -> mujoco.MjSpec:
    """The spec of the quarter bus of ``plant``: ``models.builder.build_spec`` of
    ``models.vehicle.from_plant(plant)`` (the quarter bus's door, for the callers that hold its plant).

    ``add_ons`` (``tyre_liftoff``, ``bump_stops``, ``suspension``, ``semi_active``): as
    ``models.builder.build_spec``'s; none leaves the paper's linear plant, the model unchanged.
    """
    from models import builder  # above this module: it builds with the mechanisms below
    from models.vehicle import from_plant

    return builder.build_spec(from_plant(plant), timestep_s, integrator, gravity_m_s2, **add_ons)


@dataclass(frozen=True)
class SemiActiveDamper:
    """A continuously variable damper in place of the actuator: F = -c s' (+F on the body), SI units.

    Attributes:
        c_min_n_s_m, c_max_n_s_m: the range of its damping coefficient c, N s/m (0 <= c_min <= c_max).
        response_time_s: time constant of the first-order lag of c on its command, s.
    """

    c_min_n_s_m: float
    c_max_n_s_m: float
    response_time_s: float

    def coefficient(self, force_n, deflection_rate_m_s):
        """The command c whose force -c s' is nearest the requested ``force_n`` at this s' (floats or
        arrays): -force / s' clipped to [c_min, c_max], so a request that would push (F s' > 0) gets
        c_min. At s' = 0 every c gives no force; the command is then c_min (the valve open)."""
        force = np.asarray(force_n, dtype=float)
        rate = np.asarray(deflection_rate_m_s, dtype=float)
        moving = rate != 0.0
        wanted = np.divide(-force, rate, out=np.zeros(np.broadcast(force, rate).shape), where=moving)
        c = np.clip(np.where(moving, wanted, self.c_min_n_s_m), self.c_min_n_s_m, self.c_max_n_s_m)
        return float(c) if c.ndim == 0 else c


def make_damper_semi_active(spec: mujoco.MjSpec, prefix: str, damper: SemiActiveDamper, integrator: str) -> None:
    """Makes the actuator ``prefix + "active_force"`` a semi-active damper, inside the model.

    Its control is the commanded coefficient (clamped to [c_min, c_max]); its activation c follows it
    through MuJoCo's first-order filter with time constant ``response_time_s``, and its force is
    gain x activation with the affine gain -s' (the tendon's velocity): F = -c s' at every RK4 stage,
    so F s' = -c s'^2 <= 0 always, whatever the command. The episode starts at c = c_min.

    Under RK4 the filter is the plain one, which RK4 integrates to its order; MuJoCo's "filterexact"
    applies its exact decay to RK4's averaged rate and misses the exact lag by about 5 % of each
    step's change at h/tau = 0.1 (measured), so it serves the other integrators only.
    """
    actuator = spec.actuator(prefix + ACTIVE_FORCE)
    actuator.dyntype = mujoco.mjtDyn.mjDYN_FILTER if integrator == "RK4" else mujoco.mjtDyn.mjDYN_FILTEREXACT
    actuator.dynprm = [damper.response_time_s] + [0.0] * (len(actuator.dynprm) - 1)
    actuator.gaintype = mujoco.mjtGain.mjGAIN_AFFINE
    actuator.gainprm = [0.0, 0.0, -1.0] + [0.0] * (len(actuator.gainprm) - 3)
    actuator.biastype = mujoco.mjtBias.mjBIAS_NONE
    actuator.biasprm = [0.0] * len(actuator.biasprm)
    actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    actuator.ctrlrange = [damper.c_min_n_s_m, damper.c_max_n_s_m]


STOP_TENDON = "bump_stop"  # bump stop stage i: tendon "bump_stop_<i>" (bump_stops)


@dataclass(frozen=True)
class BumpStops:
    """Rubber bump stops on the suspension travel s = Y1 - Y2 (deviation from rest), SI units.

    Attributes:
        compression_m: travel from rest to the compression (jounce) stop, s = -compression_m; > 0.
        rebound_m: travel from rest to the rebound stop, s = +rebound_m; > 0.
        stiffness_n_m: the rate each stage adds, N/m; stage i engages ``i * stage_spacing_m``
            beyond the stop, so the stop is a progressive (piecewise linear, stiffening) spring.
        stage_spacing_m: travel between stages, m.
    """

    compression_m: float
    rebound_m: float
    stiffness_n_m: tuple[float, ...]
    stage_spacing_m: float

    def stages(self) -> list[tuple[float, float, float]]:
        """[(low, high, stiffness)]: stage i pushes back outside the travel band [low, high]."""
        return [(-(self.compression_m + i * self.stage_spacing_m), self.rebound_m + i * self.stage_spacing_m, k)
                for i, k in enumerate(self.stiffness_n_m)]

    def force_n(self, travel_m):
        """The stops' force on the body (+: up), for an array or a float of s = Y1 - Y2."""
        s = np.asarray(travel_m, dtype=float)
        force = np.zeros_like(s)
        for low, high, k in self.stages():
            force = force - k * (np.minimum(s - low, 0.0) + np.maximum(s - high, 0.0))
        return force[()]


SPRING_TABLE_TENDON = "spring_table"  # hardening spring stage i: tendon "spring_table_<i>"
REBOUND_DAMPER = "rebound_damper"  # the asymmetric damper's extra rebound damping: an actuator on the suspension
QUADRATIC_DAMPER = "quadratic_damper"  # its table's stage i: actuators "quadratic_damper_<rebound|compression>_<i>"


@dataclass(frozen=True)
class SuspensionNonlinearity:
    """A hardening spring and an asymmetric or quadratic damper on the suspension travel s = Y1 - Y2.

    Attributes:
        epsilon_1_m2: eps of the hardening spring k1 (s + eps s^3), 1/m^2; None: linear spring.
        table_start_m, table_step_m, table_stages: the spring's table: its extra force
            k1 eps s^3 is tabled at |s| = start + i step (i = 0 .. stages) and interpolated
            linearly (0 below start, the last slope beyond the table).
        rebound_ratio: rebound damping / compression damping (c1); None or 1: symmetric.
        quadratic_n_s2_m2: c_q of the quadratic damper's extra force c_q s'|s'| (on top of c1 s'),
            N s^2/m^2; None: none. Tabled in s' as the spring is in s: exact at |s'| = i step
            (i = 0 .. stages), linear between, the last slope beyond.
    """

    epsilon_1_m2: float | None
    table_start_m: float
    table_step_m: float
    table_stages: int
    rebound_ratio: float | None
    quadratic_n_s2_m2: float | None = None
    quadratic_step_m_s: float = 0.1
    quadratic_stages: int = 20

    def spring_table(self, k1: float) -> BumpStops | None:
        """The hardening spring's table as dead-band stages (the stops' form), for a spring of rate k1."""
        if self.epsilon_1_m2 is None:
            return None
        bounds = self.table_start_m + self.table_step_m * np.arange(self.table_stages + 1)
        extra = k1 * self.epsilon_1_m2 * bounds**3
        extra[0] = 0.0
        slopes = np.diff(extra) / np.diff(bounds)
        rates = np.diff(np.concatenate([[0.0], slopes]))
        return BumpStops(self.table_start_m, self.table_start_m, tuple(float(r) for r in rates), self.table_step_m)

    def extra_rebound_damping(self, c1: float) -> float:
        return 0.0 if self.rebound_ratio is None else (self.rebound_ratio - 1.0) * c1

    def damper_table(self) -> BumpStops | None:
        """The quadratic damper's extra force as a law in the deflection rate v = s' (the stops' form:
        ``force_n(v)`` is its force on the body, -c_q v|v| at the table's points); None without it."""
        if self.quadratic_n_s2_m2 is None:
            return None
        knots = self.quadratic_step_m_s * np.arange(self.quadratic_stages + 1)
        slopes = self.quadratic_n_s2_m2 * np.diff(knots**2) / np.diff(knots)
        rates = np.diff(np.concatenate([[0.0], slopes]))
        return BumpStops(0.0, 0.0, tuple(float(r) for r in rates), self.quadratic_step_m_s)


def add_suspension_nonlinearity(spec: mujoco.MjSpec, prefix: str, coefficients: dict[str, float], k1: float,
                                c1: float, nonlinearity: SuspensionNonlinearity) -> None:
    """Adds the hardening spring's table (dead-band tendons over the suspension's joints) and the
    asymmetric damper: an actuator on the suspension tendon, affine bias -(ratio - 1) c1 s', its
    force range (-inf, 0] so that it acts in rebound (s' > 0) only (control unused)."""
    table = nonlinearity.spring_table(k1)
    if table is not None:
        add_bump_stops(spec, prefix, coefficients, table, SPRING_TABLE_TENDON)
    extra = nonlinearity.extra_rebound_damping(c1)
    if extra > 0.0:
        actuator = spec.add_actuator(name=prefix + REBOUND_DAMPER, target=prefix + SUSPENSION_TENDON,
                                     trntype=mujoco.mjtTrn.mjTRN_TENDON)
        actuator.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        actuator.gainprm = [0.0] * len(actuator.gainprm)
        actuator.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        actuator.biasprm = [0.0, 0.0, -extra] + [0.0] * (len(actuator.biasprm) - 3)
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.forcerange = [-1.0e300, 0.0]
    damper = nonlinearity.damper_table()
    if damper is not None:
        add_velocity_table(spec, prefix, damper)


def add_velocity_table(spec: mujoco.MjSpec, prefix: str, law: BumpStops) -> None:
    """Adds a piecewise linear force in the suspension's deflection rate v = s' (``law``: stage i, band
    [low, high], rate k): per stage two actuators on the suspension tendon (control unused), one with
    affine bias -k (v - high) and force range (-inf, 0] (it gives -k max(0, v - high)), one with bias
    -k (v - low) and range [0, inf) (k max(0, low - v)); MuJoCo evaluates them at every RK4 stage."""
    for i, (low, high, rate) in enumerate(law.stages()):
        for side, bound, forcerange in (("rebound", high, [-1.0e300, 0.0]), ("compression", low, [0.0, 1.0e300])):
            actuator = spec.add_actuator(name=f"{prefix}{QUADRATIC_DAMPER}_{side}_{i}",
                                         target=prefix + SUSPENSION_TENDON, trntype=mujoco.mjtTrn.mjTRN_TENDON)
            actuator.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            actuator.gainprm = [0.0] * len(actuator.gainprm)
            actuator.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            actuator.biasprm = [rate * bound, 0.0, -rate] + [0.0] * (len(actuator.biasprm) - 3)
            actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
            actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            actuator.forcerange = forcerange


def add_bump_stops(spec: mujoco.MjSpec, prefix: str, coefficients: dict[str, float], stops: BumpStops,
                   name: str = STOP_TENDON) -> None:
    """Adds the stops inside the model: per stage, a fixed tendon over the suspension's joints
    (``coefficients``: joint name -> coef, so its length is s) with a spring whose dead band is
    the stage's free travel: springlength [low, high], no force inside, k (bound - s) outside."""
    for i, (low, high, stiffness) in enumerate(stops.stages()):
        tendon = spec.add_tendon(name=f"{prefix}{name}_{i}")
        for joint, coef in coefficients.items():
            tendon.wrap_joint(joint, coef)
        tendon.stiffness = [stiffness, 0.0, 0.0]
        tendon.damping = [0.0, 0.0, 0.0]
        tendon.springlength = [low, high]


def make_tyre_one_sided(spec: mujoco.MjSpec, prefix: str, k2: float, c2: float, preload_m: float) -> None:
    """Makes the tyre tendon ``prefix + "tyre"`` push but never pull, inside the model.

    The tendon keeps its linear spring-damper T = k2 (d0 - L) - c2 L' (L = Y2 - W,
    d0 the static compression, the preload), and an actuator on the tendon adds
    what takes the pull away: its affine bias is -T and its force range [0, inf)
    clips it, so it gives max(0, -T) and the tyre's total is max(0, T). MuJoCo
    evaluates it at every RK4 stage: the wheel leaves the road inside the step
    at which T would turn negative, flies with no tyre force, and lands when T
    would push again. While the tyre pushes the actuator gives exactly 0, so a
    run that never lifts a wheel is the linear model's bit for bit. Its control
    is unused (gain 0). Measured against a tendon spring with a dead band and a
    one-sided contact: docs/nonlinear.md.
    """
    tendon = spec.tendon(prefix + TYRE_TENDON)
    actuator = spec.add_actuator(name=prefix + TYRE_FORCE, target=tendon.name,
                                 trntype=mujoco.mjtTrn.mjTRN_TENDON)
    actuator.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    actuator.gainprm = [0.0] * len(actuator.gainprm)
    actuator.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    actuator.biasprm = [-k2 * preload_m, k2, c2] + [0.0] * (len(actuator.biasprm) - 3)
    actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    actuator.forcerange = [0.0, 1.0e300]


def compile_model(plant: PlantParameters, timestep_s: float, integrator: str = "RK4",
                  gravity_m_s2: float = STANDARD_GRAVITY_M_S2, **add_ons) -> mujoco.MjModel:
    """Compiles the scene with ``plant`` and the simulation options applied (``build_spec``)."""
    return build_spec(plant, timestep_s, integrator, gravity_m_s2, **add_ons).compile()
