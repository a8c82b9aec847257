"""A differentiable rollout (torch) of the paper's network on a linear vehicle, and its comfort cost.

What ``python -m sim.train [--vehicle V] --ctrl nn --objective comfort`` descends
(``sim.suite.comfort_training``, docs/nn.md). Any vehicle of ``models.vehicle``: the quarter bus, or the
half and full bus with the same network (one set of weights) at every wheel station, each station seeing
its own sensors as ``controllers.decoupled`` runs ``nn`` on the bus. Three parts, each exact for the
1 kHz sampled loop that ``sim.run`` runs in MuJoCo:

- **the plant**: the project's independent reference equations (``sim.analysis.reference
  .paired_state_matrices``, Appendix A for one station: x = (Y1, Y1', Y2, Y2'), u = (F, W, W'); a bus's
  x = (Z, Z', pitch, pitch', [roll, roll',] Y2_s, Y2_s' ...), u = (F_s, W_s, W_s')), discretised exactly
  (matrix exponential) for the inputs as the MuJoCo loop applies them: the forces held over the control
  period (zero-order hold), and over each physics step every road plate moving as
  ``sim.suite.layout.drive_road_plates`` drives it, W(t_j) + W'(t_j) tau + a_j tau^2 / 2 with a_j the
  constant acceleration that reaches W(t_j + h). Linear, so the state is the roads' response
  (``free_response``, numpy, no gradient) plus the held forces' (in torch);
- **the loop's sampling**: the controller sees the state at the period's start and the body
  acceleration under the previous period's forces (MuJoCo's ``mj_forward`` before the new force; on a
  bus every corner's force moves every body point); the trace's accelerations, which the comfort figures
  weight, are the ones with the new forces;
- **the network**: Eqs. 3-5 (``controllers.recurrent_hybrid``) over a batch of roads and stations, F_s =
  F_P,s + force_scale_n y_s clipped to the actuator's limit, F_P,s = -kp (Y1_s - Y2_s) (kp 0: no P term).

The comfort cost on these records (the Wk filter, the worst seat): ``sim.suite.comfort_cost``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import torch
from scipy.linalg import expm

# The controller's sensors, as linear rows of (x, F_prev): observation = x @ row[:nx] + F_prev @ row[nx:].
OBSERVABLE = ("suspension_deflection", "suspension_velocity", "body_velocity", "body_acceleration")


@dataclasses.dataclass(frozen=True)
class LoopMatrices:
    """A vehicle's sampled loop: continuous (A, B) and, per control period, x+ = Phi x + Gamma F + r.

    x pairs each coordinate with its rate (``reference.coordinate_order``): the quarter bus's (Y1, Y1', Y2, Y2'),
    a bus's (Z, Z', pitch, pitch', [roll, roll',] Y2_s, Y2_s' per station); F one force per station.
    """

    a: np.ndarray  # (nx, nx)
    b: np.ndarray  # (nx, 3 m), u = (F_1..F_m, W_1..W_m, W'_1..W'_m)
    m1: float  # the body's mass (the quarter bus's m1)
    timestep_s: float
    sub_steps: int  # physics steps per control period
    step_phi: np.ndarray  # one physics step's exp(A h)
    step_road: tuple[np.ndarray, np.ndarray, np.ndarray]  # (G0, G1, G2), each (nx, 2 m): the road polynomial's
    phi: np.ndarray  # one control period's
    gamma: np.ndarray  # (nx,) for one station (the quarter bus), else (nx, m): the held forces'
    points: np.ndarray  # (m, n_q): each station's body point Y1_s over q (``Equations.body_point``)
    body_dofs: int
    seats: np.ndarray  # (S, n_q): the rows over q whose accelerations the comfort term weights

    @property
    def stations(self) -> int:
        return self.points.shape[0]

    @property
    def gamma_matrix(self) -> np.ndarray:
        """Gamma as (nx, m) whatever the vehicle."""
        return self.gamma.reshape(self.a.shape[0], self.stations)

    def position_rows(self, rows_q: np.ndarray) -> np.ndarray:
        """Rows over q (k, n_q) as rows over x: the coordinates at x's even places."""
        out = np.zeros((rows_q.shape[0], self.a.shape[0]))
        out[:, 0::2] = rows_q
        return out

    def acceleration_rows(self, rows_q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(over x (k, nx), over F (k, m)): the accelerations of rows over q, from x' = A x + B u."""
        return rows_q @ self.a[1::2], rows_q @ self.b[1::2, :self.stations]

    def deflection_rows(self) -> np.ndarray:
        """(m, nx): each station's Y1_s - Y2_s over x."""
        wheels = np.zeros_like(self.points)
        wheels[:, self.body_dofs:] = np.eye(self.stations)
        return self.position_rows(self.points - wheels)

    def wheel_columns(self) -> np.ndarray:
        """Each station's Y2_s's place in x."""
        return 2 * (self.body_dofs + np.arange(self.stations))


def loop_matrices(plant, timestep_s: float, control_period_s: float, seats=None) -> LoopMatrices:
    """The exact discretisation (module text) of ``plant``: Table 1's (``models.quarter_bus.PlantParameters``,
    the comfort term on Y1'') or a ``models.vehicle.Vehicle`` (a bus: ``seats`` {name: (x, y)} m from the centre
    of mass, ``sim.analysis.seats.seat_positions_m``, whose Z'' - x theta'' + y phi'' the comfort term weights)."""
    from models.vehicle import Vehicle, from_plant
    from sim.analysis.reference import equations, paired_state_matrices

    vehicle = plant if isinstance(plant, Vehicle) else from_plant(plant)
    sub_steps = round(control_period_s / timestep_s)
    if sub_steps < 1 or abs(sub_steps * timestep_s - control_period_s) > 1e-9 * control_period_s:
        raise ValueError(f"control period {control_period_s!r} s is not a whole number of steps of {timestep_s!r} s")
    a, b = paired_state_matrices(vehicle)
    eq = equations(vehicle)
    nb, stations = eq.body_coordinates, len(eq.stations)
    points = np.array([eq.body_point(i) for i in range(stations)])
    if seats is None:
        if stations != 1:
            raise ValueError(f"the {vehicle.name}: give its seats (the comfort term's accelerations)")
        seat_rows = points
    else:
        lever = {"heave": lambda x, y: 1.0, "pitch": lambda x, y: -x, "roll": lambda x, y: y}
        seat_rows = np.zeros((len(seats), len(eq.coordinates)))
        for k, (x, y) in enumerate(seats.values()):
            for j, dof in enumerate(vehicle.body_dofs):
                seat_rows[k, j] = lever[dof](x, y)
    h = timestep_s
    # x' = A x + B_F F + B_r v(tau), v = (W, W') a quadratic in tau: the chain (x, F, v, v', v'') is linear.
    n, f, m = a.shape[0], stations, 2 * stations
    size = n + f + 3 * m
    block = np.zeros((size, size))
    block[:n, :n], block[:n, n:n + f] = a, b[:, :f]
    block[:n, n + f:n + f + m] = b[:, f:]
    block[n + f:n + f + m, n + f + m:n + f + 2 * m] = np.eye(m)
    block[n + f + m:n + f + 2 * m, n + f + 2 * m:] = np.eye(m)
    e = expm(block * h)
    step_phi, step_gamma = e[:n, :n], e[:n, n:n + f]
    g0, g1, g2 = (e[:n, n + f + i * m:n + f + (i + 1) * m] for i in range(3))
    phi, gamma = np.eye(n), np.zeros((n, f))
    for _ in range(sub_steps):
        phi, gamma = step_phi @ phi, step_phi @ gamma + step_gamma
    if stations == 1:
        gamma = gamma[:, 0]
    return LoopMatrices(a, b, float(vehicle.mass_kg), float(h), sub_steps, step_phi, (g0, g1, g2), phi, gamma,
                        points, nb, seat_rows)


@dataclasses.dataclass(frozen=True)
class RoadBatch:
    """B roads over T control periods, as the rollout needs them (numpy, float64)."""

    free: np.ndarray  # (T, B, nx): the road's response from rest at each period's start
    heights: np.ndarray  # (T, B, m): W_s at each period's start
    rates: np.ndarray  # (T, B, m): W_s'


def _per_station(values, size: int) -> np.ndarray:
    """(times, m) from a road's vectorised answer: one station's (times,) or a ``VehicleRoad``'s (times, m)."""
    values = np.asarray(values, dtype=float)
    return values.reshape(size, -1)


def free_response(matrices: LoopMatrices, roads, steps: int) -> RoadBatch:
    """The plant's response to each road, no force: a quarter-bus ``Road`` or a bus's ``VehicleRoad`` (objects
    with vectorised ``height(t)``, ``rate(t)``: (times,) or (times, m))."""
    h, n_sub = matrices.timestep_s, matrices.sub_steps
    times = np.arange(steps * n_sub + 1) * h
    g0, g1, g2 = matrices.step_road
    nx, m = matrices.a.shape[0], matrices.stations
    free = np.zeros((steps, len(roads), nx))
    heights, rates = np.zeros((steps, len(roads), m)), np.zeros((steps, len(roads), m))
    for i, road in enumerate(roads):
        w = _per_station(road.height(times), times.size).T  # (m, times)
        wd = _per_station(road.rate(times), times.size).T
        acc = 2.0 * (w[:, 1:] - w[:, :-1] - wd[:, :-1] * h) / (h * h)  # the plate's constant acceleration, a step
        # v = (W, W'): v(0) = (W_j, W'_j), v'(0) = (W'_j, a_j), v''(0) = (a_j, 0)
        drive = (g0 @ np.concatenate([w[:, :-1], wd[:, :-1]]) + g1 @ np.concatenate([wd[:, :-1], acc])
                 + g2 @ np.concatenate([acc, np.zeros_like(acc)])).T
        x = np.zeros(nx)
        for j in range(steps * n_sub):
            if j % n_sub == 0:
                free[j // n_sub, i] = x
            x = matrices.step_phi @ x + drive[j]
        heights[:, i], rates[:, i] = w[:, :-1:n_sub].T[:steps], wd[:, :-1:n_sub].T[:steps]
    return RoadBatch(free, heights, rates)


def observation_rows(matrices: LoopMatrices, inputs: dict[str, float]) -> np.ndarray:
    """(m, len(inputs), nx + m): each station's inputs over (x, F_prev), divided by their scales (the network's u).
    A station sees its own sensors (``controllers.decoupled``); its body acceleration has every station's force."""
    nx, m = matrices.a.shape[0], matrices.stations
    travel = matrices.deflection_rows()
    body = matrices.position_rows(matrices.points)
    acc_x, acc_f = matrices.acceleration_rows(matrices.points)  # Y1_s'' has no road term (the road acts on wheels)
    rows = np.zeros((m, len(inputs), nx + m))
    for s in range(m):
        for k, (name, scale) in enumerate(inputs.items()):
            row = rows[s, k]
            if name == "suspension_deflection":
                row[:nx] = travel[s]
            elif name == "suspension_velocity":
                row[1:nx:2] = travel[s, 0::2]
            elif name == "body_velocity":
                row[1:nx:2] = body[s, 0::2]
            elif name == "body_acceleration":
                row[:nx], row[nx:] = acc_x[s], acc_f[s]
            else:
                raise ValueError(f"input {name!r}: the comfort rollout models {', '.join(OBSERVABLE)}")
            row /= scale
    return rows


@dataclasses.dataclass(frozen=True)
class Scheme:
    """Fig. 3's loop around the network: the P term, the network's unit of force, the actuator's limit."""

    kp: float
    force_scale_n: float
    force_limit_n: float | None
    alpha: float
    beta: float


def comfort_acceleration(x, forces, matrices: LoopMatrices):
    """(T, B, S): the accelerations the comfort term weights (the quarter bus's Y1'', a bus's seats'), torch."""
    if matrices.stations == 1:  # the quarter bus's operations as they were (its shipped weights bit for bit)
        return (x @ torch.as_tensor(matrices.a[1], dtype=x.dtype) + forces[..., 0] / matrices.m1)[..., None]
    acc_x, acc_f = matrices.acceleration_rows(matrices.seats)
    return x @ torch.as_tensor(acc_x.T, dtype=x.dtype) + forces @ torch.as_tensor(acc_f.T, dtype=x.dtype)


def outputs(x, forces, heights, matrices: LoopMatrices) -> dict[str, torch.Tensor]:
    """The cost's records from the states (T, B, nx) and forces (T, B, m): (T, B, m) travel, tyre deflection and
    force, (T, B, S) the comfort accelerations."""
    travel = torch.as_tensor(matrices.deflection_rows().T, dtype=x.dtype)
    if matrices.stations == 1:  # Y1 - Y2 as it was computed (bit for bit)
        deflection = (x[..., 0] - x[..., 2])[..., None]
    else:
        deflection = x @ travel
    wheels = torch.as_tensor(matrices.wheel_columns())
    return {"deflection": deflection,
            "tyre_deflection": x[..., wheels] - torch.as_tensor(heights, dtype=x.dtype),
            "force": forces,
            "body_acc": comfort_acceleration(x, forces, matrices)}


def rollout(weights: dict[str, torch.Tensor], scheme: Scheme, matrices: LoopMatrices, rows: np.ndarray,
            batch: RoadBatch) -> dict[str, torch.Tensor]:
    """Runs the loop over every road at once, one network (the same weights) at every station; returns
    ``outputs`` and ``state`` (T, B, nx), differentiable in ``weights`` (WI1, WI2, WH1, WH2)."""
    dtype = weights["WI1"].dtype
    free = torch.as_tensor(batch.free, dtype=dtype)
    steps, n_roads, nx = free.shape
    m = matrices.stations
    rows_x = torch.as_tensor(rows[:, :, :nx], dtype=dtype)  # (m, nI, nx)
    rows_f = torch.as_tensor(rows[:, :, nx:], dtype=dtype)  # (m, nI, m)
    free_u = torch.einsum("tbx,six->tbsi", free, rows_x)  # (T, B, m, nI): the road's part of every input
    phi_t = torch.as_tensor(matrices.phi.T, dtype=dtype)
    gamma_t = torch.as_tensor(matrices.gamma_matrix.T, dtype=dtype)  # (m, nx)
    travel_t = torch.as_tensor(matrices.deflection_rows().T, dtype=dtype)  # (nx, m)
    wi1_t, wi2_t, wh1_t, wh2_t = (weights[k].T for k in ("WI1", "WI2", "WH1", "WH2"))
    held = torch.zeros(n_roads, nx, dtype=dtype)
    force = torch.zeros(n_roads, m, dtype=dtype)
    x1 = torch.zeros(n_roads, m, wi1_t.shape[1], dtype=dtype)
    x2 = torch.zeros(n_roads, m, wi2_t.shape[1], dtype=dtype)
    y = torch.zeros(n_roads, m, 1, dtype=dtype)
    helds, forces = [], []
    limit = scheme.force_limit_n
    for k in range(steps):
        # force: the previous period's, every station's (a bus's body acceleration has them all)
        u = free_u[k] + torch.einsum("bx,six->bsi", held, rows_x) + torch.einsum("bt,sit->bsi", force, rows_f)
        feedback = scheme.alpha * y.sum(dim=2, keepdim=True)
        x1 = u @ wi1_t + scheme.beta * x1 + feedback
        x2 = torch.tanh(u @ wi2_t + scheme.beta * x2 + feedback)
        y = x1 @ wh1_t + x2 @ wh2_t
        force = scheme.force_scale_n * y[..., 0]
        if scheme.kp:
            force = force - scheme.kp * ((free[k] + held) @ travel_t)
        if limit is not None:
            force = torch.clamp(force, -limit, limit)
        helds.append(held)
        forces.append(force)
        held = held @ phi_t + force @ gamma_t
    x = free + torch.stack(helds)
    run = outputs(x, torch.stack(forces), batch.heights, matrices)
    run["state"] = x
    return run
