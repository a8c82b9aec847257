"""A design study file (docs/design.md): the vehicle, the roads, the objectives, the constraints and
each family's parameter ranges; every error is one line (``ConfigError``, exit code 2) naming the
file, the key, the value and what is allowed, before any work.

    name: iso_c                 # optional; default the file's stem
    vehicle: quarter_bus        # quarter_bus | half_bus | full_bus (sim.design.bus: the two-track road)
    base_config: null           # a config file merged over configs/default.yaml
    roads: [{road_class: C, speed_m_s: 20.0}]   # waviness (2), band_cycles_m ([0.011, 2.83]; null: none)
    #   or a deterministic road, {road: bump, duration_s: 5.0} (step | bump | pothole, as roads.<road> of the
    #   config; duration default simulation.duration_s): its transient objectives simulated (sim.design.transient)
    objectives: [wk_rms_body_acc_m_s2, rms_suspension_travel_m]   # names of metrics.json
    constraints:                # absent: all three, with their defaults; {}: none
      travel: {sigmas: 3, limit_m: null}      # null: the config's rattle space, min(compression, rebound travel)
      tyre_load: {sigmas: 3, limit: 1.0}      # dynamic tyre load over the static load: the tyre stays on the road
      force: {sigmas: 3, limit_n: null}       # null: actuator.force_limit_n (none when that is null)
    families:
      skyhook: {c_sky: [100, 1.0e+5]}         # [low, high], log-uniform when low > 0; or [low, high, linear]
    search: {trials: 300, population: 40, seed: 0}   # trials per family (Optuna NSGA-II)
    verify: {points: 4, seeds: 3, duration_s: 60.0}  # MuJoCo runs of each family's front (0 points: none)

With several roads every objective is its worst (largest) value over the roads it is computed on (a
stationary one over the ISO roads, a transient one over the deterministic roads), and every constraint
(a stationary RMS) must hold on each ISO road; a study without an ISO road has no constraints by default.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import pathlib

from sim.design import exact as ex
from sim.design import transient as tr
from sim.design.families import FAMILIES
from sim.design.study_roads import study_roads
from sim.errors import ConfigError, KeyCheck

_TOP = ("name", "vehicle", "base_config", "roads", "objectives", "constraints", "families", "search", "verify")
ALL_OBJECTIVES = (*ex.DESIGN_OBJECTIVES, *tr.OBJECTIVES)
_CONSTRAINTS = {"travel": ("sigmas", "limit_m"), "tyre_load": ("sigmas", "limit"), "force": ("sigmas", "limit_n")}
_SEARCH = {"trials": 300, "population": 40, "seed": 0}
# Families whose every parameter (the cost references and weights; preview_lqr's range aside) the config
# requires > 0, so that a study's range may not reach 0 either
_POSITIVE_FAMILIES = ("lqr", "mpc", "preview_lqr", "preview_lqr_wheelbase", "full_lqr", "full_mpc", "hinf", "h2")
_VERIFY = {"points": 4, "seeds": 3, "duration_s": 60.0}
VEHICLES = ("quarter_bus", "half_bus", "full_bus")


@dataclasses.dataclass(frozen=True)
class Range:
    low: float
    high: float
    log: bool


@dataclasses.dataclass(frozen=True)
class Constraint:
    """``sigmas`` x RMS of ``objective`` <= ``limit`` (in the objective's unit)."""

    name: str
    objective: str
    sigmas: float
    limit: float
    source: str


@dataclasses.dataclass(frozen=True)
class Study:
    name: str
    source: str
    digest: str
    vehicle: str
    base_config: pathlib.Path | None   # the config file under the study's (None: configs/default.yaml)
    config: object
    roads: tuple[ex.Road, ...]
    objectives: tuple[str, ...]
    constraints: tuple[Constraint, ...]
    families: dict[str, dict[str, Range]]
    search: dict
    verify: dict
    transient_roads: tuple[tr.TransientRoad, ...] = ()   # the deterministic roads (sim.design.transient)
    nonlinear: tuple[str, ...] = ()   # the config's nonlinear.* switches that are on: every family simulated


def load_study(path, vehicle: str | None = None) -> Study:
    """Reads and checks a study file (module text); ``vehicle`` (``--vehicle``) replaces its own."""
    from sim.config import load_config, read_yaml, resolve_path

    given = pathlib.Path(path)
    path = resolve_path(given)  # the working folder, then the shipped studies (configs/design/...)
    if not path.is_file():
        raise ConfigError(f"{given}: no such study file")
    data = read_yaml(path)
    check = KeyCheck(str(path))
    check.mapping("study", data, _TOP)
    name = data.get("name", path.stem)
    if not isinstance(name, str) or not name or not all(c.isalnum() or c in "_-." for c in name):
        raise check.fail("name", name, "must be a name of letters, digits, _ - .")
    if vehicle is not None and vehicle not in VEHICLES:  # --vehicle's, named as the user gave it
        raise ConfigError(f"--vehicle {vehicle!r}: is not a vehicle; allowed: {', '.join(VEHICLES)}")
    vehicle = vehicle or data.get("vehicle", "quarter_bus")
    if vehicle not in VEHICLES:
        raise check.fail("vehicle", vehicle, f"is not a vehicle; allowed: {', '.join(VEHICLES)}")
    base = data.get("base_config")
    if base is not None and not isinstance(base, str):
        raise check.fail("base_config", base, "must be a path (a string)")
    base = resolve_path(base, written_in=str(path)) if base else None
    config = load_config(base)
    roads, transient_roads = study_roads(check, data.get("roads"), config)
    objectives = _objectives(check, data.get("objectives"), roads, transient_roads)
    if not roads and data.get("constraints"):
        raise check.fail("constraints", data["constraints"], "are stationary RMS limits: they need an ISO road in "
                                                            "roads (a study of deterministic roads alone has none)")
    default = {k: {} for k in _CONSTRAINTS} if roads else {}
    constraints = _constraints(check, data.get("constraints", default), config)
    families = _families(check, data.get("families"))
    _check_on_off(check, families, config)
    search = _section(check, "search", data.get("search", {}), _SEARCH)
    for key in ("trials", "population"):
        if search[key] < 2:
            raise check.fail(f"search.{key}", search[key], "must be >= 2")
    verify = _section(check, "verify", data.get("verify", {}), _VERIFY)
    if verify["points"] < 0 or verify["seeds"] < 1 or not verify["duration_s"] > 0:
        raise check.fail("verify", data.get("verify"), "needs points >= 0, seeds >= 1 and duration_s > 0")
    if any(r.band_cycles_m is None for r in roads):
        bad = [o for o in objectives + tuple(c.objective for c in constraints) if o == "rms_tyre_load_ratio"]
        if bad:
            raise check.fail("roads", "band_cycles_m: null", "(white velocity) makes rms_tyre_load_ratio infinite "
                                                            "(c2 W' enters the tyre force): leave it and tyre_load out")
    from sim.config import nonlinear_switches

    nonlinear = tuple(nonlinear_switches(config))
    simulated = [name for name in families if FAMILIES[name].simulated or nonlinear]
    if simulated and any(r.band_cycles_m is None for r in roads):
        raise check.fail("roads", "band_cycles_m: null", f"(white velocity) cannot be simulated, as {simulated[0]} "
                                                        "is: give the family a band-limited road")
    for previewing in ("preview_lqr", "preview_lqr_wheelbase"):
        if previewing in families:
            _check_preview(check, previewing, roads, families[previewing], config)
    if vehicle != "quarter_bus":
        _check_bus(check, vehicle, roads, families, config)
        if simulated and "rms_body_acc_m_s2" in objectives:
            raise check.fail("objectives", "rms_body_acc_m_s2", f"has no simulated value on the {vehicle} (its metrics "
                                                                f"have the seats' Wk RMS only), for {simulated[0]}")
    else:
        only = [name for name in families if FAMILIES[name].buses_only]
        if only:
            what = ("reads the front wheels' scans at the rear" if FAMILIES[only[0]].fixed
                    else "is a whole-vehicle controller")
            raise check.fail("families", only[0], f"{what}: it needs vehicle half_bus or full_bus")
    given = [data, config.to_dict()] + ([vehicle] if vehicle != data.get("vehicle", "quarter_bus") else [])  # --vehicle
    digest = hashlib.sha256(json.dumps(given, sort_keys=True, default=str).encode()).hexdigest()
    return Study(name, str(path), digest[:16], vehicle, base, config, roads, objectives, constraints, families, search,
                 verify, transient_roads, nonlinear)


def _section(check: KeyCheck, key: str, value, defaults: dict) -> dict:
    given = check.mapping(key, value or {}, defaults)
    out = dict(defaults)
    for name, default in defaults.items():
        if name in given:
            out[name] = check.number(f"{key}.{name}", given[name], integer=isinstance(default, int))
    return out


def _objectives(check: KeyCheck, value, roads, transient_roads) -> tuple[str, ...]:
    if not isinstance(value, list) or not value:
        raise check.fail("objectives", value, f"must be a non-empty list of: {', '.join(ALL_OBJECTIVES)}")
    for name in value:
        if name not in ALL_OBJECTIVES:
            raise check.fail("objectives", name, f"is not an objective; allowed: {', '.join(ALL_OBJECTIVES)}")
        if name in tr.OBJECTIVES and not transient_roads:
            raise check.fail("objectives", name, "is a transient metric: it needs a deterministic road in roads "
                                                 f"({{road: {' | '.join(tr.ROADS)}}}); an ISO road has no such metric")
        if name not in tr.OBJECTIVES and not roads:
            raise check.fail("objectives", name, "is a stationary metric: it needs an ISO road in roads "
                                                 "({road_class, speed_m_s}); a deterministic road has no exact value")
    if len(set(value)) != len(value):
        raise check.fail("objectives", value, "names an objective twice")
    if transient_roads and not any(name in tr.OBJECTIVES for name in value):
        raise check.fail("roads", f"road: {transient_roads[0].road}", "has no objective to simulate: name a transient "
                                                                      f"one ({', '.join(tr.OBJECTIVES)})")
    return tuple(value)


def _constraints(check: KeyCheck, value, config) -> tuple[Constraint, ...]:
    value = check.mapping("constraints", value if value is not None else {}, _CONSTRAINTS)
    out = []
    for name, given in value.items():
        key = f"constraints.{name}"
        sigma_key, limit_key = _CONSTRAINTS[name]
        given = check.mapping(key, given or {}, _CONSTRAINTS[name])
        sigmas = check.number(f"{key}.sigmas", given.get("sigmas", 3.0), positive=True)
        limit = given.get(limit_key)
        if name == "travel":
            objective = "rms_suspension_travel_m"
            default = min(config.nonlinear.compression_travel_m, config.nonlinear.rebound_travel_m)
            source = "the config's rattle space, min(nonlinear.compression_travel_m, rebound_travel_m)"
        elif name == "tyre_load":
            objective, default, source = "rms_tyre_load_ratio", 1.0, "the static load: the tyre stays on the road"
        else:
            objective, default = "rms_force_n", config.actuator.force_limit_n
            source = "actuator.force_limit_n"
        if limit is None:
            if default is None:
                continue  # an unlimited actuator: no force constraint
            limit = default
        else:
            source = "the study file"
        limit = check.number(f"{key}.{limit_key}", limit)
        if not limit > 0:
            raise check.fail(f"{key}.{limit_key}", limit, "must be > 0: no design can meet it (an RMS is >= 0)")
        out.append(Constraint(name, objective, float(sigmas), float(limit), source))
    return tuple(out)


def _families(check: KeyCheck, value) -> dict[str, dict[str, Range]]:
    value = check.mapping("families", value, FAMILIES) if value is not None else None
    if not value:
        raise check.fail("families", value, f"must name at least one family; allowed: {', '.join(FAMILIES)}")
    out = {}
    for name, parameters in value.items():
        family = FAMILIES[name]
        parameters = check.mapping(f"families.{name}", parameters, family.parameters)
        if not parameters:
            raise check.fail(f"families.{name}", parameters, f"must give a range to at least one of "
                                                            f"{', '.join(family.parameters)}")
        out[name] = {}
        for parameter, spec in parameters.items():
            key = f"families.{name}.{parameter}"
            if not isinstance(spec, list) or len(spec) not in (2, 3):
                raise check.fail(key, spec, "must be [low, high] or [low, high, log|linear]")
            low, high = (float(check.number(key, v)) for v in spec[:2])
            if not low < high:
                raise check.fail(key, spec, "is an empty or inverted range: needs low < high")
            if low < 0 or (name in _POSITIVE_FAMILIES and parameter != "preview_m" or parameter in ("k1",)) \
                    and low <= 0:
                raise check.fail(key, spec, "must be >= 0" + (" (> 0 for this parameter)" if low == 0 else ""))
            if parameter in family.integers and not (1 <= math.ceil(low) <= math.floor(high) <= family.integer_max):
                raise check.fail(key, spec, f"must hold a whole number of periods, from 1 to {family.integer_max}")
            scale = spec[2] if len(spec) == 3 else ("log" if low > 0 else "linear")
            if scale not in ("log", "linear") or (scale == "log" and low <= 0):
                raise check.fail(key, spec, "scale must be log (low > 0) or linear")
            out[name][parameter] = Range(low, high, scale == "log")
    return out


def _check_on_off(check: KeyCheck, families, config) -> None:
    """An on-off law needs c_off <= c_on in every design (``controllers.semi_active.OnOffParams``): the searched
    ranges (or the config's value of the one not searched) must not overlap."""
    for name, ranges in families.items():
        if not name.endswith("_onoff"):
            continue
        from controllers.semi_active import OnOffParams

        own = {"c_on": OnOffParams.c_on, "c_off": OnOffParams.c_off, **(config.controllers.get(name) or {})}
        on = ranges.get("c_on") or Range(float(own["c_on"]), float(own["c_on"]), False)
        off = ranges.get("c_off") or Range(float(own["c_off"]), float(own["c_off"]), False)
        if off.high > on.low:
            raise check.fail(f"families.{name}", {"c_on": [on.low, on.high], "c_off": [off.low, off.high]},
                             "needs c_off <= c_on in every design: c_off's range must end at or below c_on's start")


def _check_preview(check: KeyCheck, family: str, roads, ranges: dict[str, Range], config) -> None:
    """What the preview LQR's exact evaluation (``sim.design.preview``, the quarter bus's 1 kHz loop; the bus's,
    ``sim.design.bus_sampled`` with any ``preview.rear``) and its sensor (``sim.suite.preview``) cannot take: the
    white-velocity road (the estimator reads c2 W'(t_k)), a noisy or lossy sensor (random scans: no linear loop),
    a range of less than one sample or more than the sensor's samples on a road."""
    from sim.suite.preview import MAX_SAMPLES

    key = f"families.{family}"
    if any(r.band_cycles_m is None for r in roads) or not roads:
        raise check.fail("roads", "band_cycles_m: null" if roads else "none", f"{family} needs band-limited ISO roads: "
                         "on the white-velocity road its estimator reads c2 W'(t_k), of infinite variance")
    if config.preview.noise_std_m > 0 or config.preview.dropout > 0:
        raise check.fail("base_config preview", "noise_std_m/dropout > 0", f"makes the scans random: {family} has "
                                                                           "no exact loop then; set both to 0")
    given = ranges.get("preview_m")
    low, high = (given.low, given.high) if given else (config.preview.range_m,) * 2
    period = config.simulation.control_period_s
    for road in roads:
        sample = road.speed_m_s * period
        if 0 < low < 0.5 * sample or round(high / sample) > MAX_SAMPLES:
            raise check.fail(f"{key}.preview_m", [low, high], f"must be 0 or at least one sample ({sample:g} m at "
                                                              f"{road.speed_m_s:g} m/s) and at most {MAX_SAMPLES} samples")


def _check_bus(check: KeyCheck, vehicle: str, roads, families, config) -> None:
    """What the bus's exact evaluation (``sim.design.bus``) cannot take: a road without band limits (its
    integral is done on a frequency grid), or passive c1, k1 that a corner's own value would hide."""
    for i, road in enumerate(roads):
        if road.band_cycles_m is None:
            raise check.fail(f"roads[{i}].band_cycles_m", None, f"must be a band on the {vehicle} (the white-velocity "
                                                               "road is the quarter bus's LQ limit only)")
    if vehicle == "half_bus":
        rolled = [key for key in families.get("modal_skyhook", {}) if key in ("c_roll", "k_roll")]
        if rolled:
            given = families["modal_skyhook"][rolled[0]]
            raise check.fail(f"families.modal_skyhook.{rolled[0]}", [given.low, given.high],
                             "is a roll gain: the half bus has no roll (search c_heave, c_pitch)")
    if "passive" in families:
        for corner in ("fl", "fr", "rl", "rr"):
            own = getattr(config.bus.corners, corner)
            for key in families["passive"]:
                if getattr(own, key) is not None:
                    raise check.fail(f"base_config bus.corners.{corner}.{key}", getattr(own, key),
                                     "must be null for the passive family (it sets plant.c1, k1 at every corner)")
