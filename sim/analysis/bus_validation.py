"""The half- and full-bus MuJoCo models against their independent linear equations (``python -m sim.validate``).

Poles: the MuJoCo model linearised about rest by central differences of
mj_forward (the road plates held at W = 0, W' = 0, as the reference's road is,
so that their 1e8 kg play no part), next to the eigenvalues of the reference's
state matrix A. Errors: each recorded run integrated by the reference with its
own forces and roads (see ``error_table``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from models import bus
from models.vehicle import from_bus
from sim.analysis import reference as br

# The runs of the table: the roads each bus vehicle is validated on, open loop and with decoupled PD.
ROADS = ("step", "bump", "pothole")
CONTROLLERS = ("passive", "pd")
# The road a run recorded must be the reference's own definition of it, to rounding.
_ROAD_AGREEMENT_M = 1e-12


def linearised_state_matrix(model: mujoco.MjModel, vehicle: str, perturbation: float = 1e-6
                            ) -> tuple[np.ndarray, list[str]]:
    """d(x')/dx of the MuJoCo model at rest, x = (q, q') without the road plates; and q's joint names.

    The forces are linear in the joint coordinates (fixed tendons) and the body's
    rotation enters the mass matrix at second order, so central differences are
    exact up to rounding and O(perturbation^2).
    """
    data = mujoco.MjData(model)
    names = list(bus.body_dofs(vehicle)) + [f"{c}_{bus.qb.WHEEL_JOINT}" for c in bus.CORNERS[vehicle]]
    dofs = [int(model.jnt_dofadr[model.joint(name).id]) for name in names]
    for name, dof in zip(names, dofs):
        if model.jnt_qposadr[model.joint(name).id] != dof:
            raise ValueError(f"joint {name} must have equal qpos and qvel addresses")
    n = len(dofs)

    def rate(state: np.ndarray) -> np.ndarray:
        mujoco.mj_resetDataKeyframe(model, data, model.key("rest").id)
        data.qpos[dofs] = state[:n]
        data.qvel[dofs] = state[n:]
        mujoco.mj_forward(model, data)
        return np.concatenate([data.qvel[dofs], data.qacc[dofs]])

    jacobian = np.zeros((2 * n, 2 * n))
    for j in range(2 * n):
        step = np.zeros(2 * n)
        step[j] = perturbation
        jacobian[:, j] = (rate(step) - rate(-step)) / (2 * perturbation)
    return jacobian, names


def linearised_poles(params: bus.BusParameters, timestep_s: float = 0.001) -> np.ndarray:
    """Eigenvalues of the linearised MuJoCo bus, sorted as ``sim.analysis.reference.poles``, rad/s."""
    model = bus.compile_model(params, timestep_s)
    values = np.linalg.eigvals(linearised_state_matrix(model, params.vehicle)[0])
    return values[np.lexsort((values.imag, values.real))]


# -- the error table -----------------------------------------------------------------------
@dataclass(frozen=True)
class ErrorCase:
    vehicle: str
    road: str
    controller: str  # passive (open loop) or pd (decoupled: one PD per corner)
    timestep_s: float
    relative_error: float
    peak_deflection_m: float


def reference_road(config, params: bus.BusParameters, road: str) -> tuple[br.StationRoad, float]:
    """The road of bus task ``road`` in the reference's own terms, and its reference height, m.

    step: the (1 - cos) step on both tracks; bump: the hump across the whole width;
    pothole: a (1 - cos) dip under the left track only. The rear wheels meet each
    wheelbase / speed later. Written here from the config's figures, independently of
    ``sim.roads``; ``error_table`` checks that each run recorded this very road.
    """
    corners = bus.CORNERS[params.vehicle]
    roads = config.roads
    if road == "step":
        r = roads.step
        profile = br.cosine_step(r.height_m, r.rise_time_s, r.start_s)
        return br.station_roads(corners, profile, rear_delay_s=params.wheelbase_m / r.speed_m_s), abs(r.height_m)
    if road == "bump":
        r = roads.bump
        profile = br.cosine_bump(r.height_m, r.length_m, r.speed_m_s, r.start_m)
        return br.station_roads(corners, profile, rear_delay_s=params.wheelbase_m / r.speed_m_s), abs(r.height_m)
    if road == "pothole":
        r = roads.pothole
        profile = br.cosine_bump(-r.depth_m, r.length_m, r.speed_m_s, r.start_m)
        return (br.station_roads(corners, profile, br.level, rear_delay_s=params.wheelbase_m / r.speed_m_s),
                abs(r.depth_m))
    raise ValueError(f"road {road!r}: the table validates {ROADS}")


def recorded_run(config, vehicle: str, road: str, controller: str):
    """A run of the bus suite through the dm_control Environment (``sim.suite.episode.run_episode``,
    one ``controller`` per corner), its trace recorded: (trace, corners)."""
    from sim.suite.episode import run_episode as run_bus_episode

    result = run_bus_episode(config, controller, road, vehicle=vehicle)
    if not result.ok:
        raise RuntimeError(f"{vehicle} {controller} on {road} failed: {result.message}")
    return result.trace, bus.CORNERS[vehicle]


def run_error(config, params: bus.BusParameters, road: str, controller: str) -> tuple[float, float]:
    """Largest |error of Y1_c - Y2_c| over the corners / max(peak, road height), and the peak, m.

    The reference integrates the run's own forces F_c (held over each control period)
    on the reference's own road, after checking that the run recorded that road.
    """
    trace, corners = recorded_run(config, params.vehicle, road, controller)
    profile, height = reference_road(config, params, road)
    period = config.simulation.control_period_s
    for k in range(len(trace)):
        heights, rates = profile(float(trace["t"][k]))
        recorded = np.array([trace[f"W_{c}"][k] for c in corners])
        recorded_rate = np.array([trace[f"W_dot_{c}"][k] for c in corners])
        if np.max(np.abs(recorded - heights)) > _ROAD_AGREEMENT_M * max(1.0, height) or \
                np.max(np.abs(recorded_rate - rates)) > _ROAD_AGREEMENT_M * max(1.0, height) / period:
            raise RuntimeError(f"{params.vehicle} {road}: the run's road at t={trace['t'][k]:.4f} s is "
                               f"{recorded.tolist()}, the reference's {heights.tolist()}")
    forces = np.column_stack([trace[f"F_{c}"] for c in corners])
    expected = br.simulate(from_bus(params), profile, period, len(forces), forces_n=forces)
    simulated = np.column_stack([trace[f"Y1_{c}"] - trace[f"Y2_{c}"] for c in corners])
    reference = np.column_stack([expected[f"Y1_{c}"] - expected[f"Y2_{c}"] for c in corners])
    peak = float(np.max(np.abs(reference)))
    return float(np.max(np.abs(simulated - reference)) / max(peak, height)), peak


def error_table(config, vehicle: str, refinement: int = 10, refined=None, on_case=None) -> list[ErrorCase]:
    """Every road of ``ROADS`` open loop and with decoupled PD, at the config's time step and, for
    the (road, controller) pairs in ``refined`` (None: all), one ``refinement`` times smaller (the
    control period stays the same); ``on_case(case)`` after each run."""
    from sim.suite.vehicles import bus_parameters, with_vehicle

    config = with_vehicle(config, vehicle)
    params = bus_parameters(config, vehicle)
    fine = config.replace(simulation=replace(config.simulation,
                                             timestep_s=config.simulation.timestep_s / refinement))
    cases = []
    for road in ROADS:
        for controller in CONTROLLERS:
            for current in ((config, fine) if refined is None or (road, controller) in refined else (config,)):
                error, peak = run_error(current, params, road, controller)
                cases.append(ErrorCase(vehicle, road, controller, current.simulation.timestep_s, error, peak))
                if on_case is not None:
                    on_case(cases[-1])
    return cases


def convergence_order(coarse: float, fine: float, refinement: int = 10) -> float:
    """log(coarse / fine) / log(refinement): 3 for third-order convergence of the error."""
    return math.log(coarse / fine) / math.log(refinement)


def equal_inertia_cases(config, refinement: int = 10, controllers=CONTROLLERS, on_case=None) -> list[ErrorCase]:
    """The full bus's pothole rows again with the yaw inertia set equal to the pitch inertia.

    With hinges through the centre of mass the body's kinetic energy is
    (Ixx phi'^2 + (Iyy cos^2 phi + Izz sin^2 phi) theta'^2) / 2: the only terms the linear
    7-DOF equations leave out are (Izz - Iyy) times second-order terms in the angles
    (``docs/bus.md``, "Model"). With Izz = Iyy they vanish and the MuJoCo model is
    exactly linear, so these rows show the integration's own convergence, free of them.
    Each of ``controllers`` at both time steps; ``on_case(case)`` after each run.
    """
    from sim.suite.vehicles import bus_parameters, with_vehicle

    config = with_vehicle(config, "full_bus")
    config = config.replace(bus=replace(config.bus, yaw_inertia_kg_m2=config.bus.pitch_inertia_kg_m2))
    params = bus_parameters(config, "full_bus")
    fine = config.replace(simulation=replace(config.simulation,
                                             timestep_s=config.simulation.timestep_s / refinement))
    cases = []
    for controller in controllers:
        for current in (config, fine):
            error, peak = run_error(current, params, "pothole", controller)
            cases.append(ErrorCase("full_bus", "pothole, Izz = Iyy", controller, current.simulation.timestep_s,
                                   error, peak))
            if on_case is not None:
                on_case(cases[-1])
    return cases


def pole_table(params: bus.BusParameters, timestep_s: float = 0.001) -> list[tuple]:
    """(mode, reference pole, MuJoCo pole, frequency Hz, damping ratio, |difference| / |pole|) per mode."""
    simulated = linearised_poles(params, timestep_s)
    rows = []
    for mode in br.modes(from_bus(params)):
        nearest = simulated[int(np.argmin(np.abs(simulated - mode.pole)))]
        rows.append((mode.name, mode.pole, complex(nearest), mode.frequency_hz, mode.damping_ratio,
                     abs(nearest - mode.pole) / abs(mode.pole)))
    return rows


def trace_road_difference(config, vehicle: str, road: str = "step") -> float:
    """How far the reference moves when its road is the run's recorded W_c, W_c' (cubic Hermite
    between samples, ``sim.analysis.reference.recorded_road``) instead of the exact road: max difference of
    Y1_c - Y2_c / max(peak, road height), open loop. The way to validate a road known only by samples."""
    from sim.suite.vehicles import bus_parameters, with_vehicle

    config = with_vehicle(config, vehicle)
    params = bus_parameters(config, vehicle)
    trace, corners = recorded_run(config, vehicle, road, "passive")
    exact, height = reference_road(config, params, road)
    sampled = br.recorded_road(trace["t"], np.column_stack([trace[f"W_{c}"] for c in corners]),
                               np.column_stack([trace[f"W_dot_{c}"] for c in corners]))
    forces = np.zeros((len(trace), len(corners)))
    period = config.simulation.control_period_s
    deflection = lambda out: np.column_stack([out[f"Y1_{c}"] - out[f"Y2_{c}"] for c in corners])
    on_exact = deflection(br.simulate(from_bus(params), exact, period, len(forces), forces_n=forces))
    on_samples = deflection(br.simulate(from_bus(params), sampled, period, len(forces), forces_n=forces))
    return float(np.max(np.abs(on_exact - on_samples)) / max(float(np.max(np.abs(on_exact))), height))
