"""What ``python -m sim.design`` writes: the fronts (CSV, Parquet), the reference points, a config per
front point that ``python -m sim.run --config`` runs, the figures (PNG) and the summary."""

from __future__ import annotations

import io
import itertools

import pandas as pd

from sim.design.families import FAMILIES

_LABELS = {"wk_rms_body_acc_m_s2": "Wk RMS body acceleration, m/s^2", "rms_body_acc_m_s2": "RMS body acceleration, m/s^2",
           "rms_suspension_travel_m": "RMS suspension travel, m", "rms_tyre_deflection_m": "RMS tyre deflection, m",
           "rms_tyre_load_ratio": "RMS dynamic tyre load / static", "rms_force_n": "RMS actuator force, N",
           "mean_actuator_power_w": "mean actuator power mean(|F (Y1' - Y2')|), W"}


def _label(objective: str, study) -> str:
    """An axis's label; the bus's power is summed over the corners (``sim.design.bus``)."""
    if objective == "mean_actuator_power_w" and study.vehicle != "quarter_bus":
        return "mean actuator power, sum over corners of mean(|F (Y1' - Y2')|), W"
    if objective not in _LABELS:  # a transient one (sim.design.transient): the metric's own definition
        from sim.analysis.metrics import METRICS

        unit, definition = METRICS[objective]
        worst = "" if study.vehicle == "quarter_bus" else (", worst seat" if objective == "vdv_m_s1_75"
                                                            else ", worst corner")
        return f"{objective}: {definition}, {unit} (simulated{worst})"
    return _LABELS[objective]


def point(family: str, parameters: dict, objectives: dict, constraints: dict, kind: str) -> dict:
    """One row: a design, what it scores and how it meets the constraints (margin <= 0: met)."""
    return {"kind": kind, "family": family, **{f"param_{k}": float(v) for k, v in parameters.items()},
            **{k: float(v) for k, v in objectives.items()},
            **{f"margin_{k}": float(v) for k, v in constraints.items()}}


def table(rows: list[dict]) -> pd.DataFrame:
    return pd.DataFrame(rows)


def write_table(folder, stem: str, frame: pd.DataFrame) -> list[str]:
    """``stem``.csv and ``stem``.parquet (pyarrow) through the output folder; the names written."""
    folder.write_text(f"{stem}.csv", frame.to_csv(index=False, float_format="%.12g"))
    buffer = io.BytesIO()
    frame.to_parquet(buffer, index=False)
    folder.write_bytes(f"{stem}.parquet", buffer.getvalue())
    return [f"{stem}.csv", f"{stem}.parquet"]


def first_road(study):
    """The road a front point's config runs: the study's first ISO road, else its first deterministic one."""
    return study.roads[0] if study.roads else study.transient_roads[0]


def road_config(study, controller: str, changes: dict[str, float] | None = None, seed: int | None = None,
                road=None):
    """The config that runs ``controller`` on ``road`` (default ``first_road``): an ISO road (``run.road: iso``)
    for ``verify.duration_s``, or a deterministic one (``sim.design.transient.TransientRoad``: ``run.road`` its
    name) for its duration, with ``changes`` ({dotted key: value}) applied, as a Config."""
    from sim.config import from_mapping
    from sim.design.transient import TransientRoad

    data = study.config.to_dict()
    road = road or first_road(study)
    if seed is not None:
        data["run"]["seed"] = int(seed)
    if isinstance(road, TransientRoad):
        data["run"].update({"controller": controller, "road": road.road, "vehicle": study.vehicle})
        data["simulation"]["duration_s"] = float(road.duration_s)
    else:
        data["run"].update({"controller": controller, "road": "iso", "vehicle": study.vehicle})
        data["simulation"]["duration_s"] = float(study.verify["duration_s"])
        iso = data["roads"]["iso"]
        iso.update({"road_class": road.road_class, "speed_m_s": road.speed_m_s, "waviness": road.waviness})
        if road.band_cycles_m is not None:
            iso.update({"n_min_cycles_m": road.band_cycles_m[0], "n_max_cycles_m": road.band_cycles_m[1]})
    for key, value in (changes or {}).items():
        section, *rest = key.split(".")
        target = data[section]
        for part in rest[:-1]:
            target = target.setdefault(part, {})
        target[rest[-1]] = value
    return from_mapping(data, f"{study.source} ({controller})")


def design_config(study, family: str, parameters: dict, seed: int | None = None, road=None):
    """The config that runs this design on ``road``, default the study's first (``road_config``)."""
    spec = FAMILIES[family]
    return road_config(study, spec.controller, spec.config_changes(parameters), seed, road)


def write_configs(folder, study, fronts: dict[str, list[dict]]) -> list[str]:
    """configs/<family>_<k>.yaml for every front point (k along the front, from 0)."""
    from sim.config import dump_config

    written = []
    for family, rows in fronts.items():
        for k, row in enumerate(rows):
            relative = f"configs/{family}_{k:03d}.yaml"
            header = (f"# {study.name}: {family} front point {k} ({study.source}); python -m sim.run --config "
                      f"{relative}\n")
            folder.write_text(relative, header + dump_config(design_config(study, family, row["parameters"])))
            written.append(relative)
    return written


def _plane_front(rows: list[dict], x: str, y: str) -> tuple[list[float], list[float]]:
    """The points of ``rows`` non-dominated in the (x, y) plane, in order of x."""
    import numpy as np

    from sim.design.search import pareto_mask

    points = np.array([[r["objectives"][x], r["objectives"][y]] for r in rows])
    kept = points[pareto_mask(points)]
    kept = kept[np.argsort(kept[:, 0])]
    return list(kept[:, 0]), list(kept[:, 1])


def write_figures(folder, study, fronts: dict, lq: list[dict], references: list[dict]) -> list[str]:
    """figures/<a>__<b>.png: each pair of objectives, the families' fronts, the LQ front, the passive bus,
    the config's gains (the paper's), and the constraint limits on the constrained axes (limit / sigmas)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pairs = list(itertools.combinations(study.objectives, 2)) or [(study.objectives[0], "rms_force_n")]
    limits = {c.objective: c.limit / c.sigmas for c in study.constraints}
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]  # as many times over as there are families
    colours = dict(zip(FAMILIES, cycle * -(-len(FAMILIES) // len(cycle))))
    written = []
    for x, y in pairs:
        figure, axes = plt.subplots(figsize=(7.0, 5.0))
        for family, rows in fronts.items():
            if rows:  # every point of the family's front faint, its front in this plane as a line
                axes.plot([r["objectives"][x] for r in rows], [r["objectives"][y] for r in rows], "o", ms=2,
                          alpha=0.3, color=colours[family])
                line = _plane_front(rows, x, y)
                axes.plot(line[0], line[1], "o-", ms=3, lw=1, color=colours[family], label=f"{family} front")
        if lq:
            line = _plane_front(lq, x, y)
            axes.plot(line[0], line[1], "k--", lw=1.2, label="LQ front (swept full-state LQR)" if study.vehicle ==
                      "quarter_bus" else "swept full_lqr (a reference, not a bound)")
        for ref in references:
            if x not in ref["objectives"] or y not in ref["objectives"] or \
                    max(ref["objectives"][x], ref["objectives"][y]) >= 1e9:  # the NN: no transient; not settled
                continue
            style = dict(marker="*", ms=13, color="k") if ref["family"] == "passive" else \
                dict(marker="X", ms=8, color=colours.get(ref["family"], "grey"))
            axes.plot(ref["objectives"][x], ref["objectives"][y], ls="none", label=ref["label"], **style)
        for axis, name in (("x", x), ("y", y)):
            if name in limits:
                (axes.axvline if axis == "x" else axes.axhline)(limits[name], color="r", ls=":", lw=1)
        axes.set_xscale("log")
        axes.set_yscale("log")
        axes.set_xlabel(_label(x, study))
        axes.set_ylabel(_label(y, study))
        roads = "; ".join(r.label for r in (*study.roads, *study.transient_roads))
        axes.set_title(f"{study.name}: {roads} (red dotted: 3-sigma limits)", fontsize=9)
        axes.legend(fontsize=7, ncol=2)
        axes.grid(True, which="both", alpha=0.3)
        buffer = io.BytesIO()
        figure.tight_layout()
        figure.savefig(buffer, format="png", dpi=110)
        plt.close(figure)
        relative = f"figures/{x}__{y}.png"
        folder.write_bytes(relative, buffer.getvalue())
        written.append(relative)
    return written
