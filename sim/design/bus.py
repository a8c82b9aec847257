"""Exact stationary statistics of a linear design on the half or full bus on the two-track ISO road.

The bus's continuous closed loop (``sim.analysis.frequency_plant.reference_plant`` of the bus,
the controller's ``VehicleLaw``: a station law at every corner, or ``full_lqr``'s whole-vehicle law)
is x' = A x + B r, y = C x + D r, r = (W_c, W_c') for each corner c. Each output's response to
corner c's road is H_c(jw) = C (jw - A)^-1 (b_c + jw b_c') + d_c + jw d_c', evaluated on all
frequencies at once from one eigendecomposition of A (a residue matrix times 1 / (jw - lambda)).
The front wheels meet their track's road, the rear ones wheelbase / v later; the right track is
coherent with the left by rho(n) (``sim.roads.two_track.coherence``, the config's model). With
h_L = H_fl + H_rl e^(-jw d), h_R = H_fr + H_rr e^(-jw d) an output's mean square is

    integral over the band of Gd(n) (|h_L|^2 + |h_R|^2 + 2 rho(n) Re(h_L conj(h_R))) dn

(the "expected" value of ``sim.analysis.stationary``, there summed on one run's lines k / L; here
Simpson's rule on ``POINTS`` log-spaced frequencies of the ideal spectrum). The half bus runs on the
left track alone (h_R = 0). A seat at (x, y) from the centre of mass has the acceleration
Z'' - x theta'' + y phi''; its Wk-weighted value multiplies by the analogue |Wk(jw)|^2
(``sim.design.exact.wk_state_space``). Objectives, as the quarter bus's names: the worst seat's
(Wk) RMS acceleration, the worst corner's RMS travel, tyre deflection, dynamic tyre load over that
corner's static load, and force; and the mean actuator power summed over the corners (the sum of the
corners' mean(|F_c v_c|), as ``sim.batch``'s ``total_mean_actuator_power_w``): at each corner E|F v| of the
jointly Gaussian force and suspension velocity from their variances and covariance, the covariance the
integral of the cross-spectral density Re(h_L,F conj h_L,v) + Re(h_R,F conj h_R,v)
+ rho Re(h_L,F conj h_R,v + h_R,F conj h_L,v).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
from scipy.integrate import simpson

import controllers
from sim.analysis import frequency as fr
from sim.design import exact as ex

POINTS = 1001  # log-spaced frequencies over the band: within 7e-6 of 8001 points on the lightly damped passive bus
SEAT_OBJECTIVES = ("wk_rms_body_acc_m_s2", "rms_body_acc_m_s2")
CORNER_OUTPUTS = {"rms_suspension_travel_m": "suspension_travel", "rms_tyre_deflection_m": "tyre_deflection",
                  "rms_tyre_load_ratio": "dynamic_tyre_force", "rms_force_n": "force"}


@dataclasses.dataclass(frozen=True)
class _Grid:
    """A road's frequencies as the bus meets them (module text)."""

    n: np.ndarray        # cycles/m
    omega: np.ndarray    # rad/s
    weight: np.ndarray   # Gd(n) n: the integrand's factor on d(ln n)
    rho: np.ndarray      # left-right coherence
    late: np.ndarray     # exp(-j w wheelbase / v)
    wk2: np.ndarray      # |Wk(jw)|^2, analogue


@dataclasses.dataclass
class BusContext:
    """What every design of a bus study shares: the config, the bus, its plant, seats and static loads."""

    config: object
    vehicle: str
    params: object
    plant: object
    seats: dict
    static_load_n: dict

    @classmethod
    def of(cls, config, vehicle: str) -> "BusContext":
        from models import bus as mb
        from models.vehicle import from_bus
        from sim.analysis.seats import seat_positions_m
        from sim.suite.vehicles import bus_parameters

        params = bus_parameters(config, vehicle)
        plant = fr.reference_plant(from_bus(params), config.simulation.control_period_s)
        static = {c: forces[1] for c, forces in mb.static_spring_forces_n(params).items()}
        return cls(config, vehicle, params, plant, seat_positions_m(config), static)

    def built(self, family, values: dict[str, float]):
        """(plant, controller) of ``family`` with ``values``: a whole-vehicle controller, or the one every corner
        runs. The passive family's c1 and k1 are every corner's.

        Raises:
            controllers.robust_design.SynthesisError: hinf or h2 weights that admit no controller.
        """
        from controllers.coupled import is_coupled, make_coupled
        from models.vehicle import from_bus

        plant, params = self.plant, self.params
        if family.plant_parameters:
            changed = {p: values[p] for p in family.plant_parameters}
            params = dataclasses.replace(params, corners={c: dataclasses.replace(s, **changed)
                                                          for c, s in params.corners.items()})
            plant = fr.reference_plant(from_bus(params), self.config.simulation.control_period_s)
        own = dict(self.config.controllers.get(family.controller) or {})
        own.update({p: v for p, v in values.items() if p not in family.plant_parameters and p not in family.config_keys})
        period = self.config.simulation.control_period_s
        if is_coupled(family.controller):
            return plant, make_coupled(family.controller, params, period, own, None, where=f"design {family.name}")
        return plant, controllers.make(family.controller, period, own, None, where=f"design {family.name}")

    def law(self, family, plant, controller, sampled: bool = False):
        """The ``VehicleLaw`` of a built design: continuous, or the 1 kHz loop's (``sampled``)."""
        from controllers.coupled import is_coupled

        if is_coupled(family.controller):
            return fr.vehicle_law(controller, plant.vehicle, sampled)
        return fr.decoupled_law([fr.linear_form(controller, sampled=sampled)] * len(plant.vehicle.stations),
                                plant.vehicle)

    def design(self, family, values: dict[str, float], sampled: bool = False):
        """(plant, ``VehicleLaw``) of ``family`` with ``values``: continuous, or the 1 kHz loop's (``sampled``)."""
        plant, controller = self.built(family, values)
        return plant, self.law(family, plant, controller, sampled)

    def evaluate(self, family, values: dict[str, float], roads, objectives=tuple(ex.OBJECTIVES), sampled: bool = False):
        """[{objective: RMS, worst seat or corner} per road], or None when the continuous or the 1 kHz
        sampled loop is unstable: the continuous loop's values, or with ``sampled`` the 1 kHz loop's
        (``sim.design.bus_sampled``). The controller is built once (an H-infinity design is a synthesis)."""
        plant, controller = self.built(family, values)
        if family.sampled_only:  # the preview LQR: its 1 kHz loop with every corner's feed-forward
            from sim.design import bus_sampled

            range_m = values.get("preview_m", self.config.preview.range_m)
            rear = family.fixed.get("preview.rear", self.config.preview.rear)
            return bus_sampled.preview_values(self, plant, controller, range_m, roads, tuple(objectives), rear)
        law = self.law(family, plant, controller)
        (a, b, c, d), (kx, kz, kr) = fr.continuous_loop(plant, fr.as_law(plant, law))
        if np.max(np.linalg.eigvals(a).real) >= 0.0:
            return None
        sampled_law = self.law(family, plant, controller, sampled=True)
        if not fr.sampled_loop_stable(plant, sampled_law):
            return None
        if sampled:
            from sim.design import bus_sampled

            return bus_sampled.road_values(self, plant, sampled_law, roads, tuple(objectives))
        rms_objectives = tuple(o for o in objectives if o != ex.POWER)
        rows, names = self._rows(plant, c, d, np.hstack([kx, kz]), kr, rms_objectives)
        power_rows = self._power_rows(plant, a, b, c, d, np.hstack([kx, kz]), kr) if ex.POWER in objectives else None
        out = []
        for road in roads:
            if road.band_cycles_m is None:
                raise ValueError("the bus is evaluated on band-limited roads only")
            values = {}
            if names:
                rms = np.sqrt(np.maximum(self.mean_squares(a, b, rows, names, road), 0.0))
                values = {o: float(max(v for v, n in zip(rms, names) if n[0] == o)) for o in rms_objectives}
            if power_rows is not None:
                values[ex.POWER] = sum(self.corner_powers(a, b, power_rows, road))
            out.append({o: values[o] for o in objectives})
        return out

    def _power_rows(self, plant, a, b, c, d, force_c, force_d):
        """(C rows, D rows): every corner's force, then every corner's suspension velocity, the travel's row
        through the loop (C (A x + B r): the travel reads no road, so its rate has no W'' term)."""
        index = {name: i for i, name in enumerate(plant.outputs)}
        travel = [index[plant.vehicle.column("suspension_travel", s.name)] for s in plant.vehicle.stations]
        if np.any(d[travel] != 0.0):
            raise ValueError("the suspension travel reads the road directly: no velocity row")
        return np.vstack([force_c, c[travel] @ a]), np.vstack([force_d, c[travel] @ b])

    def corner_powers(self, a, b, power_rows, road: ex.Road) -> list[float]:
        """Each corner's mean(|F (Y1' - Y2')|): E|F v| of the jointly Gaussian force and suspension velocity
        (``ex.mean_power``) from their variances and covariance on the two-track ``road``."""
        m = len(self.plant.vehicle.stations)
        left, right, grid = self.track_responses(a, b, power_rows, road)
        powers = []
        for i in range(m):
            moments = [simpson(_cross_density(left, right, grid.rho, j, k) * grid.weight, x=np.log(grid.n))
                       for j, k in ((i, i), (m + i, m + i), (i, m + i))]
            powers.append(ex.mean_power(moments[0], moments[1], float(moments[2])))
        return powers

    def _rows(self, plant, c, d, force_c, force_d, objectives):
        """(C rows, D rows) of every seat's and corner's output the objectives need, and their (objective,
        where, wk) names."""
        index = {name: i for i, name in enumerate(plant.outputs)}
        vehicle = plant.vehicle
        rows_c, rows_d, names = [], [], []
        for objective in objectives:
            if objective in SEAT_OBJECTIVES:
                for seat, (x, y) in self.seats.items():
                    weights = {"Z_acc": 1.0, "pitch_acc": -x, "roll_acc": y}
                    used = {k: w for k, w in weights.items() if k in index}
                    rows_c.append(sum(w * c[index[k]] for k, w in used.items()))
                    rows_d.append(sum(w * d[index[k]] for k, w in used.items()))
                    names.append((objective, seat, objective == "wk_rms_body_acc_m_s2"))
                continue
            for i, station in enumerate(vehicle.stations):
                base = CORNER_OUTPUTS[objective]
                if base == "force":
                    row_c, row_d = force_c[i], force_d[i]
                else:
                    k = index[vehicle.column(base, station.name)]
                    row_c, row_d = c[k], d[k]
                scale = 1.0 / self.static_load_n[station.name] if objective == "rms_tyre_load_ratio" else 1.0
                rows_c.append(scale * row_c), rows_d.append(scale * row_d)
                names.append((objective, station.name, False))
        return (np.array(rows_c), np.array(rows_d)), names

    def mean_squares(self, a, b, rows, names, road: ex.Road) -> np.ndarray:
        """Each row's stationary mean square on the two-track ``road`` (module text)."""
        left, right, grid = self.track_responses(a, b, rows, road)
        density = np.abs(left) ** 2 + np.abs(right) ** 2 + 2.0 * grid.rho * np.real(left * np.conj(right))
        wk = np.array([grid.wk2 if weighted else np.ones_like(grid.wk2) for _, _, weighted in names])
        return simpson(density * wk * grid.weight, x=np.log(grid.n), axis=1)

    def track_responses(self, a, b, rows, road: ex.Road):
        """(h_L, h_R, grid): each row's response to the left and the right track on ``road``'s frequencies."""
        grid = self.grid(road)
        rc, rd = rows
        jw = 1j * grid.omega
        lam, v = np.linalg.eig(a)
        if np.linalg.cond(v) < 1e12:  # jw / (jw - lam) = 1 + lam / (jw - lam): W' folds into W's residues
            projected = np.linalg.solve(v, b.astype(complex))
            per_road = projected[:, 0::2] + lam[:, None] * projected[:, 1::2]
            residues = np.einsum("ok,ks->osk", rc @ v, per_road)
            per_station = residues @ (1.0 / (jw[None, :] - lam[:, None]))  # (outputs, stations, frequencies)
            per_station = per_station + (rc @ b[:, 1::2] + rd[:, 0::2])[:, :, None] + rd[:, 1::2, None] * jw
        else:  # nearly repeated poles: a solve per frequency
            states = np.linalg.solve(jw[:, None, None] * np.eye(len(a)) - a, np.broadcast_to(b, (len(jw),) + b.shape))
            h = np.einsum("ok,fkr->orf", rc, states) + rd[:, :, None]
            per_station = h[:, 0::2] + jw * h[:, 1::2]                       # (outputs, stations, frequencies)
        stations = [s.name for s in self.plant.vehicle.stations]
        if stations == [""]:  # one station (a quarter bus laid out as a vehicle): one track, no rear wheel
            return per_station[:, 0], np.zeros_like(per_station[:, 0]), grid
        left = per_station[:, stations.index("fl")] + per_station[:, stations.index("rl")] * grid.late
        right = (per_station[:, stations.index("fr")] + per_station[:, stations.index("rr")] * grid.late) \
            if "fr" in stations else np.zeros_like(left)
        return left, right, grid

    def grid(self, road: ex.Road) -> _Grid:
        return _grid(road, self.config.roads.iso.coherence_model, self._separation(), self.params.wheelbase_m)

    def _separation(self) -> float:
        given = self.config.roads.iso.coherence_separation_m
        return float(given if given is not None else self.params.track_m)


def _cross_density(left, right, rho, i: int, k: int) -> np.ndarray:
    """The two-track cross-spectral density of rows i and k over Gd: Re(h_L,i conj h_L,k) + Re(h_R,i conj h_R,k)
    + rho Re(h_L,i conj h_R,k + h_R,i conj h_L,k) (the mean square's density when i = k)."""
    same = np.real(left[i] * np.conj(left[k]) + right[i] * np.conj(right[k]))
    return same + rho * np.real(left[i] * np.conj(right[k]) + right[i] * np.conj(left[k]))


@functools.lru_cache(maxsize=32)
def _grid(road: ex.Road, model: str, separation_m: float, wheelbase_m: float) -> _Grid:
    from sim.roads.iso8608 import iso_psd_m3
    from sim.roads.two_track import coherence

    n = np.geomspace(*road.band_cycles_m, POINTS)
    omega = 2.0 * math.pi * n * road.speed_m_s
    aw, bw, cw, dw = ex.wk_state_space()
    wk = dw[0, 0] + np.einsum("k,fk->f", cw[0], np.linalg.solve(
        1j * omega[:, None, None] * np.eye(len(aw)) - aw, np.broadcast_to(bw, (len(omega),) + bw.shape))[..., 0])
    return _Grid(n, omega, iso_psd_m3(n, road.road_class, road.waviness) * n,
                 coherence(n, model, separation_m, road.waviness), np.exp(-1j * omega * wheelbase_m / road.speed_m_s),
                 np.abs(wk) ** 2)
