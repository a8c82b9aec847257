"""The MuJoCo model against an independent solution of Appendix A (``python -m sim.validate``).

Measures, for the road step and the bump, open loop (F = 0) and closed loop (PD
with the paper's gains), the largest error of Y1 - Y2 relative to
max(peak |Y1 - Y2|, road height), at the default time step and at a 10x
smaller one (the control period stays 1 ms, so the reference is the same);
and the open-loop poles of the MuJoCo model, linearised by central
differences, next to those of Appendix A's state matrix.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import mujoco
import numpy as np

from models import quarter_bus as qb
from models.vehicle import from_plant
from sim.analysis import reference as ref
from sim.config import Config
from sim.suite.episode import build_controller, run_episode
from sim.suite.tasks import TASKS



@dataclass(frozen=True)
class ErrorCase:
    road: str
    controller: str  # passive (open loop) or pd
    timestep_s: float
    relative_error: float
    peak_deflection_m: float


def _road_of(config: Config, road: str):
    env = TASKS[road](config)
    return env.task.road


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


# The rows of the table: each road open loop and with the paper's PD.
CASES = (("step", "passive"), ("step", "pd"), ("bump", "passive"), ("bump", "pd"))


def error_table(config: Config, refinement: int = 10, refined=None, on_case=None) -> list[ErrorCase]:
    """Each of ``CASES`` at the config's time step and, for those in ``refined`` (road, controller
    pairs; None: all), at one ``refinement`` times smaller; ``on_case(case)`` after each run."""
    cases = []
    fine = config.replace(simulation=_with_timestep(config, config.simulation.timestep_s / refinement))
    for road, controller in CASES:
        # The model's run first: a plant it cannot hold diverges there at once, where the
        # reference's explicit integrator would crawl through the stiffness first.
        first = _run_deflection(config, road, controller)
        expected = reference(config, road, controller)
        for current in ((config, fine) if refined is None or (road, controller) in refined else (config,)):
            error, peak = relative_error(current, road, controller, expected, first if current is config else None)
            cases.append(ErrorCase(road, controller, current.simulation.timestep_s, error, peak))
            if on_case is not None:
                on_case(cases[-1])
    return cases


def _with_timestep(config: Config, timestep_s: float):
    return replace(config.simulation, timestep_s=timestep_s)


def linearised_poles(config: Config, perturbation: float = 1e-6) -> np.ndarray:
    """Poles of the MuJoCo model about rest: eigenvalues of d(x')/dx by central differences.

    x = (Y1, Y1', Y2, Y2') with the road held at rest; the model is linear, so
    central differences are exact up to rounding.
    """
    model = qb.compile_model(config.plant, config.simulation.timestep_s, config.simulation.integrator)
    data = mujoco.MjData(model)
    body = model.jnt_dofadr[model.joint(qb.BODY_JOINT).id]
    wheel = model.jnt_dofadr[model.joint(qb.WHEEL_JOINT).id]
    # State index -> (array, dof); the slide joints have qpos and qvel at the same index.
    coordinates = [("qpos", body), ("qvel", body), ("qpos", wheel), ("qvel", wheel)]

    def rate(state: np.ndarray) -> np.ndarray:
        mujoco.mj_resetDataKeyframe(model, data, model.key("rest").id)
        for value, (array, index) in zip(state, coordinates):
            getattr(data, array)[index] = value
        mujoco.mj_forward(model, data)
        return np.array([data.qvel[body], data.qacc[body], data.qvel[wheel], data.qacc[wheel]])

    jacobian = np.zeros((4, 4))
    for j in range(4):
        step = np.zeros(4)
        step[j] = perturbation
        jacobian[:, j] = (rate(step) - rate(-step)) / (2 * perturbation)
    poles = np.linalg.eigvals(jacobian)
    return poles[np.lexsort((poles.imag, poles.real))]


def format_poles(poles: np.ndarray) -> str:
    return ", ".join(f"{p.real:.4f}{p.imag:+.4f}j" for p in poles)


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
