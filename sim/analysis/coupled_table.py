"""The decoupled-against-coupled table of docs/coupled.md, from the metrics.json of sim.run bus runs.

    python -m sim.analysis.coupled_table ROOT        # ROOT/<road>/<label>/metrics.json, one folder per run

Prints one markdown table per road: the body's RMS heave and pitch
accelerations, its RMS and peak roll angle and roll acceleration, and over the corners the largest peak suspension
travel, the largest peak dynamic tyre force, the largest RMS tyre-load ratio, the
largest peak actuator force and the corners' summed mean actuator power.
Nothing is computed here but maxima and sums of the runs' own metrics.
"""

from __future__ import annotations

import json
import pathlib
import sys

from controllers.coupled import COUPLED

CORNERS = ("fl", "fr", "rl", "rr")
ORDER = ("passive", "pd", "skyhook", "lqr", "nn", "modal_skyhook", "full_lqr", "roll_skyhook", "full_lqr_roll",
         "nn_coupled")
HEADER = ("| controller | scheme | RMS heave acc m/s2 | RMS pitch acc rad/s2 | RMS roll rad | peak roll rad "
          "| RMS roll acc rad/s2 | peak roll acc rad/s2 | max peak travel m | max peak dyn. tyre force N | max RMS tyre-load ratio | max peak F N "
          "| total mean power W |")


def row(label: str, document: dict) -> str:
    m = document["metrics"]
    scheme = ("open loop" if label == "passive" else
              "coupled" if any(label == n or label.startswith(n + "_") for n in COUPLED) else "decoupled")

    def worst(key):
        return max(m[f"{c}_{key}"] for c in CORNERS)

    values = [m["rms_heave_acc_m_s2"], m["rms_pitch_acc_rad_s2"], m["rms_roll_rad"], m["peak_roll_rad"],
              m["rms_roll_acc_rad_s2"], m["peak_roll_acc_rad_s2"],
              worst("peak_deflection_m"), worst("peak_dynamic_tyre_force_n"), worst("rms_tyre_load_ratio"),
              worst("peak_force_n"), sum(m[f"{c}_mean_actuator_power_w"] for c in CORNERS)]
    shown = [f"{v:.4g}" for v in values]
    return f"| {label} | {scheme} | " + " | ".join(shown) + " |"


def tables(root: pathlib.Path) -> str:
    parts = []
    for road in ("step", "bump", "pothole", "kerb", "iso"):
        folder = root / road
        if not folder.is_dir():
            continue
        labels = [p.name for p in folder.iterdir() if (p / "metrics.json").is_file()]
        labels.sort(key=lambda n: (ORDER.index(n) if n in ORDER else len(ORDER), n))
        lines = [f"**{road}**", "", HEADER, "|" + "---|" * HEADER.count(" | ") + "---|"]
        for label in labels:
            document = json.loads((folder / label / "metrics.json").read_text())
            if document["status"] != "ok":
                lines.append(f"| {label} | failed: {document['message']} |")
                continue
            lines.append(row(label, document))
        parts.append("\n".join(lines))
    return "\n\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1 or not pathlib.Path(argv[0]).is_dir():
        print("usage: python -m sim.analysis.coupled_table ROOT  (ROOT/<road>/<label>/metrics.json)", file=sys.stderr)
        return 2
    print(tables(pathlib.Path(argv[0])))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
