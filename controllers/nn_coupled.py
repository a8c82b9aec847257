"""The coupled neural scheme (issue 13): one recurrent hybrid network (Eqs. 3-5) for the whole bus.

The decoupled scheme (``controllers.nn`` at every corner, ``controllers/decoupled.py``)
runs one network per wheel station on that station's own signals. Here one
network sees every station: its input layer takes the same per-station signals
(``inputs``, each over its scale) of all the stations, stacked station by
station, u = (u_fl, u_fr, u_rl, u_rr) (the half bus: fl, rl), and its output
layer gives one force per corner, F_NN,c = force_scale_n * y_c. Beside it, at
every corner, the P controller of Fig. 3, F_P,c = -Kp (Y1 - Y2)_c, and the
same training signal: feedback-error learning with corner c's error
e_c = F_P,c / force_scale_n (``controllers.rtrl_coupled``: the step moves y_c by
about learning_rate * e_c, the same rule as the decoupled network's).
F_c = F_P,c + F_NN,c, clipped to the actuator limit at each corner.

Hidden layer: the decoupled network's n_linear + n_nonlinear neurons once per
station (``n_linear_per_station``, ``n_nonlinear_per_station``; 4 x (6 + 6)
on the full bus), so that the coupled network holds the decoupled scheme
exactly and has the same capacity per corner; what coupling adds are the
cross-station weights: every station's signals into every hidden neuron
(WI), every hidden neuron into every force (WH).

- ``coupling``: ``full`` (the cross-station weights learn on line; they start
  at zero) or ``none`` (held at zero: with ``output_feedback: station`` the
  network is then the four decoupled networks, trace for trace, a test).
- ``output_feedback``: Eqs. (3)-(4)'s alpha J y(t). ``station``: each
  station's hidden neurons get its own force, alpha y_c (J block-diagonal, as
  in four decoupled networks); ``all``: J all ones as the paper writes it for
  nO outputs, every hidden neuron gets alpha * sum_c y_c. With ``all`` the
  four stations' WH share one recurrence bound (beta + alpha ||WH||_1 <= rho
  over all of WH), which the decoupled weights placed at each station break
  4x over: it needs ``weights: null`` or ``recurrence_bound: null``.
- ``weights``: a whole-bus network's file (``python -m sim.train --ctrl nn_coupled
  --vehicle V``: one output per station, the cross-station weights learnt; the
  default of each bus), read whole; or a weights file of the decoupled network
  (``python -m sim.train``, the per-station inputs and sizes), placed at every
  station; null: every station's block drawn from ``init_seed`` / ``init_scale``
  as the decoupled network draws its own. From a decoupled file or null the
  cross-station weights start at zero: at t = 0 the coupled network is the
  decoupled scheme, and coupling grows only as it learns.

After each call ``components`` holds (F_P, F_NN), arrays over the corners, N.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from controllers.coupled_base import WholeVehicleController
from controllers.decoupled import CORNER_SENSORS
from controllers.network_params import check_network_params
from sim.errors import ConfigError

COUPLINGS = ("full", "none")
OUTPUT_FEEDBACKS = ("station", "all")
_BOUND_ROUNDING = 1e-12  # the recurrence gain of loaded weights may exceed the bound by this (rounding)
MAX_HIDDEN_PER_STATION = 100  # RTRL holds hidden x weights sensitivities: ~25 MB on the full bus at the bound


@dataclasses.dataclass(frozen=True)
class NeuralCoupledParams:
    """Parameters of ``controllers.nn_coupled`` (module text; the others as ``controllers.nn.NeuralParams``).

    Attributes:
        kp: gain of the P controller beside the network at every corner, N/m.
        learning_rate, momentum: eta and mu of the on-line step.
        alpha, beta: output-feedback and self-feedback gains of Eqs. (3)-(4).
        n_linear_per_station, n_nonlinear_per_station: hidden neurons per wheel station.
        activation: tanh.
        update: plain | normalised.
        recurrence_bound: rho < 1 (module text), or null for none.
        leakage: per-step weight decay, in [0, 1).
        force_scale_n: F_NN,c = force_scale_n * y_c, N.
        inputs: sensor name -> its scale (SI units), the same at every station.
        coupling: full | none.
        output_feedback: station | all.
        weights: a whole-bus network's file (``sim.train --ctrl nn_coupled``), a decoupled network's file placed
            at every station, or null.
        init_seed, init_scale: the stations' initial weights when ``weights`` is null.
        learn_online: keep learning during control; false freezes the weights.
    """

    kp: float
    learning_rate: float
    momentum: float
    alpha: float
    beta: float
    n_linear_per_station: int
    n_nonlinear_per_station: int
    activation: str
    update: str
    recurrence_bound: float | None
    leakage: float
    force_scale_n: float
    inputs: Mapping[str, float]
    coupling: str = "full"
    output_feedback: str = "station"
    weights: str | None = None
    init_seed: int = 0
    init_scale: float = 0.1
    learn_online: bool = True

    def __post_init__(self):
        check_network_params(self, CORNER_SENSORS, non_negative=("kp", "learning_rate", "init_scale"),
                             counts=("n_linear_per_station", "n_nonlinear_per_station"),
                             hidden_limit=MAX_HIDDEN_PER_STATION, per_station=True,
                             choices=(("coupling", COUPLINGS), ("output_feedback", OUTPUT_FEEDBACKS)))

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class Layout:
    """Where each station's neurons and weights sit in the coupled network (hidden: all linear, then all tanh).

    Station s owns inputs s*nI .. s*nI + nI - 1, linear neurons s*n1 .., tanh neurons S*n1 + s*n2 ..
    """

    n_stations: int
    n_inputs: int  # per station
    n_linear: int  # per station
    n_nonlinear: int  # per station

    @property
    def n_hidden(self) -> int:
        return self.n_stations * (self.n_linear + self.n_nonlinear)

    def hidden_station(self) -> np.ndarray:
        """The station of every hidden neuron."""
        s = self.n_stations
        return np.concatenate([np.repeat(np.arange(s), self.n_linear), np.repeat(np.arange(s), self.n_nonlinear)])

    def own_weights(self) -> np.ndarray:
        """Per weight of theta = [WI, WH]: True where it connects a station to itself."""
        station = self.hidden_station()
        wi = station[:, None] == (np.arange(self.n_stations * self.n_inputs) // self.n_inputs)[None, :]
        wh = np.arange(self.n_stations)[:, None] == station[None, :]
        return np.concatenate([wi.reshape(-1), wh.reshape(-1)])

    def place(self, per_station: list[Mapping[str, np.ndarray]]) -> np.ndarray:
        """theta = [WI, WH] with station s's WI1, WI2, WH1, WH2 (one network's) in its block, zero elsewhere."""
        s, ni, n1, n2 = self.n_stations, self.n_inputs, self.n_linear, self.n_nonlinear
        wi = np.zeros((self.n_hidden, s * ni))
        wh = np.zeros((s, self.n_hidden))
        for k, w in enumerate(per_station):
            cols = slice(k * ni, (k + 1) * ni)
            lin, nl = slice(k * n1, (k + 1) * n1), slice(s * n1 + k * n2, s * n1 + (k + 1) * n2)
            wi[lin, cols], wi[nl, cols] = w["WI1"], w["WI2"]
            wh[k, lin], wh[k, nl] = np.reshape(w["WH1"], -1), np.reshape(w["WH2"], -1)
        return np.concatenate([wi.reshape(-1), wh.reshape(-1)])


class NeuralCoupled(WholeVehicleController):
    """F = F_P + F_NN at every corner from one network over all stations, learning on line (module text).

    Raises:
        ConfigError: the weights file is missing, corrupt, does not fit the per-station network, or breaks
            the recurrence bound of the coupled network.
    """

    Params = NeuralCoupledParams
    name = "nn_coupled"

    def __init__(self, params, control_period_s, force_limit_n=None, bus=None):
        super().__init__(params, control_period_s, force_limit_n, bus)
        from controllers.rtrl_coupled import CoupledRTRLKernel  # numba: compiled on first use

        p = params
        self.input_names = tuple(p.inputs)
        n_stations = len(self.corners)
        self.layout = Layout(n_stations, len(self.input_names), p.n_linear_per_station, p.n_nonlinear_per_station)
        self._inverse_scales = np.array([1.0 / p.inputs[n] for n in self.input_names])
        station = self.layout.hidden_station()
        feedback_of = station if p.output_feedback == "station" else np.full(len(station), -1)
        free = self.layout.own_weights() if p.coupling == "none" else None
        self._initial_theta = self._initial_weights()
        self.kernel = CoupledRTRLKernel(n_stations * self.layout.n_inputs, n_stations * p.n_linear_per_station,
                                        n_stations * p.n_nonlinear_per_station, n_stations, p.alpha, p.beta,
                                        self._initial_theta, feedback_of, free)
        # Loaded weights must keep the bound, as controllers.nn's; drawn ones are scaled into it by the
        # first step, as controllers.nn's are.
        # Learnt weights sit on the bound, which the step keeps to rounding: an ulp over is not a breach.
        if self.weights_path is not None and p.recurrence_bound is not None \
                and self.kernel.recurrence_gain() > p.recurrence_bound + _BOUND_ROUNDING:
            raise ConfigError(
                f"{self.weights_path}: the weights at every station break the recurrence bound of the coupled network "
                f"(output_feedback: {p.output_feedback}): beta + alpha ||WH||_1 = {self.kernel.recurrence_gain():.4g} "
                f"> controllers.nn_coupled.recurrence_bound {p.recurrence_bound!r}"
                + ("; with output_feedback: all the stations share one bound: set weights: null or "
                   "recurrence_bound: null" if p.output_feedback == "all" else ""))
        self._u = np.zeros(self.kernel.n_inputs)
        self._learn_args = (p.learning_rate, p.momentum, p.update == "normalised", p.leakage, p.recurrence_bound)
        self.reset()

    def _initial_weights(self) -> np.ndarray:
        """theta at the start: a whole-vehicle weights file's (``python -m sim.train --ctrl nn_coupled``, one
        output per station), or one station's weights (a decoupled nn file, or drawn) placed at every station
        with the cross-station weights zero."""
        from controllers import recurrent_hybrid as rh  # torch, only when the controller is built
        from sim.config import resolve_path

        p = self.params
        n_stations = self.layout.n_stations
        sizes = rh.Sizes(len(self.input_names), p.n_linear_per_station, p.n_nonlinear_per_station)
        self.weights_path = None
        if p.weights is None:
            network = rh.RecurrentHybrid(sizes, p.alpha, p.beta)
            rh.initialise(network, p.init_seed, p.init_scale)
            weights = {name: getattr(network, name).detach().numpy().copy() for name in rh.WEIGHT_NAMES}
            return self.layout.place([weights] * n_stations)
        path = self.weights_path = resolve_path(p.weights)
        try:
            document = rh.load_weights(path)
        except rh.WeightsError as error:
            raise ConfigError(str(error)) from None
        from controllers.nn import check_comfort_weights

        check_comfort_weights(path, document.get("training"), p.kp, p.learn_online, "controllers.nn_coupled")
        outputs = int(document["weights"]["WH1"].shape[0])
        if outputs > 1:  # a whole-vehicle network: every weight, the cross-station ones included
            return self._whole_vehicle_weights(path, document, outputs)
        return self.layout.place([self._station_weights(path, document, sizes)] * n_stations)

    def _whole_vehicle_weights(self, path, document, outputs: int) -> np.ndarray:
        """theta of a whole-vehicle weights file, checked against this vehicle and network."""
        from controllers import recurrent_hybrid as rh

        p, layout = self.params, self.layout
        if outputs != layout.n_stations:
            raise ConfigError(f"{path}: a coupled network of {outputs} stations; this vehicle has {layout.n_stations} "
                              f"({', '.join(self.corners)}): train one with python -m sim.train --ctrl nn_coupled "
                              "--vehicle V")
        trained = document.get("config", {}).get("controllers", {}).get("nn_coupled", {})
        feedback = trained.get("output_feedback") if isinstance(trained, dict) else None
        if feedback != p.output_feedback:
            raise ConfigError(f"{path}: weights were trained with output_feedback={feedback!r}, "
                              f"controllers.nn_coupled.output_feedback is {p.output_feedback!r}")
        if p.coupling == "none":
            raise ConfigError(f"{path}: a coupled network's weights (cross-station weights learnt); coupling: none "
                              "holds those at zero: give it a decoupled nn's weights file (controllers.nn_coupled."
                              "weights)")
        self._check_inputs_and_gains(path, document)
        sizes = rh.Sizes(layout.n_stations * layout.n_inputs, layout.n_stations * layout.n_linear,
                         layout.n_stations * layout.n_nonlinear, layout.n_stations)
        self._check_shapes(path, document, sizes, "")
        w = {name: document["weights"][name].to(rh.torch.float64).numpy() for name in rh.WEIGHT_NAMES}
        wi, wh = np.vstack([w["WI1"], w["WI2"]]), np.hstack([w["WH1"], w["WH2"]])
        return np.concatenate([wi.reshape(-1), wh.reshape(-1)])

    def _check_inputs_and_gains(self, path, document) -> None:
        p = self.params
        if list(document.get("inputs", [])) != list(self.input_names):
            raise ConfigError(f"{path}: weights were trained on inputs {document.get('inputs')!r}, "
                              f"controllers.nn_coupled.inputs is {list(self.input_names)!r}")
        for key, wanted in (("alpha", p.alpha), ("beta", p.beta)):
            if document.get(key) != wanted:
                raise ConfigError(f"{path}: weights were trained with {key}={document.get(key)!r}, "
                                  f"controllers.nn_coupled.{key} is {wanted!r}")

    @staticmethod
    def _check_shapes(path, document, sizes, per: str) -> None:
        for name, shape in sizes.shapes().items():
            found = tuple(document["weights"][name].shape)
            if found != shape:
                raise ConfigError(f"{path}: {name} has shape {found}, controllers.nn_coupled wants {shape}{per} "
                                  f"({sizes.n_inputs} inputs, n_linear_per_station={sizes.n_linear}, "
                                  f"n_nonlinear_per_station={sizes.n_nonlinear})")

    def _station_weights(self, path, document, sizes) -> dict[str, np.ndarray]:
        """One station's WI1, WI2, WH1, WH2 from a decoupled nn's weights file."""
        from controllers import recurrent_hybrid as rh

        self._check_inputs_and_gains(path, document)
        self._check_shapes(path, document, sizes, " a station")
        return {name: document["weights"][name].to(rh.torch.float64).numpy().copy() for name in rh.WEIGHT_NAMES}

    # -- the control loop ---------------------------------------------------------------
    def reset(self) -> None:
        """Back to the initial weights (or those kept by ``keep_learnt``), with the network at rest."""
        self.kernel.theta[:] = self._initial_theta
        self.kernel.reset_state()
        zero = np.zeros(len(self.corners))
        self.components = (zero, zero.copy())

    def __call__(self, observation):
        p = self.params
        u = self._u.reshape(len(self.corners), -1)  # station-major view of the input
        for i, name in enumerate(self.input_names):
            u[:, i] = observation[name]
        u *= self._inverse_scales
        force_p = -p.kp * np.asarray(observation["suspension_deflection"], dtype=float)  # R = 0 at every corner
        kernel = self.kernel
        force_nn = p.force_scale_n * kernel.forward(self._u)
        if p.learn_online:
            kernel.learn(force_p / p.force_scale_n, *self._learn_args)
        self.components = (force_p, force_nn)
        return self.clip(force_p + force_nn)

    def keep_learnt(self) -> None:
        """Makes the weights learnt so far the ones ``reset()`` returns to (training, ``sim.train``)."""
        self._initial_theta = self.kernel.theta.copy()

    def save(self, path, config: dict, training: dict) -> None:
        """Writes the weights learnt so far as one network of record with an output per station
        (``recurrent_hybrid.save_weights``), with the config and the training that made them."""
        from controllers import recurrent_hybrid as rh

        layout = self.layout
        sizes = rh.Sizes(layout.n_stations * layout.n_inputs, layout.n_stations * layout.n_linear,
                         layout.n_stations * layout.n_nonlinear, layout.n_stations)
        network = rh.RecurrentHybrid(sizes, self.params.alpha, self.params.beta)
        with rh.torch.no_grad():
            for name, value in self.kernel.to_network_weights().items():
                getattr(network, name).copy_(rh.torch.from_numpy(value))
        rh.save_weights(path, network, self.input_names, config, training)

    def cross_station_weights(self) -> np.ndarray:
        """The weights that connect one station to another (zero at the start), flat."""
        return self.kernel.theta[~self.layout.own_weights()]


__all__ = ["NeuralCoupled", "NeuralCoupledParams", "Layout"]
