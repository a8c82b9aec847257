"""The proposed neural controller of Fig. 3: a P controller and a recurrent hybrid network, F = F_P + F_NN.

The reference is R = 0, so the P controller gives F_P = Kp (0 - (Y1 - Y2)).
The network (Eqs. 3-5, ``controllers.recurrent_hybrid``) sees sensor signals
only and adds F_NN = force_scale_n * y. It learns on line, every control
period, by feedback-error learning (Kawato 1987): the P controller's output is
the network's error signal, e = F_P / force_scale_n, and the weights move
along e * dy/dtheta, so that the network takes over what the feedback has to
correct and F_P shrinks as it learns the inverse dynamics. dy/dtheta is exact
through the recurrence (real-time recurrent learning, ``controllers.rtrl``,
run compiled by ``controllers.rtrl_compiled``).

Two update rules (``update``): ``plain`` is the gradient step of Table 2,
theta += eta e dy/dtheta + mu (last step); ``normalised`` divides the step by
|dy/dtheta|^2, so that y moves by about eta e per step whatever the size of the
gradient. ``recurrence_bound`` rho keeps beta + alpha ||WH||_1 <= rho < 1, so
the network's recurrence is a contraction and its state stays bounded for
bounded inputs; ``leakage`` pulls the weights towards zero (sigma
modification), so that they cannot drift without bound under persistent
excitation. See docs/nn.md.

``reset()`` restores the loaded weights and zeroes the network state, so that
every episode starts from the same weights; ``reset_state()`` keeps what was
learnt (training carries the weights from episode to episode).

Observations are scalars (one bus) or arrays of shape (n,) (n buses: ``vectorised``,
as ``sim.batch`` runs it): then n networks, each with its own weights, momentum,
state and sensitivities, all starting from the loaded weights, step in one compiled
call (``controllers.rtrl_compiled.CompiledRTRLBatch``), each doing the one-bus
operations in their order, so each bus's force is the one-bus run's bit for bit.
Training (``keep_learnt``) keeps the mean of the n networks; ``save`` writes one network.
"""

from __future__ import annotations

import dataclasses
import pathlib
from collections.abc import Mapping
from typing import Any

import numpy as np

from controllers import recurrent_hybrid as rh
from controllers.base import Controller
from controllers.decoupled import CORNER_SENSORS
from controllers.network_params import check_network_params
from controllers.rtrl_compiled import CompiledRTRLBatch, CompiledRTRLKernel
from sim.config import resolve_path
from sim.errors import ConfigError

TEACHERS = ("p", "skyhook", "lqr")  # the feedback controller whose force is the network's error
MAX_HIDDEN = 1000  # n_linear + n_nonlinear: ~7 n^2 sensitivities, 56 MB at the bound


@dataclasses.dataclass(frozen=True)
class NeuralParams:
    """Parameters of ``controllers.nn`` (Table 2 names in brackets).

    Attributes:
        kp: gain of the P controller of Fig. 3, N/m.
        learning_rate: learning term (eta).
        momentum: momentum term (mu).
        alpha: output-feedback gain of Eqs. (3)-(4) (alpha).
        beta: hidden self-feedback gain (beta).
        n_linear: linear hidden neurons (n, first part).
        n_nonlinear: non-linear hidden neurons (n, second part).
        activation: activation of the non-linear neurons (AF): tanh.
        iterations: on-line training steps of ``sim.train`` (N).
        update: plain | normalised (see the module text).
        recurrence_bound: rho < 1 bounding beta + alpha ||WH||_1, or null for none.
        leakage: per-step weight decay (sigma modification), >= 0.
        force_scale_n: the network's unit of force, N: F_NN = force_scale_n * y.
        inputs: sensor name -> its scale (SI units); the network sees value / scale.
        weights: weights file, or null to start from ``init_seed``/``init_scale``.
            A relative path is looked up from the working folder, then from the project.
        init_seed: seed of the initial weights when ``weights`` is null.
        init_scale: initial weights are uniform in [-init_scale, init_scale].
        learn_online: keep learning during control (Fig. 3); false freezes the weights.
        teacher: the feedback controller beside the network, whose force is also its error (feedback-error
            learning): ``p`` (Fig. 3: F_fb = -kp (Y1 - Y2)), ``skyhook`` (F_fb = -c_sky Y1', a comfort
            teacher, issue 24; kp is then unused) or ``lqr`` (F_fb = -K x of ``controllers.lqr`` with its
            default design, the defaults of configs/default.yaml's ``controllers.lqr``; unclipped).
        c_sky: the skyhook teacher's gain, N s/m (``controllers.skyhook``'s default).
    """

    kp: float
    learning_rate: float
    momentum: float
    alpha: float
    beta: float
    n_linear: int
    n_nonlinear: int
    activation: str
    iterations: int
    update: str
    recurrence_bound: float | None
    leakage: float
    force_scale_n: float
    inputs: Mapping[str, float]
    weights: str | None = None
    init_seed: int = 0
    init_scale: float = 0.1
    learn_online: bool = True
    teacher: str = "p"
    c_sky: float = 18400.0

    def __post_init__(self):
        check_network_params(self, CORNER_SENSORS, non_negative=("kp", "learning_rate", "init_scale", "c_sky"),
                             counts=("n_linear", "n_nonlinear", "iterations"), hidden_limit=MAX_HIDDEN,
                             choices=(("teacher", TEACHERS),))

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def check_comfort_weights(path, training, kp: float, learn_online: bool, section: str) -> None:
    """Weights trained off line on the comfort objective (``python -m sim.train --objective comfort``) are a
    controller only beside the P term they were trained with and frozen: on-line feedback-error learning
    would teach them the P term's objective instead (``nn``, and ``nn_coupled`` given such a file).

    Raises:
        ConfigError: ``section``'s kp is not the training's, or it learns on line.
    """
    if not (isinstance(training, dict) and training.get("objective") == "comfort"):
        return
    trained_kp = training.get("kp")
    if trained_kp != kp:
        raise ConfigError(f"{path}: weights trained on the comfort objective beside kp={trained_kp!r}; "
                          f"{section}.kp is {kp!r} (set it to {trained_kp!r})")
    if learn_online:
        raise ConfigError(f"{path}: weights trained off line on the comfort objective run frozen; set "
                          f"{section}.learn_online=false (configs/nn_comfort.yaml)")


class NeuralController(Controller):
    """F = F_P + F_NN of Fig. 3, learning on line; see the module text.

    After each call ``components`` holds (F_P, F_NN) in N.

    Raises:
        ConfigError: the weights file is missing, corrupt, or does not fit the configured network.
    """

    Params = NeuralParams
    vectorised = True  # arrays of n buses: n networks in one compiled call per step (module text)

    def __init__(self, params: NeuralParams, control_period_s: float, force_limit_n: float | None = None):
        super().__init__(params, control_period_s, force_limit_n)
        self.input_names = tuple(params.inputs)
        self._inverse_scales = np.array([1.0 / params.inputs[n] for n in self.input_names])
        self.sizes = rh.Sizes(len(self.input_names), params.n_linear, params.n_nonlinear)
        self.network = rh.RecurrentHybrid(self.sizes, params.alpha, params.beta)
        self.weights_path = None
        if params.weights is None:
            rh.initialise(self.network, params.init_seed, params.init_scale)
        else:
            self.weights_path = resolve_path(params.weights)
            self._load(self.weights_path)
        self._initial_theta = rh.flat_weights(self.network)
        self.kernel = CompiledRTRLKernel(self.sizes.n_inputs, params.n_linear, params.n_nonlinear,
                                 params.alpha, params.beta, self._initial_theta)
        self._u = np.zeros(self.sizes.n_inputs)
        self._teacher_signal, self._teacher_gain = (("body_velocity", params.c_sky) if params.teacher == "skyhook"
                                                    else ("suspension_deflection", params.kp))
        self._lqr = None
        if params.teacher == "lqr":  # its tyre-deflection estimator keeps state: reset with the network
            from controllers.lqr import LQR, LQRParams

            self._lqr = LQR(LQRParams(), control_period_s, None)
        self._learn_args = (params.learning_rate, params.momentum, params.update == "normalised",
                            params.leakage, params.recurrence_bound)
        self.reset()

    def _load(self, path: pathlib.Path) -> None:
        try:
            document = rh.load_weights(path)
        except rh.WeightsError as error:
            raise ConfigError(str(error)) from None
        if list(document.get("inputs", [])) != list(self.input_names):
            raise ConfigError(f"{path}: weights were trained on inputs {document.get('inputs')!r}, "
                              f"controllers.nn.inputs is {list(self.input_names)!r}")
        for key, wanted in (("alpha", self.params.alpha), ("beta", self.params.beta)):
            if document.get(key) != wanted:
                raise ConfigError(f"{path}: weights were trained with {key}={document.get(key)!r}, "
                                  f"controllers.nn.{key} is {wanted!r}")
        for name, shape in self.sizes.shapes().items():
            found = tuple(document["weights"][name].shape)
            if found != shape:
                raise ConfigError(f"{path}: {name} has shape {found}, controllers.nn wants {shape} "
                                  f"({self.sizes.n_inputs} inputs, n_linear={self.sizes.n_linear}, "
                                  f"n_nonlinear={self.sizes.n_nonlinear})")
        self._check_objective(path, document.get("training"))
        with rh.torch.no_grad():
            for name in rh.WEIGHT_NAMES:
                getattr(self.network, name).copy_(document["weights"][name].to(rh.torch.float64))
        bound = self.params.recurrence_bound
        if bound is not None:
            gain = self.params.beta + self.params.alpha * float(
                self.network.WH1.detach().abs().sum() + self.network.WH2.detach().abs().sum())
            if gain > bound:
                raise ConfigError(f"{path}: the weights break the recurrence bound: beta + alpha ||WH||_1 = "
                                  f"{gain:.4g} > controllers.nn.recurrence_bound {bound!r}")

    def _check_objective(self, path: pathlib.Path, training) -> None:
        check_comfort_weights(path, training, self.params.kp, self.params.learn_online, "controllers.nn")

    # -- the control loop ---------------------------------------------------------------
    def reset(self) -> None:
        """Back to the loaded (or initial) weights, with the network at rest."""
        self.kernel.theta[:] = self._initial_theta
        self.reset_state()

    def keep_learnt(self) -> None:
        """Makes the weights learnt so far the ones ``reset()`` returns to (training). After a vectorised
        run (the bus's corners, each network learning on its own signals) that is their mean: one network
        for every corner (within the recurrence bound, which is convex)."""
        if self.batch is not None:
            self.kernel.theta[:] = self.batch.theta.mean(axis=0)
        self._initial_theta = self.kernel.theta.copy()

    def reset_state(self) -> None:
        """The network at rest, keeping the weights learnt so far."""
        self.kernel.reset_state()
        self.batch = None  # the n networks of a vectorised run, made at its first call
        self.components = (0.0, 0.0)
        if self._lqr is not None:
            self._lqr.reset()

    def feedback(self, observation):
        """The teacher's force, N: Fig. 3's P controller, F_P = Kp (0 - (Y1 - Y2)) (R = 0), or the skyhook's
        -c_sky Y1' or the LQR's -K x; an array over buses for arrays."""
        if self._lqr is not None:
            return np.asarray(self._lqr(observation), dtype=float)
        return -self._teacher_gain * np.asarray(observation[self._teacher_signal], dtype=float)

    def teacher_and_inputs(self) -> tuple[tuple[str, float] | None, tuple[str, ...], np.ndarray]:
        """What ``_call_batch`` reads, for the compiled batched loop (``sim.batch.nn_law``): the teacher's
        (observation, gain), F_fb = -gain * observation (None for the lqr teacher, whose estimator keeps a
        state of its own), the network's input names and the inverse scales they are multiplied by."""
        teacher = None if self._lqr is not None else (self._teacher_signal, self._teacher_gain)
        return teacher, self.input_names, self._inverse_scales.copy()

    def __call__(self, observation):
        if np.ndim(observation["suspension_deflection"]) != 0:
            return self._call_batch(observation)
        u = self._u
        for i, name in enumerate(self.input_names):
            u[i] = observation[name]
        u *= self._inverse_scales
        if self._lqr is None:  # feedback(), on a float: faster
            force_p = -self._teacher_gain * float(observation[self._teacher_signal])
        else:
            force_p = float(self.feedback(observation))
        kernel = self.kernel
        force_nn = self.params.force_scale_n * kernel.forward(u)
        if self.params.learn_online:
            kernel.learn(force_p / self.params.force_scale_n, *self._learn_args)
        self.components = (force_p, force_nn)
        return self.clip(force_p + force_nn)

    def _call_batch(self, observation):
        """``__call__`` over n buses at once: the same operations per bus, on arrays of shape (n,)."""
        params = self.params
        deflection = np.asarray(observation["suspension_deflection"], dtype=float)
        n = deflection.shape[0]
        batch = self.batch
        if batch is None or batch.n_copies != n:
            if batch is not None:
                raise ValueError(f"controllers.nn: {n} buses after {batch.n_copies} in one episode; reset() first")
            self.batch = batch = CompiledRTRLBatch(n, self.sizes.n_inputs, params.n_linear, params.n_nonlinear,
                                                   params.alpha, params.beta, self.kernel.theta)
            self._u_batch = np.empty((n, self.sizes.n_inputs))
        u = self._u_batch
        for i, name in enumerate(self.input_names):
            u[:, i] = observation[name]
        u *= self._inverse_scales
        force_p = np.asarray(self.feedback(observation), dtype=float)
        y = batch.step(u, force_p / params.force_scale_n, params.learn_online, *self._learn_args)
        force_nn = params.force_scale_n * y
        self.components = (force_p, force_nn)
        return self.clip(force_p + force_nn)

    def adopt_batch(self, batch: CompiledRTRLBatch) -> None:
        """Takes ``batch`` (networks a compiled loop ran) as its own, as ``_call_batch`` leaves them: the next call on
        as many buses goes on from them."""
        self.batch, self._u_batch = batch, np.empty((batch.n_copies, self.sizes.n_inputs))

    # -- weights ------------------------------------------------------------------------
    def learnt_network(self) -> rh.RecurrentHybrid:
        """The torch network with the weights learnt so far."""
        network = rh.RecurrentHybrid(self.sizes, self.params.alpha, self.params.beta)
        rh.set_flat_weights(network, self.kernel.theta)
        return network

    def save(self, path, config: dict, training: dict) -> None:
        """Writes the weights learnt so far, with the config and the training that made them."""
        rh.save_weights(path, self.learnt_network(), self.input_names, config, training)
