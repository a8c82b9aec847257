"""The comfort cost of ``sim.suite.comfort_rollout``'s records, differentiable (torch): the Wk filter and J.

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
    """The (T, ...) record filtered along time by the impulse response ``h`` (T,), from rest: a causal
    convolution by FFT, zero-padded so that it does not wrap."""
    shape = acceleration.shape
    steps = shape[0]
    flat = acceleration.reshape(steps, -1)  # (T, B) for the quarter bus's (T, B, 1): its FFT as it was
    size = 1 << math.ceil(math.log2(2 * steps))
    spectrum = torch.fft.rfft(flat, n=size, dim=0) * torch.fft.rfft(h, n=size)[:, None]
    return torch.fft.irfft(spectrum, n=size, dim=0)[:steps].reshape(shape)


@dataclasses.dataclass(frozen=True)
class CostWeights:
    """J = mean(a_w^2)/a^2 + mean(s^2)/s^2 + mean(t^2)/t^2 + mean(F^2)/F^2 + mean(max(0, |s| - free)^2)/stop^2:
    the LQR's Bryson references (``controllers.lqr``) with the Wk-weighted acceleration in place of Y1'',
    and a rattle-space barrier (module text of ``sim.suite.comfort_training``). On a bus a_w is the worst
    seat's (the largest of the seats' mean squares, sim.design's ``wk_rms_body_acc_m_s2``) and the other means
    run over every station too."""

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
    if a_w.dim() == 2:  # one column (T, B): a record of the quarter bus's body acceleration
        a_w = a_w[..., None]
    s = run["deflection"]
    worst = torch.stack([torch.mean(a_w[..., k] ** 2) for k in range(a_w.shape[-1])]).max()  # the worst seat's
    terms = {
        "comfort": worst / weights.acc_ref_m_s2 ** 2,
        "travel": torch.mean(s ** 2) / weights.travel_ref_m ** 2,
        "tyre": torch.mean(run["tyre_deflection"] ** 2) / weights.tyre_ref_m ** 2,
        "force": torch.mean(run["force"] ** 2) / weights.force_ref_n ** 2,
        "stop": torch.mean(torch.relu(s.abs() - weights.free_travel_m) ** 2) / weights.stop_ref_m ** 2,
    }
    # without the barrier its term stays a figure (how far the travel goes beyond), outside the total
    terms["total"] = sum(v for k, v in terms.items() if weights.barrier or k != "stop")
    return terms
