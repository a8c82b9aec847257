"""The NN verdicts against every choice the paper leaves open: ``python bench/nn_choices.py``.

Each row changes one choice of the project's default (``configs/default.yaml``,
``controllers.nn``), trains the network again with ``python -m sim.train`` (50 000
on-line steps, Table 2's N, on the default 20 kN plant) unless the row is about the
weights themselves, and runs the paper's 0.1 m step for 5 s on the paper's plant with
an unlimited actuator and on the 20 kN one, learning on line (Fig. 3) and with the
weights frozen. Cells: overshoot % / settling s (">5": not settled; "div t": diverged
at t). Verdicts: the paper's NN claims, overshoot < 1 % and settling < 1 s.
Prints a markdown table (docs/nn.md, "Choices the paper leaves open"); --out FILE
also writes it. Takes about a minute on a quiet 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

SCALES = {"suspension_deflection": 0.01, "suspension_velocity": 0.1, "body_velocity": 0.1, "body_acceleration": 1.0}

# (label, what the project chose there, overrides of controllers.nn, train again?)
VARIANTS = (
    ("project default (shipped weights)", "-", [], False),
    ("weights: no pre-training (random initial weights)", "50 000-step pre-training",
     ["controllers.nn.weights=null"], False),
    ("force unit of the step: 1 N (Table 2 as written)", "10 kN", ["controllers.nn.force_scale_n=1.0"], True),
    ("force unit of the step: 1 kN", "10 kN", ["controllers.nn.force_scale_n=1000.0"], True),
    ("force unit of the step: 100 kN", "10 kN", ["controllers.nn.force_scale_n=100000.0"], True),
    ("input scaling x 0.1 (inputs 10x larger)", "0.01 m, 0.1 m/s, 0.1 m/s, 1 m/s^2",
     [f"controllers.nn.inputs.{k}={v * 0.1!r}" for k, v in SCALES.items()], True),
    ("input scaling x 10 (inputs 10x smaller)", "0.01 m, 0.1 m/s, 0.1 m/s, 1 m/s^2",
     [f"controllers.nn.inputs.{k}={v * 10.0!r}" for k, v in SCALES.items()], True),
    ("plain gradient step, eta = 1e-4 (Table 2)", "normalised step, eta = 0.01",
     ["controllers.nn.update=plain", "controllers.nn.learning_rate=0.0001"], True),
    ("no recurrence bound", "beta + alpha ||WH||_1 <= 0.95", ["controllers.nn.recurrence_bound=null"], True),
    ("no leakage", "1e-6 per step", ["controllers.nn.leakage=0.0"], True),
    # issue 24: the training signal and the input set (with seeds, comfort and the other roads: bench/nn_variants.py)
    ("training signal: skyhook as the teacher (-c_sky Y1', 18 400 N s/m)",
     "feedback-error learning, the P controller as teacher", ["controllers.nn.teacher=skyhook"], True),
    ("inputs: the deflection alone (Fig. 3)", "deflection, its rate, body velocity, body acceleration",
     [f"controllers.nn.inputs.{k}=null" for k in ("suspension_velocity", "body_velocity", "body_acceleration")], True),
    ("inputs: the deflection and its rate", "deflection, its rate, body velocity, body acceleration",
     [f"controllers.nn.inputs.{k}=null" for k in ("body_velocity", "body_acceleration")], True),
)


def _cell(result) -> tuple[str, bool, bool]:
    if not result.ok:
        at = result.message.split("t=")[1].split(" ")[0] if "t=" in result.message else "?"
        return f"div {at}", False, False
    m = result.metrics
    settling = m["settling_time_s"]
    text = f"{m['overshoot_pct']:.3g} / {'>5' if settling is None else f'{settling:.3g}'}"
    return text, m["overshoot_pct"] < 1.0, settling is not None and settling < 1.0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, help="also write the table here")
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    import numpy as np

    from sim import train
    from sim.config import load_config
    from sim.suite.episode import build_controller
    from sim.suite.fast_episode import run_fast_episode

    paper_path = ROOT / "configs" / "paper.yaml"
    started = time.perf_counter()
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for label, chosen, overrides, retrain in VARIANTS:
            weights = []
            if retrain:
                path = pathlib.Path(folder) / f"w{len(rows)}.pt"
                code = train.main(["--quiet", "--out", str(path), *sum((["--set", o] for o in overrides), [])])
                if code != 0:
                    rows.append(f"| {label} | {chosen} | training diverged | | | | - | - |")
                    continue
                weights = [f"controllers.nn.weights={json.dumps(str(path))}"]
            cells, overshoot_ok, settling_ok = [], [], []
            for base in (paper_path, None):
                for learning in (True, False):
                    nn = load_config(None, [*overrides, *weights,
                                            f"controllers.nn.learn_online={json.dumps(learning)}"]).controllers["nn"]
                    config = load_config(base, ["run.road=step", "simulation.duration_s=5.0"])
                    config = config.replace(controllers={**config.controllers, "nn": nn})
                    with np.errstate(all="ignore"):
                        result = run_fast_episode(config, build_controller(config, "nn"), "step", 0)
                    text, o_ok, s_ok = _cell(result)
                    cells.append(text)
                    overshoot_ok.append(o_ok)
                    settling_ok.append(s_ok)

            def verdict(flags):
                return "holds" if all(flags) else "fails" if not any(flags) else \
                    "holds in " + ", ".join(n for n, f in zip(("unl. learning", "unl. frozen", "20 kN learning",
                                                               "20 kN frozen"), flags) if f)
            rows.append(f"| {label} | {chosen} | " + " | ".join(cells) + f" | {verdict(overshoot_ok)} | "
                        f"{verdict(settling_ok)} |")
            print(rows[-1], file=sys.stderr)
    header = ["| choice (one changed from the default) | project's choice | unlimited, learning | unlimited, frozen | "
              "20 kN, learning | 20 kN, frozen | NN overshoot < 1 % | NN settling < 1 s |",
              "|---|---|---|---|---|---|---|---|"]
    text = "\n".join([*header, *rows])
    print(text)
    print(f"({time.perf_counter() - started:.0f} s)")
    if args.out:
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
