"""Exact stationary statistics of the linear closed loop on the ISO 8608 road the simulator drives.

``sim.roads.iso8608.sinusoid_profile`` builds the road as the lines n_k = k / L
(k over the integers with n_min <= k / L <= n_max) of amplitude
A_k = sqrt(2 Gd(n_k) / L) and random phase. Crossed at speed v each line is
a sinusoid of angular frequency w_k = 2 pi n_k v, so an output with
frequency response H (``sim.analysis.frequency``, the 1 kHz sampled loop
the simulator runs, exact at the samples) has the stationary mean square

    generator:  sum_k |H(j w_k)|^2 Gd(n_k) / L

whatever the phases: it is exact over one period L / v, and it is the
expected mean square of a long run. The ideal spectrum gives the integral

    ideal:      integral from n_min to n_max of |H(j 2 pi n v)|^2 Gd(n) dn

(Simpson's rule on 20 001 log-spaced points; the sum is its Riemann sum on the
grid 1 / L). Outside the band the standard's Gd(n) is not generated at all.
The Wk-weighted body acceleration multiplies H by the digital Wk filter the
metrics run at the trace's rate (``sim.analysis.comfort.wk_filter``), so its
value is that of ``wk_rms_body_acc_m_s2``. Keys are the names of
``sim.analysis.metrics.METRICS``.

A finite episode starts at rest: its mean square falls short of the
stationary one by about the start-up transient's share (the passive body
mode decays with a 9.5 s time constant), which tests/test_stationary.py
bounds for 600-s runs.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.integrate import simpson

from sim.analysis import frequency as fr
from sim.roads.iso8608 import ISO_BAND_CYCLES_M, iso_psd_m3, road_length_m

METRIC_NAMES = ("rms_body_acc_m_s2", "wk_rms_body_acc_m_s2", "rms_suspension_travel_m", "rms_tyre_deflection_m",
                "rms_tyre_load_ratio", "rms_force_n")


@dataclasses.dataclass(frozen=True)
class IsoRoad:
    """The road of ``roads.iso``: class, speed (m/s), waviness, band (cycles/m) and length L (m)."""

    road_class: str
    speed_m_s: float
    length_m: float
    waviness: float = 2.0
    band_cycles_m: tuple[float, float] = ISO_BAND_CYCLES_M

    @classmethod
    def from_config(cls, config) -> "IsoRoad":
        """The road ``--road iso`` drives with ``config`` (its length as ``sim.suite.tasks.iso_road`` sets it)."""
        road = config.roads.iso
        length = road_length_m(road.speed_m_s, config.simulation.duration_s, road.fade_in_m, road.n_min_cycles_m,
                               road.length_m)
        return cls(road.road_class, road.speed_m_s, length, road.waviness, (road.n_min_cycles_m, road.n_max_cycles_m))

    def lines(self) -> tuple[np.ndarray, np.ndarray]:
        """(n_k, Gd(n_k)): the spatial frequencies the generator sums, cycles/m, and their PSD, m^3."""
        n_min, n_max = self.band_cycles_m
        k = np.arange(int(math.ceil(n_min * self.length_m - 1e-9)), int(math.floor(n_max * self.length_m + 1e-9)) + 1)
        n = k[k > 0] / self.length_m
        return n, iso_psd_m3(n, self.road_class, self.waviness)


def _mean_squares(plant, form, frequency_hz, static_load_n, sample_rate_hz) -> dict[str, np.ndarray]:
    """|H|^2 of each metric's signal at ``frequency_hz`` (per m of road displacement)."""
    h = fr.response(plant, form, frequency_hz)
    wk = fr.wk_gain(frequency_hz, sample_rate_hz)
    return {
        "rms_body_acc_m_s2": np.abs(h["body_acc"]) ** 2,
        "wk_rms_body_acc_m_s2": np.abs(h["body_acc"] * wk) ** 2,
        "rms_suspension_travel_m": np.abs(h["suspension_travel"]) ** 2,
        "rms_tyre_deflection_m": np.abs(h["tyre_deflection"]) ** 2,
        "rms_tyre_load_ratio": np.abs(h["dynamic_tyre_force"] / static_load_n) ** 2,
        "rms_force_n": np.abs(h["force"]) ** 2,
    }


def exact_rms(plant, form, road: IsoRoad, static_load_n: float) -> dict[str, dict[str, float]]:
    """{"generator": {metric: RMS}, "ideal": {metric: RMS}} (module text).

    Args:
        plant: ``sim.analysis.frequency.linearise`` (its control period is the trace's rate).
        form: ``sim.analysis.frequency.linear_form`` (sampled: the loop the simulator runs).
        road: the ISO road.
        static_load_n: (m1 + m2) g, N, for the tyre-load ratio.
    """
    rate = 1.0 / plant.control_period_s
    n, gd = road.lines()
    lines = _mean_squares(plant, form, n * road.speed_m_s, static_load_n, rate)
    generator = {name: float(math.sqrt(np.sum(value * gd) / road.length_m)) for name, value in lines.items()}
    n_min, n_max = road.band_cycles_m
    grid = np.geomspace(n_min, n_max, 20001)
    dense = _mean_squares(plant, form, grid * road.speed_m_s, static_load_n, rate)
    psd = iso_psd_m3(grid, road.road_class, road.waviness)
    ideal = {name: float(math.sqrt(simpson(value * psd * grid, x=np.log(grid)))) for name, value in dense.items()}
    return {"generator": generator, "ideal": ideal}


def exact_for_config(config, name: str) -> dict[str, dict[str, float]]:
    """``exact_rms`` of controller ``name`` on the ISO road of ``config`` (unlimited: the linear loop).

    Raises:
        sim.analysis.frequency.NotLinearError: ``name`` has no linear form.
    """
    from sim.analysis.metrics import static_tyre_load_n
    from sim.suite.episode import build_controller

    simulation = config.simulation
    plant = fr.linearise(config.plant, simulation.control_period_s, simulation.timestep_s, simulation.integrator)
    form = fr.linear_form(build_controller(config, name), sampled=True)
    return exact_rms(plant, form, IsoRoad.from_config(config), static_tyre_load_n(config.plant))
