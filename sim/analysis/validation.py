"""The MuJoCo models against their independent reference, ``sim.analysis.reference`` (``python -m sim.validate``).

For every vehicle: each run's largest error of Y1 - Y2 (over the stations) relative to
max(peak |Y1 - Y2|, road height), at the config's time step and a 10x smaller one (the control
period stays 1 ms, so the reference is the same); and the open-loop poles of the MuJoCo model,
linearised about rest by central differences of mj_forward (``linearised_state_matrix``; the
road plates held at W = 0, W' = 0, as the reference's road is, so that their 1e8 kg play no
part), beside the eigenvalues of the reference's state matrix.

The reference gets a run's forces one of two ways. The quarter bus's table (``CASES``: step and
bump, open loop and the paper's PD) closes the controller's loop in the reference itself, on the
reference's own states and the run's road (``reference``). The bus's table (``ROADS`` x
``CONTROLLERS``, decoupled PD: one per station) replays each run's recorded forces on the road
written here from the config (``reference_road``), after checking the run recorded that road
(``run_error``). Either works on any vehicle; each table keeps the one its figures were made with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from models import bus
from models import quarter_bus as qb
from models.vehicle import Vehicle, from_bus, from_plant
from sim.analysis import reference as ref
from sim.config import Config
from sim.suite.episode import build_controller, run_episode
from sim.suite.tasks import TASKS

# The quarter bus's runs: each road open loop and with the paper's PD.
CASES = (("step", "passive"), ("step", "pd"), ("bump", "passive"), ("bump", "pd"))
# The bus's runs: the roads each bus vehicle is validated on, open loop and with decoupled PD.
ROADS = ("step", "bump", "pothole")
CONTROLLERS = ("passive", "pd")
# The road a run recorded must be the reference's own definition of it, to rounding.
_ROAD_AGREEMENT_M = 1e-12


@dataclass(frozen=True)
class ErrorCase:
    vehicle: str
    road: str
    controller: str  # passive (open loop) or pd (on the bus: one PD per corner)
    timestep_s: float
    relative_error: float
    peak_deflection_m: float


# -- the open-loop poles ---------------------------------------------------------------------
def joint_names(vehicle: Vehicle) -> list[str]:
    """The joints of q in the reference's order: the body's dofs, then each station's wheel."""
    body = {"heave": bus.HEAVE_JOINT, "pitch": bus.PITCH_JOINT, "roll": bus.ROLL_JOINT}
    return [body[d] for d in vehicle.body_dofs] + [f"{s}_{qb.WHEEL_JOINT}" if s else qb.WHEEL_JOINT
                                                  for s in vehicle.station_names]


def linearised_state_matrix(model: mujoco.MjModel, names: list[str], perturbation: float = 1e-6) -> np.ndarray:
    """d(x')/dx of the MuJoCo model at rest, x = (q, q') of the joints ``names`` (``joint_names``).

    The forces are linear in the joint coordinates (fixed tendons) and the body's rotation
    enters the mass matrix at second order, so central differences are exact up to rounding
    and O(perturbation^2).
    """
    data = mujoco.MjData(model)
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
    return jacobian


def linearised_poles(model: mujoco.MjModel, vehicle: Vehicle) -> np.ndarray:
    """Eigenvalues of the linearised MuJoCo model, sorted as ``sim.analysis.reference.poles``, rad/s."""
    values = np.linalg.eigvals(linearised_state_matrix(model, joint_names(vehicle)))
    return values[np.lexsort((values.imag, values.real))]


def pole_table(model: mujoco.MjModel, vehicle: Vehicle) -> list[tuple]:
    """(mode, reference pole, MuJoCo pole, frequency Hz, damping ratio, |difference| / |pole|) per mode."""
    simulated = linearised_poles(model, vehicle)
    rows = []
    for mode in ref.modes(vehicle):
        nearest = simulated[int(np.argmin(np.abs(simulated - mode.pole)))]
        rows.append((mode.name, mode.pole, complex(nearest), mode.frequency_hz, mode.damping_ratio,
                     abs(nearest - mode.pole) / abs(mode.pole)))
    return rows


def quarter_poles(config: Config) -> np.ndarray:
    """``linearised_poles`` of the config's quarter bus."""
    simulation = config.simulation
    return linearised_poles(qb.compile_model(config.plant, simulation.timestep_s, simulation.integrator),
                            from_plant(config.plant))


def format_poles(poles: np.ndarray) -> str:
    return ", ".join(f"{p.real:.4f}{p.imag:+.4f}j" for p in poles)


def convergence_order(coarse: float, fine: float, refinement: int = 10) -> float:
    """log(coarse / fine) / log(refinement): 3 for third-order convergence of the error."""
    return math.log(coarse / fine) / math.log(refinement)


def error_table(config: Config, vehicle: str = "quarter_bus", refinement: int = 10, refined=None,
                on_case=None) -> list[ErrorCase]:
    """Every run of ``vehicle``'s table (module text) at the config's time step and, for the (road,
    controller) pairs in ``refined`` (None: all), at one ``refinement`` times smaller (the control
    period stays the same); ``on_case(case)`` after each run."""
    if vehicle == "quarter_bus":
        return _quarter_table(config, refinement, refined, on_case)
    return _bus_table(config, vehicle, refinement, refined, on_case)


# -- the quarter bus's table: the controller's loop closed in the reference ---------------------
def _road_of(config: Config, road: str):
    return TASKS[road](config).task.road


def reference(config: Config, road: str, controller: str) -> dict[str, np.ndarray]:
    """Appendix A integrated by scipy for ``controller`` (passive: open loop) on ``road``."""
    steps = round(config.simulation.duration_s / config.simulation.control_period_s)
    laws = None if controller == "passive" else [build_controller(config, controller)]
    return ref.simulate(from_plant(config.plant), ref.profile_road(_road_of(config, road)),
                        config.simulation.control_period_s, steps, laws, force_limit_n=config.actuator.force_limit_n)


def _run_deflection(config: Config, road: str, controller: str) -> np.ndarray:
    """Y1 - Y2 of the MuJoCo run; RuntimeError if it failed (diverged)."""
    result = run_episode(config, controller, road)
    if not result.ok:
        raise RuntimeError(f"{controller} on {road} failed: {result.message}")
    return result.trace.deflection


def relative_error(config: Config, road: str, controller: str, expected: dict,
                   simulated: np.ndarray | None = None) -> tuple[float, float]:
    """Largest |error of Y1 - Y2| / max(peak |Y1 - Y2|, road height) of the MuJoCo run
    (``simulated``: its Y1 - Y2, if already run)."""
    simulated = _run_deflection(config, road, controller) if simulated is None else simulated
    reference_deflection = expected["Y1"] - expected["Y2"]
    peak = float(np.max(np.abs(reference_deflection)))
    scale = max(peak, _road_of(config, road).height_m)
    return float(np.max(np.abs(simulated - reference_deflection)) / scale), peak


def _quarter_table(config: Config, refinement: int, refined, on_case) -> list[ErrorCase]:
    cases = []
    fine = config.replace(simulation=_with_timestep(config, config.simulation.timestep_s / refinement))
    for road, controller in CASES:
        # The model's run first: a plant it cannot hold diverges there at once, where the
        # reference's explicit integrator would crawl through the stiffness first.
        first = _run_deflection(config, road, controller)
        expected = reference(config, road, controller)
        for current in ((config, fine) if refined is None or (road, controller) in refined else (config,)):
            error, peak = relative_error(current, road, controller, expected, first if current is config else None)
            cases.append(ErrorCase("quarter_bus", road, controller, current.simulation.timestep_s, error, peak))
            if on_case is not None:
                on_case(cases[-1])
    return cases


def _with_timestep(config: Config, timestep_s: float):
    return replace(config.simulation, timestep_s=timestep_s)


def road_drive_errors(config: Config, road: str = "step", expected: dict | None = None) -> dict[str, float]:
    """Error of Y1 - Y2 (open loop) for three ways of moving the road plate, same reference.

    ``hold``: position and velocity set to W(t), W'(t) at each step start, no drive;
    ``secant``: velocity set to (W(t + h) - W(t)) / h instead; ``drive``: the
    simulator's method (``Physics.drive_road``). Returns method -> relative error.
    ``expected``: the reference of ``reference(config, road, "passive")``, if already computed.
    """
    expected = expected if expected is not None else reference(config, road, "passive")
    profile = _road_of(config, road)
    reference_deflection = expected["Y1"] - expected["Y2"]
    scale = max(float(np.max(np.abs(reference_deflection))), profile.height_m)
    simulation = config.simulation
    sub_steps = round(simulation.control_period_s / simulation.timestep_s)
    errors = {}
    for method in ("hold", "secant"):
        model = qb.compile_model(config.plant, simulation.timestep_s, simulation.integrator)
        data = mujoco.MjData(model)
        road_dof = model.jnt_dofadr[model.joint(qb.ROAD_JOINT).id]
        body = model.jnt_dofadr[model.joint(qb.BODY_JOINT).id]
        wheel = model.jnt_dofadr[model.joint(qb.WHEEL_JOINT).id]
        h = model.opt.timestep
        deflection = np.zeros(len(reference_deflection))
        for k in range(len(deflection)):
            deflection[k] = data.qpos[body] - data.qpos[wheel]
            for _ in range(sub_steps):
                height, rate = profile.at(data.time)
                data.qpos[road_dof] = height
                data.qvel[road_dof] = rate if method == "hold" else (profile.at(data.time + h)[0] - height) / h
                mujoco.mj_step(model, data)
        errors[method] = float(np.max(np.abs(deflection - reference_deflection)) / scale)
    errors["drive"] = relative_error(config, road, "passive", expected)[0]
    return errors


# -- the bus's table: each run's recorded forces replayed --------------------------------------
def reference_road(config, params: bus.BusParameters, road: str) -> tuple[ref.StationRoad, float]:
    """The road of bus task ``road`` in the reference's own terms, and its reference height, m.

    step: the (1 - cos) step on both tracks; bump: the hump across the whole width; bumps: the
    humps of the sequence, each across the whole width (not in ``ROADS``' table; tests hold it, and the
    sine and the chirp, laid on both tracks at their speeds, the same way);
    pothole: a (1 - cos) dip under the left track only. The rear wheels meet each
    wheelbase / speed later. Written here from the config's figures, independently of
    ``sim.roads``; ``error_table`` checks that each run recorded this very road.
    """
    corners = bus.CORNERS[params.vehicle]
    roads = config.roads
    if road == "step":
        r = roads.step
        profile = ref.cosine_step(r.height_m, r.rise_time_s, r.start_s)
        return ref.station_roads(corners, profile, rear_delay_s=params.wheelbase_m / r.speed_m_s), abs(r.height_m)
    if road == "bump":
        r = roads.bump
        profile = ref.cosine_bump(r.height_m, r.length_m, r.speed_m_s, r.start_m)
        return ref.station_roads(corners, profile, rear_delay_s=params.wheelbase_m / r.speed_m_s), abs(r.height_m)
    if road == "bumps":
        r = roads.bumps
        humps = [ref.cosine_bump(r.height_m, r.length_m, r.speed_m_s, r.start_m + i * r.spacing_m) for i in range(r.count)]

        def profile(t: float) -> tuple[float, float]:  # the humps' sum: they never overlap (spacing >= length)
            values = [hump(t) for hump in humps]
            return sum(v[0] for v in values), sum(v[1] for v in values)

        return ref.station_roads(corners, profile, rear_delay_s=params.wheelbase_m / r.speed_m_s), abs(r.height_m)
    if road in ("sine", "chirp"):
        r = getattr(roads, road)
        profile = (ref.sine(r.amplitude_m, r.frequency_hz) if road == "sine"
                   else ref.chirp(r.amplitude_m, r.start_hz, r.end_hz, r.sweep_s))
        return ref.station_roads(corners, profile, rear_delay_s=params.wheelbase_m / r.speed_m_s), abs(r.amplitude_m)
    if road == "pothole":
        r = roads.pothole
        profile = ref.cosine_bump(-r.depth_m, r.length_m, r.speed_m_s, r.start_m)
        return (ref.station_roads(corners, profile, ref.level, rear_delay_s=params.wheelbase_m / r.speed_m_s),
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
    expected = ref.simulate(from_bus(params), profile, period, len(forces), forces_n=forces)
    simulated = np.column_stack([trace[f"Y1_{c}"] - trace[f"Y2_{c}"] for c in corners])
    reference = np.column_stack([expected[f"Y1_{c}"] - expected[f"Y2_{c}"] for c in corners])
    peak = float(np.max(np.abs(reference)))
    return float(np.max(np.abs(simulated - reference)) / max(peak, height)), peak


def _bus_table(config, vehicle: str, refinement: int, refined, on_case) -> list[ErrorCase]:
    from sim.suite.vehicles import with_vehicle

    runs = [(road, c, refined is None or (road, c) in refined) for road in ROADS for c in CONTROLLERS]
    return _bus_cases(with_vehicle(config, vehicle), vehicle, runs, refinement, on_case)


def _bus_cases(config, vehicle: str, runs, refinement: int, on_case, shown: str | None = None) -> list[ErrorCase]:
    """The rows of ``runs``, (road, controller, refine): at the config's time step and, where ``refine``, at one
    ``refinement`` times smaller; ``shown``: the road's name in the table (default the road's)."""
    from sim.suite.vehicles import bus_parameters

    params = bus_parameters(config, vehicle)
    fine = config.replace(simulation=replace(config.simulation,
                                             timestep_s=config.simulation.timestep_s / refinement))
    cases = []
    for road, controller, refine in runs:
        for current in ((config, fine) if refine else (config,)):
            error, peak = run_error(current, params, road, controller)
            cases.append(ErrorCase(vehicle, shown or road, controller, current.simulation.timestep_s, error, peak))
            if on_case is not None:
                on_case(cases[-1])
    return cases


def equal_inertia_cases(config, refinement: int = 10, controllers=CONTROLLERS, on_case=None) -> list[ErrorCase]:
    """The full bus's pothole rows again with the yaw inertia set equal to the pitch inertia.

    With hinges through the centre of mass the body's kinetic energy is
    (Ixx phi'^2 + (Iyy cos^2 phi + Izz sin^2 phi) theta'^2) / 2: the only terms the linear
    7-DOF equations leave out are (Izz - Iyy) times second-order terms in the angles
    (``docs/bus.md``, "Model"). With Izz = Iyy they vanish and the MuJoCo model is
    exactly linear, so these rows show the integration's own convergence, free of them.
    Each of ``controllers`` at both time steps; ``on_case(case)`` after each run.
    """
    from sim.suite.vehicles import with_vehicle

    config = with_vehicle(config, "full_bus")
    config = config.replace(bus=replace(config.bus, yaw_inertia_kg_m2=config.bus.pitch_inertia_kg_m2))
    return _bus_cases(config, "full_bus", [("pothole", c, True) for c in controllers], refinement, on_case,
                      "pothole, Izz = Iyy")


def trace_road_difference(config, vehicle: str, road: str = "step") -> float:
    """How far the reference moves when its road is the run's recorded W_c, W_c' (cubic Hermite
    between samples, ``sim.analysis.reference.recorded_road``) instead of the exact road: max difference of
    Y1_c - Y2_c / max(peak, road height), open loop. The way to validate a road known only by samples."""
    from sim.suite.vehicles import bus_parameters, with_vehicle

    config = with_vehicle(config, vehicle)
    params = bus_parameters(config, vehicle)
    trace, corners = recorded_run(config, vehicle, road, "passive")
    exact, height = reference_road(config, params, road)
    sampled = ref.recorded_road(trace["t"], np.column_stack([trace[f"W_{c}"] for c in corners]),
                               np.column_stack([trace[f"W_dot_{c}"] for c in corners]))
    forces = np.zeros((len(trace), len(corners)))
    period = config.simulation.control_period_s
    deflection = lambda out: np.column_stack([out[f"Y1_{c}"] - out[f"Y2_{c}"] for c in corners])
    on_exact = deflection(ref.simulate(from_bus(params), exact, period, len(forces), forces_n=forces))
    on_samples = deflection(ref.simulate(from_bus(params), sampled, period, len(forces), forces_n=forces))
    return float(np.max(np.abs(on_exact - on_samples)) / max(float(np.max(np.abs(on_exact))), height))
