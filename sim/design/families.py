"""The controller families a design study searches: each a registered linear controller and the
parameters of it (or of the plant) that the study varies, with their units.

A design is one family and a value for each of its parameters. ``Context.design`` turns it into
the plant (``sim.analysis.frequency.reference_plant`` of Table 1 with the passive family's c1, k1)
and the controller's continuous linear form, built as ``sim.run`` builds it (``controllers.make``
from the config's ``controllers.<name>`` with the design's values over them), so that the config
``sim.design.files`` writes for a front point reproduces the design exactly.
"""

from __future__ import annotations

import dataclasses
import math

import controllers
from models.vehicle import from_plant
from sim.analysis import frequency as fr
from sim.analysis.metrics import static_tyre_load_n
from sim.design import exact as ex


@dataclasses.dataclass(frozen=True)
class Family:
    """A controller (``controller``, registered) and its searchable parameters {name: unit};
    ``plant_parameters`` are keys of ``plant.*`` instead of ``controllers.<controller>.*``."""

    name: str
    controller: str
    parameters: dict[str, str]
    plant_parameters: tuple[str, ...] = ()
    buses_only: bool = False   # a whole-vehicle controller (full_lqr): no quarter-bus form
    simulated: bool = False    # no linear form (a semi-active clipped law): searched on simulation alone
    integers: tuple[str, ...] = ()  # parameters that take whole numbers (mpc's horizon): searched as integers
    integer_max: int = 500  # their largest value (full_mpc's dense QP: 200, as its config allows)
    # {parameter: dotted config key} of parameters kept outside ``controllers.<controller>`` (preview_lqr's sensor)
    config_keys: dict[str, str] = dataclasses.field(default_factory=dict)
    sampled_only: bool = False  # exact on the 1 kHz loop only (preview_lqr: sim.design.preview)
    # {dotted config key: value} every design of the family sets (preview_lqr_wheelbase's preview.rear)
    fixed: dict[str, str] = dataclasses.field(default_factory=dict)

    def defaults(self, config) -> dict[str, float]:
        """The config's own values of the parameters (the paper's gains, Table 1's c1 and k1); a null one (modal
        skyhook's modal gains: the controller derives them from c_corner) is left out."""
        own = config.controllers.get(self.controller) or {}
        values = {p: getattr(config.plant, p) if p in self.plant_parameters else _dotted(config, self.config_keys[p])
                  if p in self.config_keys else own.get(p) for p in self.parameters}
        return {p: float(v) for p, v in values.items() if v is not None}

    def config_changes(self, values: dict[str, float]) -> dict[str, float]:
        """{dotted config key: value} that make a config run this design (``sim.run --config``)."""
        return {**self.fixed, **{(f"plant.{p}" if p in self.plant_parameters else self.config_keys.get(p)
                                  or f"controllers.{self.controller}.{p}"): int(v) if p in self.integers else float(v)
                                 for p, v in values.items()}}


def _dotted(config, key: str):
    for part in key.split("."):
        config = getattr(config, part)
    return config


FAMILIES = {f.name: f for f in (
    Family("passive", "passive", {"c1": "N s/m", "k1": "N/m"}, ("c1", "k1")),
    Family("skyhook", "skyhook", {"c_sky": "N s/m"}),
    Family("groundhook", "groundhook", {"c_ground": "N s/m"}),
    Family("hybrid", "hybrid", {"c_sky": "N s/m", "c_ground": "N s/m"}),
    Family("p", "p", {"kp": "N/m"}),
    Family("pi", "pi", {"kp": "N/m", "ki": "N/(m s)"}),
    Family("pd", "pd", {"kp": "N/m", "kd": "N s/m"}),
    Family("pid", "pid", {"kp": "N/m", "ki": "N/(m s)", "kd": "N s/m"}),
    Family("lqr", "lqr", {"acc_ref_m_s2": "m/s^2", "travel_ref_m": "m", "tyre_ref_m": "m", "force_ref_n": "N"}),
    # H-infinity and H2 output feedback (controllers/hinf.py, docs/robust.md): the four performance weights of
    # the generalised plant searched, each design a synthesis (about 0.6 s for hinf, 0.04 s for h2); weights that
    # admit no controller make the design infeasible (controllers.robust_design.SynthesisError)
    Family("hinf", "hinf", {"acc_weight": "-", "travel_ref_m": "m", "tyre_ref_m": "m", "force_ref_n": "N"}),
    Family("h2", "h2", {"acc_weight": "-", "travel_ref_m": "m", "tyre_ref_m": "m", "force_ref_n": "N"}),
    # The discrete preview LQR (controllers/preview_lqr.py): the LQR's references and the sensor's range
    # (preview.range_m, m ahead; N = round(range / (v T)) samples on each road), exact on the 1 kHz loop only
    Family("preview_lqr", "preview_lqr", {"acc_ref_m_s2": "m/s^2", "travel_ref_m": "m", "tyre_ref_m": "m",
                                          "force_ref_n": "N", "preview_m": "m"},
           config_keys={"preview_m": "preview.range_m"}, sampled_only=True),
    # The same on a bus with the rear wheels reading the front wheels' scans (preview.rear: wheelbase; the family
    # above takes the config's rear, own by default): exact on the 1 kHz loop too (sim.analysis.preview_bus)
    Family("preview_lqr_wheelbase", "preview_lqr", {"acc_ref_m_s2": "m/s^2", "travel_ref_m": "m", "tyre_ref_m": "m",
                                                    "force_ref_n": "N", "preview_m": "m"},
           buses_only=True, config_keys={"preview_m": "preview.range_m"}, sampled_only=True,
           fixed={"preview.rear": "wheelbase"}),
    Family("full_lqr", "full_lqr", {"acc_ref_m_s2": "m/s^2", "travel_ref_m": "m", "tyre_ref_m": "m",
                                    "force_ref_n": "N"}, buses_only=True),
    # Skyhook on the body's modes, distributed by pinv of the corner-to-modal map (controllers/coupled.py; linear
    # between the force limits, so its continuous form is exact where the 3-sigma force constraint holds)
    Family("modal_skyhook", "modal_skyhook", {"c_heave": "N s/m", "c_pitch": "N m s/rad", "c_roll": "N m s/rad",
                                              "k_roll": "N m/rad"}, buses_only=True),
    # The semi-active clipped laws (controllers/semi_active.py): nonlinear, so simulated (sim.design.simulated)
    Family("sa_skyhook", "sa_skyhook", {"c_sky": "N s/m"}, simulated=True),
    Family("sa_groundhook", "sa_groundhook", {"c_ground": "N s/m"}, simulated=True),
    Family("sa_hybrid", "sa_hybrid", {"c_sky": "N s/m", "c_ground": "N s/m"}, simulated=True),
    # Constrained MPC (controllers/mpc.py): the actuator's force limit and the rattle space are constraints of its
    # QP, which no linear form has, so simulated too, on deterministic roads where they bind (docs/design.md)
    Family("mpc", "mpc", {"horizon": "periods", "acc_ref_m_s2": "m/s^2", "travel_ref_m": "m", "tyre_ref_m": "m",
                          "force_ref_n": "N"}, simulated=True, integers=("horizon",)),
    # The whole-vehicle constrained MPC (controllers/mpc_coupled.py) of the half and full bus: full_lqr's cost
    # references and the horizon, the corners' force limits and rattle space in its QP; simulated as mpc is
    Family("full_mpc", "full_mpc", {"horizon": "periods", "acc_ref_m_s2": "m/s^2", "travel_ref_m": "m",
                                    "tyre_ref_m": "m", "force_ref_n": "N"}, buses_only=True, simulated=True,
           integers=("horizon",), integer_max=200),
    # The on-off (two-state) laws of the same module: the damper's hard and soft settings searched (c_off <= c_on:
    # the study refuses ranges that overlap), the hybrid's switching gains too
    Family("sa_skyhook_onoff", "sa_skyhook_onoff", {"c_on": "N s/m", "c_off": "N s/m"}, simulated=True),
    Family("sa_groundhook_onoff", "sa_groundhook_onoff", {"c_on": "N s/m", "c_off": "N s/m"}, simulated=True),
    Family("sa_hybrid_onoff", "sa_hybrid_onoff", {"c_on": "N s/m", "c_off": "N s/m", "c_sky": "N s/m",
                                                  "c_ground": "N s/m"}, simulated=True),
)}


def context_for(study):
    """The ``Context`` of a quarter-bus study, the ``sim.design.bus.BusContext`` of a half or full bus's."""
    if study.vehicle == "quarter_bus":
        return Context.of(study.config)
    from sim.design.bus import BusContext

    return BusContext.of(study.config, study.vehicle)


@dataclasses.dataclass
class Context:
    """What every design of a study shares: the config, its plant and static tyre load."""

    config: object
    plant: object
    static_load_n: float

    @classmethod
    def of(cls, config) -> "Context":
        return cls(config, fr.reference_plant(from_plant(config.plant), config.simulation.control_period_s),
                   static_tyre_load_n(config.plant))

    def built(self, family: Family, values: dict[str, float]):
        """(plant, controller) of ``family`` with ``values``, the controller as ``sim.run`` builds it.

        Raises:
            controllers.robust_design.SynthesisError: hinf or h2 weights that admit no controller.
        """
        plant = self.plant
        if family.plant_parameters:
            changed = dataclasses.replace(self.config.plant, **{p: values[p] for p in family.plant_parameters})
            plant = fr.reference_plant(from_plant(changed), self.config.simulation.control_period_s)
        params = dict(self.config.controllers.get(family.controller) or {})
        params.update({p: v for p, v in values.items()
                       if p not in family.plant_parameters and p not in family.config_keys})
        controller = controllers.make(family.controller, self.config.simulation.control_period_s, params,
                                      None, where=f"design {family.name}")
        return plant, controller

    def design(self, family: Family, values: dict[str, float], sampled: bool = False):
        """(plant, linear form) of ``family`` with ``values``: continuous, or the 1 kHz loop's (``sampled``)."""
        plant, controller = self.built(family, values)
        return plant, fr.linear_form(controller, sampled=sampled)

    def evaluate(self, family: Family, values: dict[str, float], roads, objectives=tuple(ex.OBJECTIVES)):
        """[{objective: RMS} per road], or None when the continuous loop is unstable, or the 1 kHz sampled
        loop the simulator runs is (PD with kp = 1e4 N/m: stable in continuous time at any kd, at 1 kHz
        only below 5e5-6e5 N s/m). The controller is built once (an H-infinity design is a synthesis)."""
        plant, controller = self.built(family, values)
        if family.sampled_only:  # the preview LQR: its 1 kHz loop (sim.design.preview)
            from sim.design import preview

            range_m = values.get("preview_m", self.config.preview.range_m)
            return preview.evaluate(self, controller, range_m, roads, tuple(objectives))
        loop = ex.closed_loop(plant, fr.linear_form(controller), self.static_load_n, ex.loop_objectives(objectives))
        if max(_real_poles(loop)) >= 0.0:
            return None
        if not fr.sampled_loop_stable(plant, fr.linear_form(controller, sampled=True)):
            return None
        if ex.POWER not in objectives:
            return [{name: math.sqrt(max(v, 0.0)) for name, v in zip(objectives, ex.road_mean_squares(loop, road))}
                    for road in roads]
        return [ex.road_values(loop, road, objectives) for road in roads]


def _real_poles(loop: ex.Loop):
    import numpy as np

    return np.linalg.eigvals(loop.a).real
