"""A differentiable rollout (torch) of the paper's network on the linear quarter bus, and its comfort cost.

What ``python -m sim.train --ctrl nn --objective comfort`` descends (``sim.suite.comfort_training``,
docs/nn.md). Three parts, each exact for the 1 kHz sampled loop that ``sim.run`` runs in MuJoCo:

- **the plant**: Appendix A's matrices from the project's independent reference equations
  (``sim.analysis.reference.paired_state_matrices``: x = (Y1, Y1', Y2, Y2'), u = (F, W, W')),
  discretised exactly (matrix exponential) for the inputs as the MuJoCo loop applies them: the
  force held over the control period (zero-order hold), and over each physics step the road plate
  moving as ``sim.suite.layout.drive_road_plates`` drives it, W(t_j) + W'(t_j) tau + a_j tau^2 / 2
  with a_j the constant acceleration that reaches W(t_j + h). Linear, so the state is the road's
  response (``free_response``, numpy, no gradient) plus the held forces' (in torch);
- **the loop's sampling**: the controller sees the state at the period's start and the body
  acceleration under the previous period's force (MuJoCo's ``mj_forward`` before the new force);
  the trace's body acceleration, which the comfort figures weight, is the one with the new force;
- **the network**: Eqs. 3-5 (``controllers.recurrent_hybrid``) over a batch of roads, F = F_P +
  force_scale_n y clipped to the actuator's limit, F_P = -kp (Y1 - Y2) (kp 0: no P term).

The Wk weighting (ISO 2631-1, ``sim.analysis.comfort.wk_filter``) is written as a discrete
state-space filter (``wk_state_space``); being linear and fed by the rollout without feedback, it is
applied to the whole acceleration record at once through its impulse response (an FFT
convolution, exact for a filter from rest over the record).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import torch
from scipy import signal
from scipy.linalg import expm

# The controller's sensors, as linear rows of (x, F_prev): observation = x @ row[:4] + F_prev * row[4].
OBSERVABLE = ("suspension_deflection", "suspension_velocity", "body_velocity", "body_acceleration")


@dataclasses.dataclass(frozen=True)
class LoopMatrices:
    """The quarter bus's sampled loop: continuous (A, B) and, per control period, x+ = Phi x + gamma F + r."""

    a: np.ndarray  # (4, 4), x = (Y1, Y1', Y2, Y2')
    b: np.ndarray  # (4, 3), u = (F, W, W')
    m1: float
    timestep_s: float
    sub_steps: int  # physics steps per control period
    step_phi: np.ndarray  # one physics step's exp(A h)
    step_road: tuple[np.ndarray, np.ndarray, np.ndarray]  # (G0, G1, G2): the road polynomial's terms
    phi: np.ndarray  # one control period's
    gamma: np.ndarray  # (4,): the held force's, over the period


def loop_matrices(plant, timestep_s: float, control_period_s: float) -> LoopMatrices:
    """The exact discretisation (module text) of ``plant`` (``models.quarter_bus.PlantParameters``)."""
    from models.vehicle import from_plant
    from sim.analysis.reference import paired_state_matrices

    sub_steps = round(control_period_s / timestep_s)
    if sub_steps < 1 or abs(sub_steps * timestep_s - control_period_s) > 1e-9 * control_period_s:
        raise ValueError(f"control period {control_period_s!r} s is not a whole number of steps of {timestep_s!r} s")
    a, b = paired_state_matrices(from_plant(plant))
    h = timestep_s
    # x' = A x + B_F F + B_r v(tau), v = (W, W') a quadratic in tau: the chain (x, F, v, v', v'') is linear.
    n, m = 4, 2
    size = n + 1 + 3 * m
    block = np.zeros((size, size))
    block[:n, :n], block[:n, n] = a, b[:, 0]
    block[:n, n + 1:n + 1 + m] = b[:, 1:]
    block[n + 1:n + 1 + m, n + 1 + m:n + 1 + 2 * m] = np.eye(m)
    block[n + 1 + m:n + 1 + 2 * m, n + 1 + 2 * m:] = np.eye(m)
    e = expm(block * h)
    step_phi, step_gamma = e[:n, :n], e[:n, n]
    g0, g1, g2 = (e[:n, n + 1 + i * m:n + 1 + (i + 1) * m] for i in range(3))
    phi, gamma = np.eye(n), np.zeros(n)
    for _ in range(sub_steps):
        phi, gamma = step_phi @ phi, step_phi @ gamma + step_gamma
    return LoopMatrices(a, b, float(plant.m1), float(h), sub_steps, step_phi, (g0, g1, g2), phi, gamma)


@dataclasses.dataclass(frozen=True)
class RoadBatch:
    """B roads over T control periods, as the rollout needs them (numpy, float64)."""

    free: np.ndarray  # (T, B, 4): the road's response from rest at each period's start
    heights: np.ndarray  # (T, B): W at each period's start
    rates: np.ndarray  # (T, B): W'


def free_response(matrices: LoopMatrices, roads, steps: int) -> RoadBatch:
    """The plant's response to each road (objects with vectorised ``height(t)``, ``rate(t)``), no force."""
    h, n_sub = matrices.timestep_s, matrices.sub_steps
    times = np.arange(steps * n_sub + 1) * h
    g0, g1, g2 = matrices.step_road
    free = np.zeros((steps, len(roads), 4))
    heights, rates = np.zeros((steps, len(roads))), np.zeros((steps, len(roads)))
    for i, road in enumerate(roads):
        w, wd = np.asarray(road.height(times), dtype=float), np.asarray(road.rate(times), dtype=float)
        acc = 2.0 * (w[1:] - w[:-1] - wd[:-1] * h) / (h * h)  # the plate's constant acceleration over a step
        # v = (W, W'): v(0) = (W_j, W'_j), v'(0) = (W'_j, a_j), v''(0) = (a_j, 0)
        drive = (g0 @ np.stack([w[:-1], wd[:-1]]) + g1 @ np.stack([wd[:-1], acc])
                 + g2 @ np.stack([acc, np.zeros_like(acc)])).T
        x = np.zeros(4)
        for j in range(steps * n_sub):
            if j % n_sub == 0:
                free[j // n_sub, i] = x
            x = matrices.step_phi @ x + drive[j]
        heights[:, i], rates[:, i] = w[:-1:n_sub][:steps], wd[:-1:n_sub][:steps]
    return RoadBatch(free, heights, rates)


def observation_rows(matrices: LoopMatrices, inputs: dict[str, float]) -> np.ndarray:
    """(len(inputs), 5): each input's row over (x, F_prev), divided by its scale (the network's u)."""
    rows = []
    for name, scale in inputs.items():
        row = np.zeros(5)
        if name == "suspension_deflection":
            row[0], row[2] = 1.0, -1.0
        elif name == "suspension_velocity":
            row[1], row[3] = 1.0, -1.0
        elif name == "body_velocity":
            row[1] = 1.0
        elif name == "body_acceleration":  # Y1'' has no road term (the road acts on the wheel only)
            row[:4], row[4] = matrices.a[1], 1.0 / matrices.m1
        else:
            raise ValueError(f"input {name!r}: the comfort rollout models {', '.join(OBSERVABLE)}")
        rows.append(row / scale)
    return np.array(rows)


@dataclasses.dataclass(frozen=True)
class Scheme:
    """Fig. 3's loop around the network: the P term, the network's unit of force, the actuator's limit."""

    kp: float
    force_scale_n: float
    force_limit_n: float | None
    alpha: float
    beta: float


def rollout(weights: dict[str, torch.Tensor], scheme: Scheme, matrices: LoopMatrices, rows: np.ndarray,
            batch: RoadBatch) -> dict[str, torch.Tensor]:
    """Runs the loop over every road at once; returns (T, B) tensors: t-ordered Y1 - Y2, Y2 - W, F, Y1''
    (the trace's: with the period's own force), differentiable in ``weights`` (WI1, WI2, WH1, WH2)."""
    dtype = weights["WI1"].dtype
    free = torch.as_tensor(batch.free, dtype=dtype)
    steps, n_roads = free.shape[:2]
    rows_x = torch.as_tensor(rows[:, :4].T, dtype=dtype)  # (4, nI)
    rows_f = torch.as_tensor(rows[:, 4], dtype=dtype)  # (nI,)
    free_u = free @ rows_x  # (T, B, nI): the road's part of every input
    phi_t = torch.as_tensor(matrices.phi.T, dtype=dtype)
    gamma = torch.as_tensor(matrices.gamma, dtype=dtype)
    deflection_row = torch.as_tensor([1.0, 0.0, -1.0, 0.0], dtype=dtype)
    wi1_t, wi2_t, wh1_t, wh2_t = (weights[k].T for k in ("WI1", "WI2", "WH1", "WH2"))
    held = torch.zeros(n_roads, 4, dtype=dtype)
    force = torch.zeros(n_roads, dtype=dtype)
    x1 = torch.zeros(n_roads, wi1_t.shape[1], dtype=dtype)
    x2 = torch.zeros(n_roads, wi2_t.shape[1], dtype=dtype)
    y = torch.zeros(n_roads, 1, dtype=dtype)
    helds, forces = [], []
    limit = scheme.force_limit_n
    for k in range(steps):
        u = free_u[k] + held @ rows_x + force[:, None] * rows_f  # force: the previous period's
        feedback = scheme.alpha * y.sum(dim=1, keepdim=True)
        x1 = u @ wi1_t + scheme.beta * x1 + feedback
        x2 = torch.tanh(u @ wi2_t + scheme.beta * x2 + feedback)
        y = x1 @ wh1_t + x2 @ wh2_t
        force = scheme.force_scale_n * y[:, 0]
        if scheme.kp:
            force = force - scheme.kp * ((free[k] + held) @ deflection_row)
        if limit is not None:
            force = torch.clamp(force, -limit, limit)
        helds.append(held)
        forces.append(force)
        held = held @ phi_t + force[:, None] * gamma
    x = free + torch.stack(helds)
    forces = torch.stack(forces)
    a1 = torch.as_tensor(matrices.a[1], dtype=dtype)
    return {"deflection": x[..., 0] - x[..., 2],
            "tyre_deflection": x[..., 2] - torch.as_tensor(batch.heights, dtype=dtype),
            "force": forces,
            "body_acc": x @ a1 + forces / matrices.m1,
            "state": x}


# -- the Wk weighting ----------------------------------------------------------------------
def wk_state_space(sample_rate_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of the discrete Wk filter of ``sim.analysis.comfort.wk_filter``: its second-order
    sections in cascade, each in controllable canonical form (well conditioned, unlike one high-order
    polynomial)."""
    from sim.analysis.comfort import wk_filter

    a_total, b_total, c_total, d_total = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.ones((1, 1))
    for section in wk_filter(sample_rate_hz):
        a, b, c, d = signal.tf2ss(section[:3], section[3:])
        # series: the new section fed by the cascade so far, y_prev = C x + D u
        n0, n1 = a_total.shape[0], a.shape[0]
        a_new = np.zeros((n0 + n1, n0 + n1))
        a_new[:n0, :n0] = a_total
        a_new[n0:, :n0] = b @ c_total
        a_new[n0:, n0:] = a
        b_new = np.vstack([b_total, b @ d_total])
        c_new = np.hstack([d @ c_total, c])
        a_total, b_total, c_total, d_total = a_new, b_new, c_new, d @ d_total
    return a_total, b_total, c_total, d_total


def impulse_response(state_space, length: int) -> np.ndarray:
    """h[0..length): the filter's response to a unit sample, from rest."""
    a, b, c, d = state_space
    h = np.zeros(length)
    h[0] = d[0, 0]
    x = b[:, 0].copy()
    for n in range(1, length):
        h[n] = c[0] @ x
        x = a @ x
    return h


def weighted(acceleration: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
    """The (T, B) record filtered along time by the impulse response ``h`` (T,), from rest: a causal
    convolution by FFT, zero-padded so that it does not wrap."""
    steps = acceleration.shape[0]
    size = 1 << math.ceil(math.log2(2 * steps))
    spectrum = torch.fft.rfft(acceleration, n=size, dim=0) * torch.fft.rfft(h, n=size)[:, None]
    return torch.fft.irfft(spectrum, n=size, dim=0)[:steps]


@dataclasses.dataclass(frozen=True)
class CostWeights:
    """J = mean(a_w^2)/a^2 + mean(s^2)/s^2 + mean(t^2)/t^2 + mean(F^2)/F^2 + mean(max(0, |s| - free)^2)/stop^2:
    the LQR's Bryson references (``controllers.lqr``) with the Wk-weighted acceleration in place of Y1'',
    and a rattle-space barrier (module text of ``sim.suite.comfort_training``)."""

    acc_ref_m_s2: float = 1.0
    travel_ref_m: float = 0.05
    tyre_ref_m: float = 0.005
    force_ref_n: float = 5000.0
    free_travel_m: float = 0.06
    stop_ref_m: float = 0.002
    barrier: bool = True  # False: the barrier term left out (the LQR's Bryson cost on Wk alone)


def cost_terms(run: dict[str, torch.Tensor], h: torch.Tensor, weights: CostWeights) -> dict[str, torch.Tensor]:
    """Each term of the cost (``CostWeights``), a scalar over every road and time, and their sum ``total`` (without
    ``stop`` when ``weights.barrier`` is false)."""
    a_w = weighted(run["body_acc"], h)
    s = run["deflection"]
    terms = {
        "comfort": torch.mean(a_w ** 2) / weights.acc_ref_m_s2 ** 2,
        "travel": torch.mean(s ** 2) / weights.travel_ref_m ** 2,
        "tyre": torch.mean(run["tyre_deflection"] ** 2) / weights.tyre_ref_m ** 2,
        "force": torch.mean(run["force"] ** 2) / weights.force_ref_n ** 2,
        "stop": torch.mean(torch.relu(s.abs() - weights.free_travel_m) ** 2) / weights.stop_ref_m ** 2,
    }
    # without the barrier its term stays a figure (how far the travel goes beyond), outside the total
    terms["total"] = sum(v for k, v in terms.items() if weights.barrier or k != "stop")
    return terms
